// What one dynamic_reconfigure config means to hfsd/FreeSpaceNodelet: every value goes
// through the core's parameter table (hfsd/param_table.hpp), which parses and range-checks it.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <ros/node_handle.h>

#include <std_msgs/Header.h>

#include "hfsd/HFSDConfig.h"
#include "hfsd/param_table.hpp"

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

/// The table's values of `config` (every dynamic_reconfigure parameter by name).
/// Throws InvalidInput naming the first value that is refused or unusable.
ParamSet paramSetFrom(const HFSDConfig& config);

/// Settings of a checked parameter set.
Settings settingsFrom(const ParamSet& set);

/// Both of the above.
Settings settingsFrom(const HFSDConfig& config);

/// The table's defaults with the named parameters read from `nh` where set (the ones read
/// once at load: queue_size, error_log_period). A value the table refuses keeps its default
/// and is reported through `error` ("refused parameter ...: ...; using the default ...").
ParamSet readAtLoad(const ros::NodeHandle& nh, const std::vector<std::string>& names,
                    const std::function<void(const std::string&)>& error);

/// What is wrong with a header the detector could otherwise use; "" when nothing.
std::string checkHeader(const std_msgs::Header& h);

}  // namespace hfsd
