#include "ros/nodelet_params.hpp"

namespace hfsd {
namespace {

template <class Set, class F>
ParamRow<Set> row(const char* name, const char* unit, double min, double max, const char* choices, const char* group,
                  bool live, const char* meaning, F f) {
  return paramRow<Set>(name, unit, min, max, choices, group, live, meaning, f);
}

constexpr bool kLive = true, kAtLoad = false;

std::vector<ParamRow<NodeletParams>> nodeletRows() {
  using N = NodeletParams;
  std::vector<ParamRow<N>> rows = liftRows<N>(coreParamTable().rows(), [](N& n) -> ParamSet& { return n; });
  const std::vector<ParamRow<N>> wrapper = {
      row<N>(
          "target_frame", "", 0, 0, "", "wrapper", kLive, "vehicle frame, z up (REP-103)",
          [](N & n) -> auto& { return n.wrapper.target_frame; }),
      row<N>(
          "output_frame", "", 0, 0, "target|sensor", "wrapper", kLive,
          "`target` or `sensor`: frame of the ground/obstacles x/y/z",
          [](N & n) -> auto& { return n.wrapper.output_frame; }),
      row<N>(
          "organized_output", "", 0, 0, "", "wrapper", kLive,
          "keep H × W in ground/obstacles, NaN x/y/z for non-members",
          [](N & n) -> auto& { return n.wrapper.organized_output; }),
      row<N>(
          "tf_timeout", "s", 0, 3600, "", "wrapper", kLive,
          "longest a cloud waits in the tf queue for its sensor → target transform (in ros::Time: simulated "
          "seconds under `use_sim_time`); no thread waits",
          [](N & n) -> auto& { return n.wrapper.tf_timeout; }),
      row<N>(
          "log_clouds", "", 0, 0, "", "wrapper", kLive, "one info line per processed cloud",
          [](N & n) -> auto& { return n.wrapper.log_clouds; }),
      row<N>(
          "grid_frame", "", 0, 0, "", "wrapper", kLive,
          "frame of `free_space_grid` (z up, e.g. `odom`); empty: `target_frame`",
          [](N & n) -> auto& { return n.wrapper.grid_frame; }),
      row<N>(
          "queue_size", "", 1, 1000, "", "wrapper", kAtLoad, "input queue (1: the newest cloud wins)",
          [](N & n) -> auto& { return n.wrapper.queue_size; }),
      row<N>(
          "tf_queue_size", "clouds", 1, 1000, "", "wrapper", kAtLoad,
          "clouds waiting for their transforms at most; one more drops the oldest",
          [](N & n) -> auto& { return n.wrapper.tf_queue_size; }),
      row<N>(
          "error_log_period", "s", 0, 1e9, "", "wrapper", kAtLoad,
          "the same cause of a dropped cloud is logged again after this at the earliest (0: every time)",
          [](N & n) -> auto& { return n.wrapper.error_log_period; }),
      row<N>(
          "lazy", "", 0, 0, "", "wrapper", kAtLoad, "subscribe to `points` only while an output has a subscriber",
          [](N & n) -> auto& { return n.wrapper.lazy; }),
  };
  rows.insert(rows.end(), wrapper.begin(), wrapper.end());
  return rows;
}

// The core's grid row `name` on the fusion's grid (same range and meaning, group "fusion").
template <class F>
ParamRow<FusionParams> gridRow(const char* name, F f) {
  const ParamSpec& s = *findParam(name);
  return row<FusionParams>(s.name, s.unit, s.min, s.max, s.choices, "fusion", kAtLoad, s.meaning, f);
}

std::vector<ParamRow<FusionParams>> fusionRows() {
  using F = FusionParams;
  return {
      row<F>(
          "frame", "", 0, 0, "", "fusion", kAtLoad, "output frame, z up", [](F & f) -> auto& { return f.frame; }),
      row<F>(
          "centre_frame", "", 0, 0, "", "fusion", kAtLoad,
          "the grid is centred on this frame's origin; empty: `frame` (with `frame` `odom`: set it to "
          "`base_link`)",
          [](F & f) -> auto& { return f.centre_frame; }),
      row<F>(
          "fixed_frame", "", 0, 0, "", "fusion", kAtLoad,
          "empty: each input is transformed into `frame` at its own stamp; e.g. `odom`: moved from its stamp to "
          "the output's through it (a moving vehicle whose sensors fire at different times)",
          [](F & f) -> auto& { return f.fixed_frame; }),
      gridRow(
          "grid_resolution", [](F & f) -> auto& { return f.grid.resolution; }),
      gridRow(
          "grid_size", [](F & f) -> auto& { return f.grid.size; }),
      row<F>(
          "max_age", "s", 0, 3600, "", "fusion", kAtLoad, "an input older than this relative to the newest is left out",
          [](F & f) -> auto& { return f.max_age; }),
      row<F>(
          "tf_queue_size", "grids", 1, 1000, "", "fusion", kAtLoad,
          "grids of one input waiting for their transforms at most; a newer one pushes the oldest out",
          [](F & f) -> auto& { return f.tf_queue_size; }),
  };
}

}  // namespace

const ParamTable<NodeletParams>& nodeletParamTable() {
  static const ParamTable<NodeletParams> table(nodeletRows());
  return table;
}

std::string checkNodeletParams(const NodeletParams& set) {
  const std::string e = checkParamSet(set);
  if (!e.empty()) return e;
  const WrapperParams& w = set.wrapper;
  if (w.target_frame.empty() || w.target_frame == "/") return "target_frame is empty";
  if (w.output_frame != "target" && w.output_frame != "sensor") {
    return "output_frame '" + w.output_frame + "' is neither 'target' nor 'sensor'";
  }
  if (!(w.tf_timeout >= 0.0)) return "tf_timeout " + formatParamNumber(w.tf_timeout) + " must be >= 0";
  return {};
}

const ParamTable<FusionParams>& fusionParamTable() {
  static const ParamTable<FusionParams> table(fusionRows());
  return table;
}

std::string checkFusionParams(const FusionParams& set) {
  if (set.frame.empty()) return "frame is empty";
  return checkGridParams(set.grid);
}

}  // namespace hfsd
