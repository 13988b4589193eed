#include "ros/nodelet_settings.hpp"

namespace hfsd {

std::string stripSlash(const std::string& frame) { return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame; }

Settings settingsFrom(const NodeletParams& set) {
  Settings s;
  s.params = resolveSensor(set);
  s.params.keep_normals = false;  // switched on per cloud while someone subscribes to `normals`
  const WrapperParams& w = set.wrapper;
  s.target_frame = w.target_frame;
  s.output_in_sensor_frame = w.output_frame == "sensor";
  s.organized_output = w.organized_output;
  s.tf_timeout = w.tf_timeout;
  s.log_clouds = w.log_clouds;
  s.grid = set.grid;
  s.grid_frame = w.grid_frame;
  s.clusters = set.clusters;
  // What is in the way: the grid's height band (no ceiling or overhead beam is a cluster).
  s.clusters.min_height = s.grid.min_height;
  s.clusters.max_height = s.grid.max_height;
  return s;
}

std::string checkHeader(const std_msgs::Header& h) {
  if (stripSlash(h.frame_id).empty()) return "header.frame_id is empty: no sensor frame to transform from";
  if (h.stamp.isZero()) return "header.stamp is zero: no acquisition time to look the transform up at";
  return {};
}

}  // namespace hfsd
