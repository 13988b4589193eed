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

/// The known name closest to `name` (fewest single-character edits; the first of a tie).
std::string closestName(const std::string& name, const std::vector<std::string>& known);

/// The start-up check of every private parameter under `pnh`, before anything reads them:
/// each parameter of the table is checked for type and range (no rounding: 2.5 is no int);
/// a refused one is reported through `error` naming the value, what is allowed and the
/// default used instead, and the default is written to the parameter server in its place, so
/// dynamic_reconfigure reads the default and `rosparam get` shows what is used. A usable
/// value is written back with the table's type. Values that are fine alone but not together
/// (max_range <= min_range, ...) are reverted to their defaults one at a time, in table
/// order, until the set is usable. A name that is neither in the table nor in `also_known`
/// gets a warning naming the closest known one. Returns the values in use.
ParamSet checkPrivateParams(ros::NodeHandle& pnh, const std::vector<std::string>& also_known,
                            const std::function<void(const std::string&)>& error,
                            const std::function<void(const std::string&)>& warning);

/// The table's ranges of the dynamic_reconfigure parameters as min and max configs (the
/// descriptions rqt_reconfigure and dynparam show); the cfg declares none, so that
/// dynamic_reconfigure never clamps a value: the table refuses it instead.
void rangesOf(HFSDConfig& min, HFSDConfig& max);

}  // namespace hfsd
