// The one parameter table: every parameter of the detector, the free-space grid, the obstacle
// clusters and the ROS wrapper, declared once (name, type, default, unit, valid range, meaning).
// Tools' `--param`, the nodelet's dynamic_reconfigure mapping and the README's tables are
// driven by it or tested against it (test_params).
#pragma once

#include <string>
#include <vector>

#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "hfsd/params.hpp"

namespace hfsd {

/// Settings of the ROS wrapper that the core does not use (kept here so that one table holds
/// every parameter a user can set).
struct WrapperParams {
  std::string target_frame = "base_link";  ///< vehicle frame, z up
  std::string output_frame = "target";     ///< "target" or "sensor": frame of the output clouds' x/y/z
  bool organized_output = false;           ///< keep H x W in ground/obstacles (NaN for non-members)
  double tf_timeout = 0.1;                 ///< s, longest a cloud waits in the tf queue for its transform
  bool log_clouds = false;                 ///< one info line per processed cloud
  std::string grid_frame;                  ///< frame of free_space_grid; "" = target_frame
  int queue_size = 1;                      ///< input queue (read once at load)
  int tf_queue_size = 10;                  ///< clouds waiting for their transforms at most (read once)
  double error_log_period = 5.0;           ///< s; a cause of a dropped cloud is logged again after this (read once)
  bool lazy = true;                        ///< subscribe only while someone listens (read once at load)
};

/// Every value the table sets. The sensor geometry is a preset plus overrides (0 = the
/// preset's value), resolved into `detector.sensor` by resolveSensor().
struct ParamSet {
  Params detector;
  std::string sensor = "kitti";  ///< preset name (sensorPreset)
  int rows = 0;                  ///< 0: the preset's
  int cols = 0;                  ///< 0: the preset's
  float fov_up = 0.0F;           ///< deg; fov_up = fov_down = 0: the preset's
  float fov_down = 0.0F;
  GridParams grid;
  ClusterParams clusters;  ///< min/max_height are the grid's (the nodelet copies them)
  WrapperParams wrapper;
};

enum class ParamType { Double, Int, Bool, String };

/// One row of the table.
struct ParamSpec {
  const char* name;
  ParamType type;
  const char* default_text;  ///< the default as written in config/hfsd.yaml
  const char* unit;          ///< "" when unitless
  double min, max;           ///< valid range, inclusive (numbers only)
  const char* choices;       ///< String: the accepted values separated by '|', "" = any
  const char* group;         ///< "detector", "grid", "clusters" or "wrapper"
  const char* meaning;       ///< one line
  bool live;                 ///< changeable with dynamic_reconfigure (else read once at load)
};

/// The table, in the order of config/hfsd.yaml.
const std::vector<ParamSpec>& paramTable();

/// The row of `name`, nullptr when there is none.
const ParamSpec* findParam(const std::string& name);

/// Sets one parameter from its text ("0.25", "local", "true"). Refuses (throws InvalidInput,
/// `set` unchanged) an unknown name, a value that does not parse, a number outside the valid
/// range or a string outside the choices; the message names the parameter, the value and
/// what is accepted, e.g. "normal_z_min: 1.5 is outside [0, 1]".
void setParam(ParamSet& set, const std::string& name, const std::string& value);

/// The value of one parameter as text (numbers with enough digits to read back exactly).
std::string getParam(const ParamSet& set, const std::string& name);

/// Applies "name=value" (a tool's --param); throws InvalidInput as setParam.
void applyAssignment(ParamSet& set, const std::string& assignment);

/// `base` with the overrides of `set`: rows / cols when > 0, fov_up / fov_down unless both 0.
SensorModel applySensorOverrides(const SensorModel& base, const ParamSet& set);

/// set.detector with its sensor geometry from set.sensor's preset and the overrides.
/// Throws InvalidInput for an unknown preset.
Params resolveSensor(const ParamSet& set);

/// Empty when the whole set is usable (checkParams of the resolved detector parameters,
/// checkGridParams, checkClusterParams, the wrapper's values), else what is wrong.
std::string checkParamSet(const ParamSet& set);

}  // namespace hfsd
