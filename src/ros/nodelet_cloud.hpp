// What the detector nodelet does with one cloud, as plain functions (no node handle, no tf, no
// publisher): the checks when it arrives, then detection and the outputs once its transform is
// known. The nodelet calls them around its tf queue; the fuzz harness fuzz_wire calls them on
// deserialized messages, so both run the same code.
#pragma once

#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <sensor_msgs/PointCloud2.h>

#include "hfsd/cloud_view.hpp"
#include "hfsd/free_space_detector.hpp"
#include "ros/nodelet_outputs.hpp"
#include "ros/nodelet_settings.hpp"

namespace hfsd {

/// The checks of an arriving cloud, before it waits for tf: its layout (the zero-copy view,
/// viewOf) and its header (checkHeader). Throws hfsd::InvalidInput with the reason.
CloudView checkArriving(const sensor_msgs::PointCloud2& msg);

/// A checked cloud (`view` = viewOf(in)) whose transform to target_frame is known: `detector`
/// runs (normals kept exactly while `want.normals`) and the wanted outputs are built into `out`
/// (buildOutputs; `out`'s previous messages are released first, so that they can be recycled
/// when nobody else holds them). Returns the detector's result (valid until its next detect).
/// Throws hfsd::InvalidInput as detect and buildOutputs do.
const Result& detectAndBuild(FreeSpaceDetector& detector, const sensor_msgs::PointCloud2& in, const CloudView& view,
                             const Settings& s, const Eigen::Isometry3d& sensor_to_target,
                             const std::optional<Eigen::Isometry3d>& target_to_grid, const WantedOutputs& want,
                             OutputBuilders& builders, Outputs& out);

/// The log line of a processed cloud (~log_clouds): stamp, frame, points, valid, ground, obstacles, time.
std::string cloudLine(const sensor_msgs::PointCloud2& in, const Result& r, double ms);

/// The warnings of a processed cloud: no valid return at all; points whose ring is no image row.
std::string noReturnText(const sensor_msgs::PointCloud2& in);
std::string badRingsText(const sensor_msgs::PointCloud2& in, std::size_t bad_rings, int rows);
/// The warning of ros::Time going back by `back` s.
std::string timeJumpText(double back);

}  // namespace hfsd
