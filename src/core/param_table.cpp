#include "hfsd/param_table.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "hfsd/cloud_view.hpp"

namespace hfsd {
namespace {

using Row = ParamRow<ParamSet>;

// Where a row's value lives in a ParamSet.
#define HFSD_FIELD(member) \
  [](ParamSet & s) -> auto& { return s.member; }

template <class F>
Row number(const char* name, const char* unit, double min, double max, const char* group, const char* meaning, F f) {
  return paramRow<ParamSet>(name, unit, min, max, "", group, true, meaning, f);
}
template <class F>
Row flag(const char* name, const char* group, const char* meaning, F f) {
  return paramRow<ParamSet>(name, "", 0, 0, "", group, true, meaning, f);
}
template <class F>
Row text(const char* name, const char* choices, const char* group, const char* meaning, F f) {
  return paramRow<ParamSet>(name, "", 0, 0, choices, group, true, meaning, f);
}

// The rows. Defaults are the structs' (Params, GridParams, ClusterParams, ParamSet). Ranges
// are what checkParams, setParam and the nodelet accept; cross-parameter rules (max_range >
// min_range, grid_min_height < grid_max_height, ...) are left to checkParams, checkGridParams
// and checkClusterParams. Adding a parameter: docs/parameters.md.
std::vector<Row> coreRows() {
  return {
      // --- detector
      enumRow<ParamSet>(
          "method", "paper|local", "detector", true,
          "`local`: local height continuity walked outward along each image column; `paper`: the paper's H-FSD "
          "(eq. 7, 8)",
          [](const ParamSet& s) -> std::string { return toString(s.detector.method); },
          [](ParamSet& s, const std::string& v) { s.detector.method = parseMethod(v); }),
      text(
          "sensor",
          "kitti|hdl64|vlp16|os0-32|os0-64|os0-128|os1-32|os1-64|os1-128|os2-32|os2-64|os2-128|pandar64|pandar40p|"
          "vlp32c|hdl32|os1-32-g",
          "detector",
          "projection preset: `kitti`/`hdl64` (64 × 2048, +2.0/−24.9°), `vlp16` (16 × 1800, ±15°), "
          "`os0-32/64/128` (±45°), `os1-32/64/128` (±22.5°), `os2-32/64/128` (±11.25°); Ouster presets have 2048 "
          "columns; `pandar64`, `pandar40p`, `vlp32c`, `hdl32` and `os1-32-g` (OS1-32 with gradient beam spacing, 1024 "
          "columns) carry their beam tables (each beam its own row)",
          HFSD_FIELD(sensor)),
      enumRow<ParamSet>(
          "projection", "auto|organized|spherical", "detector", true,
          "`auto`: organized clouds (height > 1) are the image, unorganized ones are projected; `organized`: the "
          "cloud is the image; `spherical`: always projected with the K matrix",
          [](const ParamSet& s) -> std::string { return toString(s.detector.projection); },
          [](ParamSet& s, const std::string& v) { s.detector.projection = parseProjection(v); }),
      number("rows", "px", 0, 4096, "detector", "image height h of the K matrix; 0: from `sensor`", HFSD_FIELD(rows)),
      number("cols", "px", 0, 65536, "detector", "image width w of the K matrix; 0: from `sensor`", HFSD_FIELD(cols)),
      number("fov_up", "deg", -90, 90, "detector",
             "inclination of the image's top edge; `fov_up` = `fov_down` = 0: from `sensor`", HFSD_FIELD(fov_up)),
      number("fov_down", "deg", -90, 90, "detector", "inclination of the image's bottom edge", HFSD_FIELD(fov_down)),
      enumRow<ParamSet>(
          "row_source", "inclination|firing_order|auto|ring", "detector", true,
          "rows of projected points: `inclination` (the K matrix, θ = asin(z/r), or the preset's beam table), "
          "`firing_order` (ring index from the point order, KITTI), `ring` (the cloud's ring field), `auto` (the "
          "ring field when every ring is a row, else firing order when it yields exactly `rows` rings)",
          [](const ParamSet& s) -> std::string { return toString(s.detector.row_source); },
          [](ParamSet& s, const std::string& v) { s.detector.row_source = parseRowSource(v); }),
      flag("organized_transposed", "detector",
           "organized input whose rows are firings and columns lasers (velodyne_pointcloud)",
           HFSD_FIELD(detector.organized_transposed)),
      number("normal_z_min", "", 0, 1, "detector", "paper: lower bound of cos(γ) for V (eq. 7)",
             HFSD_FIELD(detector.normal_z_min)),
      number("sigma_factor", "", 1e-6, 100, "detector", "paper: k in |z − μ_V| < k σ_V (eq. 8)",
             HFSD_FIELD(detector.sigma_factor)),
      number("min_range", "m", 0, 1000, "detector", "returns closer than this are invalid (no return)",
             HFSD_FIELD(detector.min_range)),
      number("max_range", "m", 0, 10000, "detector", "returns farther than this are invalid (must exceed `min_range`)",
             HFSD_FIELD(detector.max_range)),
      number("max_points", "points", 1, 2147483647, "detector",
             "larger clouds (width × height) are refused with their size before anything is allocated (the "
             "detector needs about 30 bytes per point)",
             HFSD_FIELD(detector.max_points)),
      number("ground_height", "m", -100, 100, "detector", "local: ground height at the vehicle in `target_frame`",
             HFSD_FIELD(detector.ground_height)),
      number("ground_search", "m", 0, 100, "detector",
             "local: estimate the ground height per cloud within ± this of `ground_height` (0: trust it)",
             HFSD_FIELD(detector.ground_search)),
      number("tight_tolerance", "m", 0, 100, "detector", "local: height tolerance of rule (a), any normal",
             HFSD_FIELD(detector.tight_tolerance)),
      number("height_tolerance", "m", 0, 100, "detector", "local: height tolerance of rule (b)",
             HFSD_FIELD(detector.height_tolerance)),
      number("tolerance_slope", "m/m", 0, 100, "detector",
             "local: growth of the (b), (c) tolerances per m of horizontal distance",
             HFSD_FIELD(detector.tolerance_slope)),
      number("local_normal_z_min", "", 0, 1, "detector", "local: cos(γ) bound of rule (b)",
             HFSD_FIELD(detector.local_normal_z_min)),
      number("step_height", "m", 0, 100, "detector", "local: largest step onto a flat surface (a curb), rule (c)",
             HFSD_FIELD(detector.step_height)),
      number("step_normal_z_min", "", 0, 1, "detector", "local: cos(γ) bound of rule (c)",
             HFSD_FIELD(detector.step_normal_z_min)),
      number("min_step_surface", "m", 0, 100, "detector",
             "local: smallest extent of a surface reached by a jump up (else an obstacle: a pallet top)",
             HFSD_FIELD(detector.min_step_surface)),
      number("max_gradient", "m/m", 0, 100, "detector", "local: rise over run allowed from the last ground pixel",
             HFSD_FIELD(detector.max_gradient)),
      number("height_noise", "m", 0, 100, "detector", "local: height change allowed with no horizontal progress",
             HFSD_FIELD(detector.height_noise)),
      number("stencil_range_ratio", "", 0, 100, "detector",
             "local: a normal is trusted only when its stencil's ranges stay within this ratio (0: off, else ≥ 1)",
             HFSD_FIELD(detector.stencil_range_ratio)),
      number("threads", "", 1, kMaxThreads, "detector",
             "bands each stage (range image, normals, classification, point labels) is split into and run on "
             "OpenCV's thread pool; 1: one thread, no pool. Labels identical for any value (`test_threads`); the "
             "nearest-range scatter of a projection stays on one thread. The core's no-allocation-per-cloud "
             "guarantee is for 1: OpenCV's pool may allocate per call",
             HFSD_FIELD(detector.threads)),
      number("down_slope", "m/m", 0, 100, "detector",
             "local: growth of rule (b)'s tolerance below the last ground pixel per m of horizontal distance "
             "(downhill roads)",
             HFSD_FIELD(detector.down_slope)),
      number("neighbour_band", "m", 0, 100, "detector",
             "local: after the walk, an obstacle pixel within this below (and half of it above) its neighbourhood's "
             "mean ground height becomes ground when its column continues it, then one at the height of 3 ground "
             "pixels around it (not a wall foot); 0: off",
             HFSD_FIELD(detector.neighbour_band)),
      number("reflection_depth", "m", 0, 100, "detector",
             "local: points this far below the ground are invalid (reflections), unless level and facing up (a lower "
             "level beyond a drop: ground); 0: keep them",
             HFSD_FIELD(detector.reflection_depth)),
      flag("terrain_class", "detector",
           "local: split the ground into paved (label 1, drivable) and terrain (label 3: rough or unpaved: grass, "
           "soil, gravel); `false`: all ground is label 1",
           HFSD_FIELD(detector.terrain_class)),
      number("terrain_roughness", "m", 1e-6, 1, "detector",
             "local: ground is terrain where its roughness along the rings (mean |z(c−k) − 2z(c) + z(c+k)|/2 over 3 "
             "rows × ~3.5°) times its intensity relative to the ground under the vehicle, to the power "
             "`terrain_intensity_power`, exceeds this",
             HFSD_FIELD(detector.terrain_roughness)),
      number("terrain_intensity_power", "", 0, 4, "detector",
             "local: exponent of the relative intensity; 0: roughness alone (also what a cloud without an intensity "
             "field gets)",
             HFSD_FIELD(detector.terrain_intensity_power)),
      number("terrain_reference_range", "m", 0.01, 1000, "detector",
             "local: the ground within this horizontal distance is the surface the intensity is relative to",
             HFSD_FIELD(detector.terrain_reference_range)),
      number("terrain_rough_height", "m", 0, 1, "detector",
             "local: an obstacle pixel this close to the ground around it, rough and gently sloped (not a wall's "
             "foot, not a box's rim), is terrain (label 3); 0: off",
             HFSD_FIELD(detector.terrain_rough_height)),
      number("terrain_slope", "m/m", 0, 10, "detector",
             "local: an obstacle pixel that continues its column's ground on a sloped surface facing up (a grass "
             "bank), rising no more than this per m, is terrain (label 3), never paved; 0: off",
             HFSD_FIELD(detector.terrain_slope)),
      // --- grid
      number("grid_resolution", "m", 1e-6, 1000, "grid", "cell size of `free_space_grid`", HFSD_FIELD(grid.resolution)),
      number("grid_size", "m", 1e-6, 100000, "grid",
             "side of the square grid, centred on the vehicle (at most 4000 cells a side: 400 m at 0.1 m)",
             HFSD_FIELD(grid.size)),
      number("grid_min_height", "m", -100, 100, "grid",
             "obstacle points lower than this above the local ground neither occupy, block nor cluster",
             HFSD_FIELD(grid.min_height)),
      number("grid_max_height", "m", -100, 100, "grid",
             "obstacle points higher than this above the local ground (overhangs, a ceiling) neither occupy, block "
             "nor cluster",
             HFSD_FIELD(grid.max_height)),
      flag("grid_see_over_obstacles", "grid",
           "`true`: floor seen beyond an obstacle is free, only its shadow stays unknown; `false`: a column frees "
           "nothing beyond its first obstacle",
           HFSD_FIELD(grid.see_over_obstacles)),
      number("grid_drop_height", "m", 0, 100, "grid",
             "where the ground ends in a drop deeper than this (a dock edge, a pit, stairs down) the edge cells are "
             "occupied and published on `drop_edges`; 0: off",
             HFSD_FIELD(grid.drop_height)),
      enumRow<ParamSet>(
          "grid_terrain", "free|cost|not_free", "grid", true,
          "what a cell freed by terrain (label 3: grass, soil, gravel) becomes: `not_free` (occupied, 100: "
          "forklifts and cars stay on paved ground), `cost` (`grid_terrain_cost`), `free` (0, as paved ground: "
          "off-road robots); occupied wins over terrain, terrain over free; a drop stays a drop",
          [](const ParamSet& s) -> std::string { return toString(s.grid.terrain); },
          [](ParamSet& s, const std::string& v) { s.grid.terrain = parseGridTerrain(v); }),
      number("grid_terrain_cost", "", 1, 99, "grid",
             "the cell value of terrain with `grid_terrain` `cost` (costmap_2d's static layer reads 1-99 as a cost "
             "with `trinary_costmap` false)",
             HFSD_FIELD(grid.terrain_cost)),
      // --- clusters
      number("cluster_tolerance", "m", 1e-6, 1000, "clusters",
             "neighbouring obstacle pixels closer than this + 2 beam spacings are one object",
             HFSD_FIELD(clusters.tolerance)),
      number("cluster_min_points", "points", 1, 1e9, "clusters", "smaller groups (range-image points) are no cluster",
             HFSD_FIELD(clusters.min_points)),
      number("cluster_max_points", "points", 1, 1e9, "clusters", "larger groups are no cluster (walls, racks)",
             HFSD_FIELD(clusters.max_points)),
  };
}

#undef HFSD_FIELD

std::string choicesText(const std::string& choices) {
  std::string out;
  for (char c : choices) out += c == '|' ? std::string(", ") : std::string(1, c);
  return out;
}

bool inChoices(const std::string& value, const char* choices) {
  for (const char* item = choices;;) {
    const char* end = std::strchr(item, '|');
    const std::size_t n = end ? static_cast<std::size_t>(end - item) : std::strlen(item);
    if (value.size() == n && value.compare(0, n, item, n) == 0) return true;
    if (!end) return false;
    item = end + 1;
  }
}

}  // namespace

std::string formatParamNumber(double v) {
  char b[40];
  for (int p = 6; p <= 17; ++p) {
    std::snprintf(b, sizeof b, "%.*g", p, v);
    if (std::strtod(b, nullptr) == v) break;
  }
  return b;
}

std::string formatParamFloat(float v) {
  char b[40];
  for (int p = 6; p <= 9; ++p) {
    std::snprintf(b, sizeof b, "%.*g", p, static_cast<double>(v));
    if (std::strtof(b, nullptr) == v) break;
  }
  return b;
}

std::string paramRangeText(const ParamSpec& s) {
  return "[" + formatParamNumber(s.min) + ", " + formatParamNumber(s.max) + "]";
}

double checkParamValue(const ParamSpec& s, const std::string& value) {
  switch (s.type) {
    case ParamType::Double:
    case ParamType::Int: {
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
        throw InvalidInput(std::string(s.name) + ": " + value + " is outside " + paramRangeText(s));
      }
      return v;
    }
    case ParamType::Bool:
      if (value != "true" && value != "1" && value != "false" && value != "0") {
        throw InvalidInput(std::string(s.name) + ": '" + value + "' is not true or false");
      }
      return 0.0;
    case ParamType::String:
      if (*s.choices && !inChoices(value, s.choices)) {
        throw InvalidInput(std::string(s.name) + ": '" + value + "' is not one of " + choicesText(s.choices));
      }
      return 0.0;
  }
  return 0.0;
}

const ParamTable<ParamSet>& coreParamTable() {
  static const ParamTable<ParamSet> table(coreRows());
  return table;
}

const std::vector<ParamSpec>& paramTable() { return coreParamTable().specs(); }

const ParamSpec* findParam(const std::string& name) { return coreParamTable().find(name); }

void setParam(ParamSet& set, const std::string& name, const std::string& value) {
  coreParamTable().set(set, name, value);
}

std::string getParam(const ParamSet& set, const std::string& name) { return coreParamTable().get(set, name); }

void applyAssignment(ParamSet& set, const std::string& assignment) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) throw InvalidInput("'" + assignment + "': expected name=value");
  setParam(set, assignment.substr(0, eq), assignment.substr(eq + 1));
}

std::string paramHelp(const std::vector<ParamSpec>& specs, const std::string& group) {
  std::ostringstream out;
  for (const ParamSpec& s : specs) {
    if (group != s.group) continue;
    out << "  " << s.name << " = " << (*s.default_text ? s.default_text : "\"\"");
    if (*s.unit) out << ' ' << s.unit;
    if (s.type == ParamType::Double || s.type == ParamType::Int) out << "  " << paramRangeText(s);
    if (*s.choices) out << "  {" << choicesText(s.choices) << '}';
    std::string meaning;
    for (const char* c = s.meaning; *c; ++c) {
      if (*c != '`') meaning += *c;
    }
    out << "\n      " << meaning << '\n';
  }
  return out.str();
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

namespace {

// The first row of `group` whose value in `set` its range or choices refuse, as checkParams
// words it ("normal_z_min 1.5 must be in [0, 1]"); "" when none. No allocation while all is
// well (the grid checks its parameters per cloud).
std::string checkRanges(const ParamSet& set, const char* group) {
  for (const Row& r : coreParamTable().rows()) {
    if (std::strcmp(r.spec.group, group) != 0) continue;
    const ParamSpec& s = r.spec;
    if (s.type == ParamType::Double || s.type == ParamType::Int) {
      // The core's numbers are floats: compared in float, as a value setParam accepted is stored.
      const double v = r.number(set);
      const bool ok = s.type == ParamType::Int
                          ? v >= s.min && v <= s.max
                          : std::isfinite(v) && static_cast<float>(v) >= static_cast<float>(s.min) &&
                                static_cast<float>(v) <= static_cast<float>(s.max);
      if (ok) continue;
      return std::string(s.name) + " " + r.get(set) + " must be in " + paramRangeText(s);
    }
    if (s.type == ParamType::String && *s.choices) {
      const std::string value = r.get(set);
      if (!inChoices(value, s.choices)) {
        return std::string(s.name) + " '" + value + "' is not one of " + choicesText(s.choices);
      }
    }
  }
  return {};
}

}  // namespace

std::string checkDetectorRanges(const Params& p) {
  ParamSet set;
  set.detector = p;
  return checkRanges(set, "detector");
}

std::string checkGridRanges(const GridParams& p) {
  ParamSet set;
  set.grid = p;
  return checkRanges(set, "grid");
}

std::string checkClusterRanges(const ClusterParams& p) {
  ParamSet set;
  set.clusters = p;
  return checkRanges(set, "clusters");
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
  return e;
}

}  // namespace hfsd
