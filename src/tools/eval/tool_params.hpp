// `--param name=value` overrides shared by hfsd_eval and hfsd_bench.
#pragma once

#include <string>
#include <vector>

#include "tools/eval/ransac_baseline.hpp"
#include "hfsd/params.hpp"

namespace hfsd {
namespace eval {

struct ToolParams {
  hfsd::Params detector;
  RansacOptions ransac;  ///< min_range / max_range are taken from `detector` by syncRanges()

  void syncRanges() {
    ransac.min_range = detector.min_range;
    ransac.max_range = detector.max_range;
  }
};

/// Names accepted by applyParamOverride.
std::vector<std::string> paramOverrideNames();

/// What --list-params prints: every name applyParamOverride accepts with its default, unit,
/// range or choices and meaning (the detector's rows of the parameter table, then RANSAC's).
std::string paramListText();

/// Applies "name=value": any detector parameter of hfsd::paramTable() (parsed and range
/// checked there; rows, cols, fov_up, fov_down and sensor change the beam model the tool
/// started from), ransac_distance (m), ransac_iterations. Throws UsageError for an unknown
/// name or a value the table refuses; cross-parameter checks are hfsd::validateParams'.
void applyParamOverride(ToolParams& params, const std::string& assignment);

/// Strict number parsing; throw UsageError naming `what`.
float parseFloat(const std::string& text, const std::string& what);
int parseInt(const std::string& text, const std::string& what);

}  // namespace eval
}  // namespace hfsd
