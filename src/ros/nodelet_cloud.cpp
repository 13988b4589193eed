#include "ros/nodelet_cloud.hpp"

#include <algorithm>
#include <cstdio>
#include <string>

#include "ros/cloud_conversion.hpp"

namespace hfsd {

CloudView checkArriving(const sensor_msgs::PointCloud2& msg) {
  const CloudView view = ros_conversion::viewOf(msg);  // zero-copy, throws on a bad layout
  const std::string header_problem = checkHeader(msg.header);
  if (!header_problem.empty()) throw InvalidInput(header_problem);
  return view;
}

const Result& detectAndBuild(FreeSpaceDetector& detector, const sensor_msgs::PointCloud2& in, const CloudView& view,
                             const Settings& s, const Eigen::Isometry3d& sensor_to_target,
                             const std::optional<Eigen::Isometry3d>& target_to_grid, const WantedOutputs& want,
                             OutputBuilders& builders, Outputs& out) {
  // The caller's previous messages are let go first: a pool reuses only what nobody holds.
  out = Outputs();
  // The normals image costs time; the detector makes it only while it is wanted.
  if (detector.params().keep_normals != want.normals) {
    Params p = detector.params();
    p.keep_normals = want.normals;
    detector.setParams(p);
  }
  const Result& result = detector.detect(view, sensor_to_target.cast<float>());
  out = buildOutputs(in, view, result, s, sensor_to_target, target_to_grid, want, builders);
  return result;
}

std::string cloudLine(const sensor_msgs::PointCloud2& in, const Result& r, double ms) {
  const std::size_t valid = r.n_ground + r.n_obstacle;
  const double ground_pct = valid ? 100.0 * static_cast<double>(r.n_ground) / static_cast<double>(valid) : 0.0;
  const char* format = "cloud %.3f '%s': %zu points, %zu valid, ground %zu (%.1f %% of valid), obstacles %zu, %.1f ms";
  const auto print = [&](char* out, std::size_t size) {
    return std::snprintf(out, size, format, in.header.stamp.toSec(), in.header.frame_id.c_str(), r.n_points, valid,
                         r.n_ground, ground_pct, r.n_obstacle, ms);
  };
  std::string line(static_cast<std::size_t>(std::max(print(nullptr, 0), 0)), '\0');
  print(line.data(), line.size() + 1);  // the terminating NUL goes into std::string's own
  return line;
}

std::string noReturnText(const sensor_msgs::PointCloud2& in) {
  return "cloud from '" + ros_conversion::printable(in.header.frame_id) + "' (" + std::to_string(in.width) + " x " +
         std::to_string(in.height) +
         ") has no valid return: every point is NaN, Inf, (0, 0, 0) or outside [min_range, max_range]";
}

std::string badRingsText(const sensor_msgs::PointCloud2& in, std::size_t bad_rings, int rows) {
  return "cloud from '" + ros_conversion::printable(in.header.frame_id) + "': " + std::to_string(bad_rings) +
         " points have a ring that is no image row (rows " + std::to_string(rows) +
         ": negative, too large, fractional or NaN); they are invalid. Check the sensor preset / rows or set "
         "row_source to inclination";
}

std::string timeJumpText(double back) {
  char text[64];
  std::snprintf(text, sizeof text, "%.3f", back);
  return std::string("ros::Time jumped back by ") + text +
         " s (a looping rosbag?): transforms from before the jump are discarded, clouds are processed again once tf "
         "arrives for the new time";
}

}  // namespace hfsd
