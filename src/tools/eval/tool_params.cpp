#include "tools/eval/tool_params.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "hfsd/cloud_view.hpp"
#include "tools/eval/errors.hpp"
#include "hfsd/param_table.hpp"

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

std::vector<std::string> paramOverrideNames() {
  std::vector<std::string> names;
  for (const hfsd::ParamSpec& s : hfsd::paramTable()) {
    if (std::string(s.group) == "detector") names.emplace_back(s.name);
  }
  names.emplace_back("ransac_distance");
  names.emplace_back("ransac_iterations");
  return names;
}

std::string paramListText() {
  const RansacOptions ransac;
  return "--param name=value, the detector's parameters (README \"Parameters\"):\n" +
         hfsd::paramHelp(hfsd::paramTable(), "detector") +
         "and the RANSAC baseline's:\n  ransac_distance = " + hfsd::formatParamNumber(ransac.distance_threshold) +
         " m  (> 0)\n      plane inlier distance\n" + "  ransac_iterations = " + std::to_string(ransac.max_iterations) +
         "  (>= 1)\n      RANSAC iterations\n";
}

void applyParamOverride(ToolParams& p, const std::string& assignment) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw UsageError("--param '" + assignment + "': expected name=value");
  }
  const std::string name = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  const std::string what = "--param " + name;
  if (name == "ransac_distance") {
    const float v = parseFloat(value, what);
    if (!(v > 0.0F)) throw UsageError(what + ": must be > 0, got " + value);
    p.ransac.distance_threshold = v;
    return;
  }
  if (name == "ransac_iterations") {
    const int v = parseInt(value, what);
    if (v < 1) throw UsageError(what + ": must be >= 1, got " + value);
    p.ransac.max_iterations = v;
    return;
  }
  const hfsd::ParamSpec* spec = hfsd::findParam(name);
  if (!spec || std::string(spec->group) != "detector") {
    std::string known;
    for (const std::string& n : paramOverrideNames()) known += (known.empty() ? "" : ", ") + n;
    throw UsageError("unknown --param name '" + name + "' (known: " + known + ")");
  }
  // The table parses and range-checks; the tools apply the sensor geometry directly to the
  // beam model they start from (a preset or the simulator's), in the order given.
  hfsd::ParamSet s;
  s.detector = p.detector;
  try {
    hfsd::setParam(s, name, value);
  } catch (const hfsd::InvalidInput& e) {
    throw UsageError("--param " + std::string(e.what()));
  }
  hfsd::SensorModel& m = p.detector.sensor;
  if (name == "sensor") {
    m = hfsd::sensorPreset(s.sensor);
  } else if (name == "rows") {
    m.rows = s.rows;
  } else if (name == "cols") {
    m.cols = s.cols;
  } else if (name == "fov_up") {
    m.fov_up_deg = s.fov_up;
  } else if (name == "fov_down") {
    m.fov_down_deg = s.fov_down;
  } else {
    p.detector = s.detector;
  }
}

}  // namespace eval
}  // namespace hfsd
