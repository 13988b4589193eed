// The nodelets' settings from a dynamic_reconfigure config and the parameter server: every
// value goes through a parameter table (hfsd/param_table.hpp, ros/nodelet_params.hpp), which
// parses and range-checks it.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <ros/node_handle.h>

#include "hfsd/HFSDConfig.h"
#include "ros/nodelet_params.hpp"
#include "ros/nodelet_settings.hpp"

namespace hfsd {

/// The table's values of `config` (every dynamic_reconfigure parameter by name).
/// Throws InvalidInput naming the first value that is refused or unusable.
NodeletParams paramSetFrom(const HFSDConfig& config);

/// Settings of `config` (paramSetFrom, then settingsFrom).
Settings settingsFrom(const HFSDConfig& config);

/// The known name closest to `name` (fewest single-character edits; the first of a tie).
std::string closestName(const std::string& name, const std::vector<std::string>& known);

/// The private parameter `s` of `pnh` as the table's text; false when it is not set. `why`
/// names the problem when its type does not fit the row's (a string for a number, ...).
bool privateParamText(ros::NodeHandle& pnh, const ParamSpec& s, std::string& text, std::string& why);

/// Writes the row's value `text` to the parameter server with the row's type.
void writePrivateParam(ros::NodeHandle& pnh, const ParamSpec& s, const std::string& text);

/// Warns (through `warning`) about every name under `pnh` that is not in `known`, naming the
/// closest known one.
void warnUnknownParams(ros::NodeHandle& pnh, const std::vector<std::string>& known,
                       const std::function<void(const std::string&)>& warning);

/// The start-up check of every private parameter under `pnh`, before anything reads them:
/// each row of `table` is checked for type and range (no rounding: 2.5 is no int); a refused
/// one is reported through `error` naming the value, what is allowed and the default used
/// instead, and the default is written to the parameter server in its place, so
/// dynamic_reconfigure reads the default and `rosparam get` shows what is used. A usable
/// value is written back with the table's type. Values that are fine alone but not together
/// (`check` says what is wrong: max_range <= min_range, ...) are reverted to their defaults
/// one at a time, in table order, until the set is usable. A name that is neither in the
/// table nor in `also_known` gets a warning naming the closest known one. Returns the values
/// in use.
template <class Set>
Set checkPrivateParams(ros::NodeHandle& pnh, const ParamTable<Set>& table,
                       const std::function<std::string(const Set&)>& check, const std::vector<std::string>& also_known,
                       const std::function<void(const std::string&)>& error,
                       const std::function<void(const std::string&)>& warning) {
  const Set defaults{};
  Set set{};
  std::vector<const ParamSpec*> present;  // table order
  for (const ParamSpec& s : table.specs()) {
    std::string text, why;
    if (!privateParamText(pnh, s, text, why)) continue;
    present.push_back(&s);
    if (why.empty()) {
      try {
        table.set(set, s.name, text);
      } catch (const InvalidInput& e) {
        why = e.what();
      }
    }
    if (!why.empty()) error("refused parameter ~" + why + "; using the default " + table.get(defaults, s.name));
  }
  // Together: revert the first value (in table order) whose default makes the set usable, until it is.
  for (std::string problem = check(set); !problem.empty(); problem = check(set)) {
    const ParamSpec* culprit = nullptr;
    for (const ParamSpec* s : present) {
      if (table.get(set, s->name) == table.get(defaults, s->name)) continue;
      Set trial = set;
      table.set(trial, s->name, table.get(defaults, s->name));
      if (check(trial) != problem) {
        culprit = s;
        break;
      }
    }
    if (!culprit) {  // nothing the user set is to blame (cannot happen with the table's defaults)
      error("unusable parameters: " + problem + "; using the defaults");
      set = defaults;
      break;
    }
    error("refused parameter ~" + std::string(culprit->name) + ": " + table.get(set, culprit->name) + " (" + problem +
          "); using the default " + table.get(defaults, culprit->name));
    table.set(set, culprit->name, table.get(defaults, culprit->name));
  }
  for (const ParamSpec* s : present) writePrivateParam(pnh, *s, table.get(set, s->name));
  std::vector<std::string> known(also_known);
  for (const ParamSpec& s : table.specs()) known.emplace_back(s.name);
  warnUnknownParams(pnh, known, warning);
  return set;
}

/// The table's ranges of the dynamic_reconfigure parameters as min and max configs (the
/// descriptions rqt_reconfigure and dynparam show); the cfg declares none, so that
/// dynamic_reconfigure never clamps a value: the table refuses it instead.
void rangesOf(HFSDConfig& min, HFSDConfig& max);

}  // namespace hfsd
