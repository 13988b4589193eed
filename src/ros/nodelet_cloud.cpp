#include "ros/nodelet_cloud.hpp"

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

}  // namespace hfsd
