// One input cloud of the tools, whatever its source (KITTI .bin, PCD file, simulator).
#pragma once

#include <cstdint>
#include <memory>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hfsd/cloud_view.hpp"
#include "hfsd/params.hpp"
#include "io/points.hpp"
#include "sim/defaults.hpp"

namespace hfsd {
namespace eval {

struct Frame {
  std::string name;                   ///< for tables and file names ("000000", "os1-32_1024", "hall_000")
  hfsd::CloudView view;               ///< points in the sensor frame, any layout
  std::vector<std::uint32_t> labels;  ///< raw SemanticKITTI label per point (cloud order); empty: none
  Eigen::Isometry3f sensor_to_target = Eigen::Isometry3f::Identity();
  bool has_sensor_model = false;  ///< true when `sensor_model` describes the beams (simulator)
  hfsd::SensorModel sensor_model;
  std::shared_ptr<const io::PackedPoints> points;  ///< owns the bytes `view` points to, with their fields

  bool hasLabels() const { return !labels.empty(); }
};

/// A KITTI scan (and its labels when `label_path` is not empty), sensor `sensor_height` m
/// above the target frame's origin: sensor_to_target = translation (0, 0, sensor_height).
/// Throws EvalError naming the file.
Frame loadKittiFrame(const std::string& bin_path, const std::string& label_path, float sensor_height);

/// A PCD file (io::readPcd); the view honours the
/// file's field offsets and point_step (x, y, z float32 or float64). The labels come from a
/// field named "gt_label" (hfsd_sim's), or else "label" (older files), of any integer type.
/// `require_labels`: a missing field is an error.
/// sensor_to_target = translation (0, 0, sensor_height). Throws EvalError naming the file.
Frame loadPcdFrame(const std::string& path, bool require_labels, float sensor_height);

/// A simulated frame (hfsd_sim): scene `scene` built with `seed`, vehicle moved `index *
/// step_m` along +x, sensor by name. Organized sensors (Ouster) are packed in the ouster-ros
/// 48-byte layout, unorganized ones (hdl64) as KITTI 16-byte points. sensor_to_target is the
/// cloud's sensor_to_base (the sensor `mount_height` m above the floor, > 0; else the
/// simulator's default), with its height replaced by `given_height` when that is a number (a
/// wrong mount height in tf); the labels are the simulator's.
struct SimRequest {
  std::string scene = "hall";
  std::string sensor = "os0-128";
  std::uint32_t seed = 1;
  int index = 0;
  float step_m = hfsd::sim::kDefaultFrameStep;
  float mount_height = 0.0F;
  float given_height = std::numeric_limits<float>::quiet_NaN();
};
/// Throws EvalError when built without hfsd_sim, UsageError for an unknown scene/sensor.
Frame simulateFrame(const SimRequest& request);

}  // namespace eval
}  // namespace hfsd
