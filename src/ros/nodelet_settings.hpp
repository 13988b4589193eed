// What the detector nodelet's settings are and the checks of a cloud's header: plain values
// and functions, no node handle and no dynamic_reconfigure (nodelet_config.hpp reads them from
// a config or the parameter server), so the fuzz harnesses build them without catkin.
#pragma once

#include <string>

#include <std_msgs/Header.h>

#include "ros/nodelet_params.hpp"

namespace hfsd {

/// "/base_link" -> "base_link" (tf2 frames have no leading slash).
std::string stripSlash(const std::string& frame);

/// The nodelet's view of a configuration.
struct Settings {
  Params params;  ///< sensor geometry resolved, keep_normals false
  std::string target_frame = "base_link";
  bool output_in_sensor_frame = false;
  bool organized_output = false;
  double tf_timeout = 0.1;
  bool log_clouds = false;
  GridParams grid;
  std::string grid_frame;  ///< "" = target_frame
  ClusterParams clusters;  ///< height band = the grid's
};

/// Settings of a checked parameter set.
Settings settingsFrom(const NodeletParams& set);

/// What is wrong with a header the detector could otherwise use; "" when nothing.
std::string checkHeader(const std_msgs::Header& h);

}  // namespace hfsd
