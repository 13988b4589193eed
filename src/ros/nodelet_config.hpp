// The detector nodelet's settings from a dynamic_reconfigure config and the parameter server:
// every value goes through the core's parameter table (hfsd/param_table.hpp), which parses and
// range-checks it.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <ros/node_handle.h>

#include "hfsd/HFSDConfig.h"
#include "ros/nodelet_settings.hpp"

namespace hfsd {

/// The table's values of `config` (every dynamic_reconfigure parameter by name).
/// Throws InvalidInput naming the first value that is refused or unusable.
ParamSet paramSetFrom(const HFSDConfig& config);

/// Settings of `config` (paramSetFrom, then settingsFrom).
Settings settingsFrom(const HFSDConfig& config);

/// The table's defaults with the named parameters read from `nh` where set (the ones read
/// once at load: queue_size, error_log_period). A value the table refuses keeps its default
/// and is reported through `error` ("refused parameter ...: ...; using the default ...").
ParamSet readAtLoad(const ros::NodeHandle& nh, const std::vector<std::string>& names,
                    const std::function<void(const std::string&)>& error);

}  // namespace hfsd
