#include "hfsd/param_table.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "hfsd/cloud_view.hpp"

namespace hfsd {
namespace {

// Where a row's value lives in a ParamSet: exactly one accessor is set.
struct Access {
  float& (*f32)(ParamSet&) = nullptr;
  double& (*f64)(ParamSet&) = nullptr;
  int& (*i32)(ParamSet&) = nullptr;
  bool& (*boolean)(ParamSet&) = nullptr;
  std::string& (*text)(ParamSet&) = nullptr;
  // enumerations: to and from their names
  std::string (*get_enum)(const ParamSet&) = nullptr;
  void (*set_enum)(ParamSet&, const std::string&) = nullptr;
};

Access f32(float& (*a)(ParamSet&)) { Access x; x.f32 = a; return x; }
Access f64(double& (*a)(ParamSet&)) { Access x; x.f64 = a; return x; }
Access i32(int& (*a)(ParamSet&)) { Access x; x.i32 = a; return x; }
Access boolean(bool& (*a)(ParamSet&)) { Access x; x.boolean = a; return x; }
Access text(std::string& (*a)(ParamSet&)) { Access x; x.text = a; return x; }
Access enumeration(std::string (*get)(const ParamSet&), void (*set)(ParamSet&, const std::string&)) {
  Access x;
  x.get_enum = get;
  x.set_enum = set;
  return x;
}

struct Row {
  ParamSpec spec;
  Access access;
};

constexpr ParamType D = ParamType::Double, I = ParamType::Int, B = ParamType::Bool, S = ParamType::String;

// The table. Ranges are the values the core accepts (checkParams, checkGridParams,
// checkClusterParams agree: test_params); cross-parameter rules (max_range > min_range,
// grid_min_height < grid_max_height, ...) are left to those checks.
const std::vector<Row>& rows() {
  static const std::vector<Row> r = {
      // --- detector
      {{"method", S, "local", "", 0, 0, "paper|local", "detector",
        "local: height continuity walked outward along each image column; paper: the paper's H-FSD (eq. 7, 8)", true},
       enumeration([](const ParamSet& s) -> std::string { return toString(s.detector.method); },
                   [](ParamSet& s, const std::string& v) { s.detector.method = parseMethod(v); })},
      {{"sensor", S, "kitti", "", 0, 0, "kitti|hdl64|vlp16|os0-32|os0-64|os0-128|os1-32|os1-64|os1-128|os2-32|os2-64|os2-128|pandar64|pandar40p|vlp32c|hdl32",
        "detector", "projection preset (beams, columns, vertical field of view; beam tables: pandar64, pandar40p, vlp32c, hdl32)", true},
       text([](ParamSet& s) -> std::string& { return s.sensor; })},
      {{"projection", S, "auto", "", 0, 0, "auto|organized|spherical", "detector",
        "auto: organized clouds (height > 1) are the image, unorganized ones are projected", true},
       enumeration([](const ParamSet& s) -> std::string { return toString(s.detector.projection); },
                   [](ParamSet& s, const std::string& v) { s.detector.projection = parseProjection(v); })},
      {{"rows", I, "0", "px", 0, 4096, "", "detector", "image height h of the K matrix; 0: from sensor", true},
       i32([](ParamSet& s) -> int& { return s.rows; })},
      {{"cols", I, "0", "px", 0, 65536, "", "detector", "image width w of the K matrix; 0: from sensor", true},
       i32([](ParamSet& s) -> int& { return s.cols; })},
      {{"fov_up", D, "0.0", "deg", -90, 90, "", "detector",
        "inclination of the image's top edge; fov_up = fov_down = 0: from sensor", true},
       f32([](ParamSet& s) -> float& { return s.fov_up; })},
      {{"fov_down", D, "0.0", "deg", -90, 90, "", "detector", "inclination of the image's bottom edge", true},
       f32([](ParamSet& s) -> float& { return s.fov_down; })},
      {{"row_source", S, "auto", "", 0, 0, "inclination|firing_order|auto|ring", "detector",
        "rows of projected points: the K matrix (or the preset's beam table), the ring index from the point order "
        "(KITTI), the cloud's ring field, or auto: the ring field when every ring is a row, else firing order when it "
        "yields exactly `rows` rings",
        true},
       enumeration([](const ParamSet& s) -> std::string { return toString(s.detector.row_source); },
                   [](ParamSet& s, const std::string& v) { s.detector.row_source = parseRowSource(v); })},
      {{"organized_transposed", B, "false", "", 0, 0, "", "detector",
        "organized input whose rows are firings and columns lasers (velodyne_pointcloud)", true},
       boolean([](ParamSet& s) -> bool& { return s.detector.organized_transposed; })},
      {{"normal_z_min", D, "0.90", "", 0, 1, "", "detector", "paper: lower bound of cos(gamma) for V (eq. 7)", true},
       f32([](ParamSet& s) -> float& { return s.detector.normal_z_min; })},
      {{"sigma_factor", D, "1.0", "", 1e-6, 100, "", "detector", "paper: k in |z - mu_V| < k sigma_V (eq. 8)", true},
       f32([](ParamSet& s) -> float& { return s.detector.sigma_factor; })},
      {{"min_range", D, "0.0", "m", 0, 1000, "", "detector", "returns closer than this are invalid", true},
       f32([](ParamSet& s) -> float& { return s.detector.min_range; })},
      {{"max_range", D, "300.0", "m", 0, 10000, "", "detector",
        "returns farther than this are invalid (must exceed min_range)", true},
       f32([](ParamSet& s) -> float& { return s.detector.max_range; })},
      {{"max_points", I, "4194304", "points", 1, 2147483647, "", "detector",
        "larger clouds (width x height) are refused before anything is allocated", true},
       i32([](ParamSet& s) -> int& { return s.detector.max_points; })},
      {{"ground_height", D, "0.0", "m", -100, 100, "", "detector",
        "local: ground height at the vehicle in target_frame", true},
       f32([](ParamSet& s) -> float& { return s.detector.ground_height; })},
      {{"ground_search", D, "1.0", "m", 0, 100, "", "detector",
        "local: estimate the ground height per cloud within +- this of ground_height (0: trust it)", true},
       f32([](ParamSet& s) -> float& { return s.detector.ground_search; })},
      {{"tight_tolerance", D, "0.05", "m", 0, 100, "", "detector", "local: height tolerance of rule (a), any normal",
        true},
       f32([](ParamSet& s) -> float& { return s.detector.tight_tolerance; })},
      {{"height_tolerance", D, "0.10", "m", 0, 100, "", "detector", "local: height tolerance of rule (b)", true},
       f32([](ParamSet& s) -> float& { return s.detector.height_tolerance; })},
      {{"tolerance_slope", D, "0.05", "m/m", 0, 100, "", "detector",
        "local: growth of the (b), (c) tolerances per m of horizontal distance", true},
       f32([](ParamSet& s) -> float& { return s.detector.tolerance_slope; })},
      {{"local_normal_z_min", D, "0.80", "", 0, 1, "", "detector", "local: cos(gamma) bound of rule (b)", true},
       f32([](ParamSet& s) -> float& { return s.detector.local_normal_z_min; })},
      {{"step_height", D, "0.25", "m", 0, 100, "", "detector", "local: largest step onto a flat surface, rule (c)",
        true},
       f32([](ParamSet& s) -> float& { return s.detector.step_height; })},
      {{"step_normal_z_min", D, "0.95", "", 0, 1, "", "detector", "local: cos(gamma) bound of rule (c)", true},
       f32([](ParamSet& s) -> float& { return s.detector.step_normal_z_min; })},
      {{"min_step_surface", D, "1.0", "m", 0, 100, "", "detector",
        "local: smallest extent of a surface reached by a jump up (else an obstacle)", true},
       f32([](ParamSet& s) -> float& { return s.detector.min_step_surface; })},
      {{"max_gradient", D, "0.35", "m/m", 0, 100, "", "detector",
        "local: rise over run allowed from the last ground pixel", true},
       f32([](ParamSet& s) -> float& { return s.detector.max_gradient; })},
      {{"height_noise", D, "0.03", "m", 0, 100, "", "detector",
        "local: height change allowed with no horizontal progress", true},
       f32([](ParamSet& s) -> float& { return s.detector.height_noise; })},
      {{"stencil_range_ratio", D, "1.5", "", 0, 100, "", "detector",
        "local: a normal is trusted only when its stencil's ranges stay within this ratio (0: off, else >= 1)", true},
       f32([](ParamSet& s) -> float& { return s.detector.stencil_range_ratio; })},
      {{"threads", I, "1", "", 1, kMaxThreads, "", "detector",
        "bands each stage runs in on OpenCV's thread pool; 1: one thread (labels identical for any value)", true},
       i32([](ParamSet& s) -> int& { return s.detector.threads; })},
      {{"down_slope", D, "0.15", "m/m", 0, 100, "", "detector",
        "local: growth of rule (b)'s tolerance below the last ground pixel per m of horizontal distance (downhill)",
        true},
       f32([](ParamSet& s) -> float& { return s.detector.down_slope; })},
      {{"neighbour_band", D, "0.12", "m", 0, 100, "", "detector",
        "local: an obstacle pixel this close to its neighbourhood's mean ground height becomes ground (0: off)", true},
       f32([](ParamSet& s) -> float& { return s.detector.neighbour_band; })},
      {{"reflection_depth", D, "0.50", "m", 0, 100, "", "detector",
        "local: points this far below the ground are invalid (reflections), unless level and facing up (a lower "
        "level beyond a drop: ground); 0: keep them",
        true},
       f32([](ParamSet& s) -> float& { return s.detector.reflection_depth; })},
      {{"terrain_class", B, "true", "", 0, 0, "", "detector",
        "local: split the ground into paved (label 1) and terrain (label 3: rough or unpaved, grass, soil); false: "
        "all ground is label 1",
        true},
       boolean([](ParamSet& s) -> bool& { return s.detector.terrain_class; })},
      {{"terrain_roughness", D, "0.008", "m", 1e-6, 1, "", "detector",
        "local: ground is terrain where its roughness along the rings times the relative intensity to the power "
        "terrain_intensity_power exceeds this",
        true},
       f32([](ParamSet& s) -> float& { return s.detector.terrain_roughness; })},
      {{"terrain_intensity_power", I, "2", "", 0, 4, "", "detector",
        "local: weight (exponent) of the ground's intensity relative to the ground under the vehicle; 0: "
        "roughness alone",
        true},
       i32([](ParamSet& s) -> int& { return s.detector.terrain_intensity_power; })},
      {{"terrain_reference_range", D, "10.0", "m", 0.01, 1000, "", "detector",
        "local: the ground within this horizontal distance is the surface the intensity is relative to", true},
       f32([](ParamSet& s) -> float& { return s.detector.terrain_reference_range; })},
      // --- wrapper
      {{"target_frame", S, "base_link", "", 0, 0, "", "wrapper", "vehicle frame, z up (REP-103)", true},
       text([](ParamSet& s) -> std::string& { return s.wrapper.target_frame; })},
      {{"output_frame", S, "target", "", 0, 0, "target|sensor", "wrapper",
        "frame of the ground/obstacles x/y/z: target_frame or the sensor's", true},
       text([](ParamSet& s) -> std::string& { return s.wrapper.output_frame; })},
      {{"organized_output", B, "false", "", 0, 0, "", "wrapper",
        "keep H x W in ground/obstacles, NaN x/y/z for non-members", true},
       boolean([](ParamSet& s) -> bool& { return s.wrapper.organized_output; })},
      {{"tf_timeout", D, "0.1", "s", 0, 3600, "", "wrapper",
        "longest a cloud waits in the tf queue for its sensor -> target_frame transform (no thread waits)", true},
       f64([](ParamSet& s) -> double& { return s.wrapper.tf_timeout; })},
      {{"log_clouds", B, "false", "", 0, 0, "", "wrapper", "one info line per processed cloud", true},
       boolean([](ParamSet& s) -> bool& { return s.wrapper.log_clouds; })},
      // --- grid and clusters
      {{"grid_resolution", D, "0.10", "m", 1e-6, 1000, "", "grid", "free_space_grid: cell size", true},
       f32([](ParamSet& s) -> float& { return s.grid.resolution; })},
      {{"grid_size", D, "40.0", "m", 1e-6, 100000, "", "grid",
        "free_space_grid: side of the square grid, centred on the vehicle (at most 4000 cells a side)", true},
       f32([](ParamSet& s) -> float& { return s.grid.size; })},
      {{"grid_min_height", D, "0.05", "m", -100, 100, "", "grid",
        "obstacle points lower than this above the local ground neither occupy, block nor cluster", true},
       f32([](ParamSet& s) -> float& { return s.grid.min_height; })},
      {{"grid_max_height", D, "2.5", "m", -100, 100, "", "grid",
        "obstacle points higher than this above the local ground neither occupy, block nor cluster", true},
       f32([](ParamSet& s) -> float& { return s.grid.max_height; })},
      {{"grid_see_over_obstacles", B, "false", "", 0, 0, "", "grid",
        "true: floor seen beyond an obstacle is free, only its shadow stays unknown", true},
       boolean([](ParamSet& s) -> bool& { return s.grid.see_over_obstacles; })},
      {{"grid_drop_height", D, "0.15", "m", 0, 100, "", "grid",
        "where the ground ends in a drop deeper than this (dock edge, pit, stairs down) the edge is occupied "
        "(drop_edges); 0: off",
        true},
       f32([](ParamSet& s) -> float& { return s.grid.drop_height; })},
      {{"grid_terrain", S, "not_free", "", 0, 0, "free|cost|not_free", "grid",
        "cells freed by terrain (label 3: grass, soil): not_free (occupied, 100), cost (grid_terrain_cost) or free (0)",
        true},
       enumeration([](const ParamSet& s) -> std::string { return toString(s.grid.terrain); },
                   [](ParamSet& s, const std::string& v) { s.grid.terrain = parseGridTerrain(v); })},
      {{"grid_terrain_cost", I, "50", "", 1, 99, "", "grid",
        "the cell value of terrain with grid_terrain cost (costmap_2d reads 1-99 as a cost with trinary_costmap false)",
        true},
       i32([](ParamSet& s) -> int& { return s.grid.terrain_cost; })},
      {{"grid_frame", S, "", "", 0, 0, "", "wrapper", "frame of free_space_grid (z up, e.g. odom); empty: target_frame",
        true},
       text([](ParamSet& s) -> std::string& { return s.wrapper.grid_frame; })},
      {{"cluster_tolerance", D, "0.40", "m", 1e-6, 1000, "", "clusters",
        "neighbouring obstacle pixels closer than this + 2 beam spacings are one object", true},
       f32([](ParamSet& s) -> float& { return s.clusters.tolerance; })},
      {{"cluster_min_points", I, "10", "points", 1, 1e9, "", "clusters", "smaller groups are no cluster", true},
       i32([](ParamSet& s) -> int& { return s.clusters.min_points; })},
      {{"cluster_max_points", I, "100000", "points", 1, 1e9, "", "clusters",
        "larger groups are no cluster (walls, racks)", true},
       i32([](ParamSet& s) -> int& { return s.clusters.max_points; })},
      {{"queue_size", I, "1", "", 1, 1000, "", "wrapper", "input queue (1: the newest cloud wins)", false},
       i32([](ParamSet& s) -> int& { return s.wrapper.queue_size; })},
      {{"tf_queue_size", I, "10", "clouds", 1, 1000, "", "wrapper",
        "clouds waiting for their transforms at most; one more drops the oldest", false},
       i32([](ParamSet& s) -> int& { return s.wrapper.tf_queue_size; })},
      {{"error_log_period", D, "5.0", "s", 0, 1e9, "", "wrapper",
        "the same cause of a dropped cloud is logged again after this at the earliest (0: every time)", false},
       f64([](ParamSet& s) -> double& { return s.wrapper.error_log_period; })},
      {{"lazy", B, "true", "", 0, 0, "", "wrapper", "subscribe to `points` only while an output has a subscriber", false},
       boolean([](ParamSet& s) -> bool& { return s.wrapper.lazy; })},
  };
  return r;
}

const Row* findRow(const std::string& name) {
  for (const Row& r : rows()) {
    if (name == r.spec.name) return &r;
  }
  return nullptr;
}

// The shortest text that reads back as the same value (of `digits` significant digits at most).
std::string formatNumber(double v, int digits = 17) {
  char b[40];
  for (int p = 6; p <= digits; ++p) {
    std::snprintf(b, sizeof b, "%.*g", p, v);
    if (std::strtod(b, nullptr) == v) break;
  }
  return b;
}

std::string formatFloat(float v) {
  char b[40];
  for (int p = 6; p <= 9; ++p) {
    std::snprintf(b, sizeof b, "%.*g", p, static_cast<double>(v));
    if (std::strtof(b, nullptr) == v) break;
  }
  return b;
}

std::string rangeText(const ParamSpec& s) { return "[" + formatNumber(s.min) + ", " + formatNumber(s.max) + "]"; }

std::string choicesText(const std::string& choices) {
  std::string out;
  for (char c : choices) out += c == '|' ? std::string(", ") : std::string(1, c);
  return out;
}

bool inChoices(const std::string& value, const std::string& choices) {
  std::size_t start = 0;
  while (start <= choices.size()) {
    const std::size_t end = choices.find('|', start);
    const std::string item = choices.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (item == value) return true;
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return false;
}

double parseNumber(const ParamSpec& s, const std::string& value) {
  const char* begin = value.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (value.empty() || end != begin + value.size() || errno == ERANGE || !std::isfinite(v)) {
    throw InvalidInput(std::string(s.name) + ": '" + value + "' is not a finite number");
  }
  if (s.type == ParamType::Int && v != std::floor(v)) {
    throw InvalidInput(std::string(s.name) + ": '" + value + "' is not an integer");
  }
  if (!(v >= s.min && v <= s.max)) {
    throw InvalidInput(std::string(s.name) + ": " + value + " is outside " + rangeText(s));
  }
  return v;
}

}  // namespace

const std::vector<ParamSpec>& paramTable() {
  static const std::vector<ParamSpec> specs = [] {
    std::vector<ParamSpec> v;
    for (const Row& r : rows()) v.push_back(r.spec);
    return v;
  }();
  return specs;
}

const ParamSpec* findParam(const std::string& name) {
  for (const ParamSpec& s : paramTable()) {
    if (name == s.name) return &s;
  }
  return nullptr;
}

void setParam(ParamSet& set, const std::string& name, const std::string& value) {
  const Row* r = findRow(name);
  if (!r) {
    std::string known;
    for (const Row& row : rows()) known += (known.empty() ? "" : ", ") + std::string(row.spec.name);
    throw InvalidInput("unknown parameter '" + name + "' (known: " + known + ")");
  }
  const ParamSpec& s = r->spec;
  const Access& a = r->access;
  switch (s.type) {
    case ParamType::Double: {
      const double v = parseNumber(s, value);
      if (a.f32) a.f32(set) = static_cast<float>(v);
      if (a.f64) a.f64(set) = v;
      return;
    }
    case ParamType::Int: a.i32(set) = static_cast<int>(parseNumber(s, value)); return;
    case ParamType::Bool:
      if (value == "true" || value == "1") {
        a.boolean(set) = true;
      } else if (value == "false" || value == "0") {
        a.boolean(set) = false;
      } else {
        throw InvalidInput(std::string(s.name) + ": '" + value + "' is not true or false");
      }
      return;
    case ParamType::String:
      if (*s.choices && !inChoices(value, s.choices)) {
        throw InvalidInput(std::string(s.name) + ": '" + value + "' is not one of " + choicesText(s.choices));
      }
      if (a.text) a.text(set) = value;
      if (a.set_enum) a.set_enum(set, value);
      return;
  }
}

std::string getParam(const ParamSet& set, const std::string& name) {
  const Row* r = findRow(name);
  if (!r) throw InvalidInput("unknown parameter '" + name + "'");
  ParamSet& s = const_cast<ParamSet&>(set);  // the accessors only read here
  const Access& a = r->access;
  if (a.f32) return formatFloat(a.f32(s));
  if (a.f64) return formatNumber(a.f64(s));
  if (a.i32) return std::to_string(a.i32(s));
  if (a.boolean) return a.boolean(s) ? "true" : "false";
  if (a.text) return a.text(s);
  return a.get_enum(set);
}

void applyAssignment(ParamSet& set, const std::string& assignment) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) throw InvalidInput("'" + assignment + "': expected name=value");
  setParam(set, assignment.substr(0, eq), assignment.substr(eq + 1));
}

SensorModel applySensorOverrides(const SensorModel& base, const ParamSet& set) {
  SensorModel m = base;
  if (set.rows > 0 && set.rows != m.rows) {
    m.rows = set.rows;
    m.beam_elevation_deg.clear();  // another row count: the uniform K-matrix rows
  }
  if (set.cols > 0) m.cols = set.cols;
  if (set.fov_up != 0.0F || set.fov_down != 0.0F) {
    m.fov_up_deg = set.fov_up;
    m.fov_down_deg = set.fov_down;
  }
  return m;
}

Params resolveSensor(const ParamSet& set) {
  Params p = set.detector;
  p.sensor = applySensorOverrides(sensorPreset(set.sensor), set);
  return p;
}

std::string checkParamSet(const ParamSet& set) {
  std::string e;
  try {
    e = checkParams(resolveSensor(set));
  } catch (const InvalidInput& x) {
    e = x.what();
  }
  if (e.empty()) e = checkGridParams(set.grid);
  if (e.empty()) {
    ClusterParams c = set.clusters;
    c.min_height = set.grid.min_height;
    c.max_height = set.grid.max_height;
    e = checkClusterParams(c);
  }
  if (e.empty()) {
    const WrapperParams& w = set.wrapper;
    if (w.target_frame.empty() || w.target_frame == "/") {
      e = "target_frame is empty";
    } else if (w.output_frame != "target" && w.output_frame != "sensor") {
      e = "output_frame '" + w.output_frame + "' is neither 'target' nor 'sensor'";
    } else if (!(w.tf_timeout >= 0.0)) {
      e = "tf_timeout " + formatNumber(w.tf_timeout) + " must be >= 0";
    }
  }
  return e;
}

}  // namespace hfsd
