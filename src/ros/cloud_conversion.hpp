// sensor_msgs/PointCloud2 <-> hfsd core, as plain functions (no node handle, no logging),
// so the nodelet, hfsd_replay, tests and hfsd_bench share one implementation.
//
// In: viewOf() makes a zero-copy hfsd::CloudView over msg.data, honouring point_step,
// row_step and the x/y/z field offsets and types (FLOAT32 or FLOAT64).
// Out: splitByLabel() builds the ground / obstacles clouds in one pass, keeping every input
// field byte-for-byte except x/y/z, which are written (in their input type) in the output
// frame; toImageMsg() copies the detector's images (labels, normals) into sensor_msgs/Image.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>

#include "hfsd/cloud_view.hpp"
#include "io/points.hpp"

namespace hfsd {
namespace ros_conversion {

/// A name from the wire (a field name, a frame id) fit for a log line: bytes outside
/// printable ASCII as \xNN (no terminal escapes, no line breaks, no NUL cutting the text short),
/// at most `max_bytes` of its bytes, then "...(N bytes)". Also for texts that quote such a
/// name (a tf2 exception's what(): a frame id from the wire), with a larger `max_bytes`.
std::string printable(const std::string& name, std::size_t max_bytes = 64);

/// Name of a sensor_msgs/PointField datatype ("FLOAT32", ...), "unknown (N)" otherwise.
std::string datatypeName(std::uint8_t datatype);

/// Size in bytes of a PointField datatype, 0 for an unknown code.
std::uint32_t datatypeSize(std::uint8_t datatype);

/// A PointField of one element (count 1): name, byte offset in the point, datatype code.
sensor_msgs::PointField pointField(const std::string& name, std::uint32_t offset, std::uint8_t datatype);

/// Checks the message's field list and layout; returns "" when viewOf() will succeed,
/// otherwise a message naming the problem ("field 'z' missing", "field 'x' appears twice",
/// "field 'y' has count 3, 1 needed", "field 'x' has datatype INT16, FLOAT32 or FLOAT64
/// needed", "data holds 96 bytes < row_step 120 * height 1 = 120", "big-endian ...").
std::string checkCloudMsg(const sensor_msgs::PointCloud2& msg);

/// A PointCloud2 holding `points` (fields, layout and bytes as they are), header left to the caller.
void toCloudMsg(const io::PackedPoints& points, sensor_msgs::PointCloud2& out);
/// The same, moving the bytes.
void toCloudMsg(io::PackedPoints&& points, sensor_msgs::PointCloud2& out);

/// Zero-copy view of msg.data (valid while `msg` lives and is not modified).
/// Throws hfsd::InvalidInput with checkCloudMsg()'s message on a bad cloud.
CloudView viewOf(const sensor_msgs::PointCloud2& msg);

/// Where and how splitByLabel() writes its output.
struct OutputOptions {
  /// Maps input (sensor-frame) points to the output frame; identity keeps them as they are.
  Eigen::Isometry3d sensor_to_output = Eigen::Isometry3d::Identity();
  std::string frame_id;    ///< header.frame_id of the outputs ("" = the input's)
  bool organized = false;  ///< keep H x W, non-members get NaN x/y/z (other bytes kept)
};

/// Builds the clouds of the ground (points labelled `kGround` 1 or `kTerrain` 3), of the
/// obstacles (`kObstacle` 2) and of the drivable ground (`kGround` alone) in one pass.
/// `point_labels` has one label per input point in cloud order (hfsd::Result::point_labels).
/// `view` must be viewOf(in). Any output may be nullptr (not built). Outputs have the
/// input's header stamp, fields, point_step and endianness; dense outputs are 1 x N with
/// is_dense = true, organized ones keep width x height with is_dense = false.
/// Throws hfsd::InvalidInput when point_labels does not match the cloud.
void splitByLabel(const sensor_msgs::PointCloud2& in, const CloudView& view,
                  const std::vector<std::uint8_t>& point_labels, const OutputOptions& options,
                  sensor_msgs::PointCloud2* ground, sensor_msgs::PointCloud2* obstacles,
                  sensor_msgs::PointCloud2* drivable = nullptr);

/// Builds the cloud of the points with a cluster (hfsd::ClusterResult::point_cluster >= 0), in
/// cloud order, dense 1 x N: every input field byte-for-byte (x/y/z in the output frame, as
/// splitByLabel) plus a UINT32 field `cluster` (the cluster id) appended at the next 4-byte
/// boundary of the input's point_step (a `cluster` field already in the input is dropped
/// from the field list). options.organized is ignored.
/// Throws hfsd::InvalidInput when point_cluster does not match the cloud.
void clusterCloud(const sensor_msgs::PointCloud2& in, const CloudView& view,
                  const std::vector<std::int32_t>& point_cluster, const OutputOptions& options,
                  sensor_msgs::PointCloud2& out);

/// Copies an image (CV_8UC1 -> mono8, CV_32FC3 -> 32FC3, CV_8UC3 -> rgb8) into `out`.
void toImageMsg(const cv::Mat& image, const std_msgs::Header& header, sensor_msgs::Image& out);

/// The labels image (0 invalid, 1 ground, 2 obstacle) rendered for eyes: black / green / red.
void labelsToColor(const cv::Mat& labels, cv::Mat& rgb);

}  // namespace ros_conversion
}  // namespace hfsd
