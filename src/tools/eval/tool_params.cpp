#include "hfsd/eval/tool_params.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "hfsd/cloud_view.hpp"
#include "hfsd/eval/errors.hpp"

namespace hfsd {
namespace eval {

float parseFloat(const std::string& text, const std::string& what) {
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (text.empty() || end != begin + text.size() || errno == ERANGE || !std::isfinite(v) ||
      std::abs(v) > std::numeric_limits<float>::max()) {
    throw UsageError(what + ": '" + text + "' is not a finite number");
  }
  return static_cast<float>(v);
}

int parseInt(const std::string& text, const std::string& what) {
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(begin, &end, 10);
  if (text.empty() || end != begin + text.size() || errno == ERANGE || v < std::numeric_limits<int>::min() ||
      v > std::numeric_limits<int>::max()) {
    throw UsageError(what + ": '" + text + "' is not an integer");
  }
  return static_cast<int>(v);
}

namespace {

// Float fields of hfsd::Params that --param may set, by name (one line per field).
struct FloatField {
  const char* name;
  float hfsd::Params::*member;
};
const FloatField kFloatFields[] = {
    {"normal_z_min", &hfsd::Params::normal_z_min},
    {"sigma_factor", &hfsd::Params::sigma_factor},
    {"min_range", &hfsd::Params::min_range},
    {"max_range", &hfsd::Params::max_range},
    // method local
    {"ground_height", &hfsd::Params::ground_height},
    {"ground_search", &hfsd::Params::ground_search},
    {"tight_tolerance", &hfsd::Params::tight_tolerance},
    {"height_tolerance", &hfsd::Params::height_tolerance},
    {"tolerance_slope", &hfsd::Params::tolerance_slope},
    {"local_normal_z_min", &hfsd::Params::local_normal_z_min},
    {"step_height", &hfsd::Params::step_height},
    {"step_normal_z_min", &hfsd::Params::step_normal_z_min},
    {"reflection_depth", &hfsd::Params::reflection_depth},
    {"min_step_surface", &hfsd::Params::min_step_surface},
    {"max_gradient", &hfsd::Params::max_gradient},
    {"height_noise", &hfsd::Params::height_noise},
    {"stencil_range_ratio", &hfsd::Params::stencil_range_ratio},
    {"down_slope", &hfsd::Params::down_slope},
    {"neighbour_band", &hfsd::Params::neighbour_band},
};

}  // namespace

std::vector<std::string> paramOverrideNames() {
  std::vector<std::string> names;
  for (const FloatField& f : kFloatFields) names.emplace_back(f.name);
  for (const char* n : {"rows", "cols", "fov_up", "fov_down", "projection", "row_source", "threads", "ransac_distance",
                        "ransac_iterations"}) {
    names.emplace_back(n);
  }
  return names;
}

void applyParamOverride(ToolParams& p, const std::string& assignment) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw UsageError("--param '" + assignment + "': expected name=value");
  }
  const std::string name = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  const std::string what = "--param " + name;
  hfsd::Params& d = p.detector;
  for (const FloatField& f : kFloatFields) {
    if (name == f.name) {
      d.*f.member = parseFloat(value, what);
      return;
    }
  }
  if (name == "rows") {
    d.sensor.rows = parseInt(value, what);
  } else if (name == "cols") {
    d.sensor.cols = parseInt(value, what);
  } else if (name == "fov_up") {
    d.sensor.fov_up_deg = parseFloat(value, what);
  } else if (name == "fov_down") {
    d.sensor.fov_down_deg = parseFloat(value, what);
  } else if (name == "projection") {
    try {
      d.projection = hfsd::parseProjection(value);
    } catch (const hfsd::InvalidInput& e) {
      throw UsageError(what + ": " + e.what());
    }
  } else if (name == "row_source") {
    try {
      d.row_source = hfsd::parseRowSource(value);
    } catch (const hfsd::InvalidInput& e) {
      throw UsageError(what + ": " + e.what());
    }
  } else if (name == "threads") {
    d.threads = parseInt(value, what);
  } else if (name == "ransac_distance") {
    const float v = parseFloat(value, what);
    if (!(v > 0.0F)) throw UsageError(what + ": must be > 0, got " + value);
    p.ransac.distance_threshold = v;
  } else if (name == "ransac_iterations") {
    const int v = parseInt(value, what);
    if (v < 1) throw UsageError(what + ": must be >= 1, got " + value);
    p.ransac.max_iterations = v;
  } else {
    std::string known;
    for (const std::string& n : paramOverrideNames()) known += (known.empty() ? "" : ", ") + n;
    throw UsageError("unknown --param name '" + name + "' (known: " + known + ")");
  }
}

}  // namespace eval
}  // namespace hfsd
