// The ROS layer's parameter rows: the detector nodelet's own settings (group "wrapper") next to
// the core's table, and hfsd/GridFusionNodelet's (group "fusion"). Plain C++ (no ROS headers),
// so the generator of cfg/HFSD.cfg, config/hfsd.yaml and the README's tables (hfsd_gen_params)
// and the fuzz harnesses build without catkin.
#pragma once

#include <string>

#include "hfsd/param_table.hpp"

namespace hfsd {

/// Settings of hfsd/FreeSpaceNodelet that the core does not use; defaults here are the rows'.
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

/// Every private parameter of hfsd/FreeSpaceNodelet: the core's and the wrapper's.
struct NodeletParams : ParamSet {
  WrapperParams wrapper;
};

/// The nodelet's table: the core's rows (coreParamTable()), then the wrapper's.
const ParamTable<NodeletParams>& nodeletParamTable();

/// checkParamSet of the core part, then the wrapper's own rules; "" when usable.
std::string checkNodeletParams(const NodeletParams& set);

/// Private parameters of hfsd/GridFusionNodelet (read once at load). Its `inputs` (a list of
/// topics) is no row: the nodelet reads it itself.
struct FusionParams {
  std::string frame = "base_link";  ///< output frame, z up
  std::string centre_frame;         ///< "" = frame
  std::string fixed_frame;          ///< "" = each input at its own stamp
  GridParams grid;                  ///< resolution and size only
  double max_age = 0.5;             ///< s
  int tf_queue_size = 2;            ///< grids per input
};

const ParamTable<FusionParams>& fusionParamTable();

/// A frame set, checkGridParams of the grid; "" when usable.
std::string checkFusionParams(const FusionParams& set);

}  // namespace hfsd
