// `--param name=value` overrides shared by hfsd_eval and hfsd_bench.
#pragma once

#include <string>
#include <vector>

#include "hfsd/eval/ransac_baseline.hpp"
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

/// Applies "name=value": normal_z_min, sigma_factor, min_range, max_range, rows, cols,
/// fov_up, fov_down (degrees), projection (auto|organized|spherical), row_source
/// (inclination|firing_order|auto), the float fields of method local (ground_height,
/// tight_tolerance, height_tolerance, tolerance_slope, local_normal_z_min, step_height,
/// step_normal_z_min, min_step_surface, max_gradient, height_noise, stencil_range_ratio,
/// reflection_depth, down_slope, neighbour_band), ransac_distance (m), ransac_iterations.
/// Throws UsageError for an unknown name or a malformed value (the whole value must parse).
/// Range checks are left to hfsd::validateParams.
void applyParamOverride(ToolParams& params, const std::string& assignment);

/// Strict number parsing; throw UsageError naming `what`.
float parseFloat(const std::string& text, const std::string& what);
int parseInt(const std::string& text, const std::string& what);

}  // namespace eval
}  // namespace hfsd
