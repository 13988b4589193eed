// The one parameter table (hfsd/param_table.hpp) against everything that repeats it: the
// structs' own defaults, cfg/HFSD.cfg, config/hfsd.yaml, the README's tables and the core's
// checks. A parameter added, renamed or re-defaulted in one place and not the others fails here.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "hfsd/cloud_view.hpp"
#include "hfsd/param_table.hpp"

#ifndef HFSD_SOURCE_DIR
#error "HFSD_SOURCE_DIR must name the source tree"
#endif

namespace {

std::string readFile(const std::string& rel) {
  std::ifstream f(std::string(HFSD_SOURCE_DIR) + "/" + rel);
  EXPECT_TRUE(f.good()) << "cannot read " << rel;
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Compares two defaults as the table writes them: numbers by value, the rest as text.
bool sameValue(const hfsd::ParamSpec& p, std::string a, std::string b) {
  const auto unquote = [](std::string& v) {
    if (v.size() >= 2 && (v.front() == '"' || v.front() == '\'') && v.back() == v.front()) v = v.substr(1, v.size() - 2);
  };
  unquote(a);
  unquote(b);
  if (p.type == hfsd::ParamType::Double || p.type == hfsd::ParamType::Int) {
    try {
      return static_cast<float>(std::stod(a)) == static_cast<float>(std::stod(b));
    } catch (const std::exception&) {
      return false;
    }
  }
  if (p.type == hfsd::ParamType::Bool) {
    const auto norm = [](std::string v) {
      for (char& c : v) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      return v;
    };
    return norm(a) == norm(b);
  }
  return a == b;
}

TEST(ParamTable, NamesAreUniqueAndDefaultsAreAccepted) {
  std::set<std::string> names;
  for (const hfsd::ParamSpec& p : hfsd::paramTable()) {
    EXPECT_TRUE(names.insert(p.name).second) << p.name << " twice";
    EXPECT_EQ(hfsd::findParam(p.name), &p);
    hfsd::ParamSet s;
    EXPECT_NO_THROW(hfsd::setParam(s, p.name, p.default_text)) << p.name;
    EXPECT_GT(std::string(p.meaning).size(), 5U) << p.name << " has no meaning";
  }
  EXPECT_EQ(hfsd::findParam("no_such_parameter"), nullptr);
  EXPECT_EQ(hfsd::checkParamSet(hfsd::ParamSet()), "");
}

// The structs' in-class defaults are the table's: a default changed in one is caught.
TEST(ParamTable, StructDefaultsEqualTheTable) {
  const hfsd::ParamSet defaults;
  for (const hfsd::ParamSpec& p : hfsd::paramTable()) {
    EXPECT_TRUE(sameValue(p, hfsd::getParam(defaults, p.name), p.default_text))
        << p.name << ": struct default " << hfsd::getParam(defaults, p.name) << ", table " << p.default_text;
  }
  // A default set parsed from the table equals the structs (the resolved detector too).
  hfsd::ParamSet parsed;
  parsed.detector.normal_z_min = 0.0F;  // something else first, so the table's value must land
  parsed.grid.size = 1.0F;
  for (const hfsd::ParamSpec& p : hfsd::paramTable()) hfsd::setParam(parsed, p.name, p.default_text);
  const hfsd::Params a = hfsd::resolveSensor(parsed), b = hfsd::Params();
  EXPECT_EQ(a.sensor.rows, b.sensor.rows);
  EXPECT_EQ(a.sensor.cols, b.sensor.cols);
  EXPECT_EQ(a.sensor.fov_up_deg, b.sensor.fov_up_deg);
  EXPECT_EQ(a.sensor.fov_down_deg, b.sensor.fov_down_deg);
  EXPECT_EQ(a.normal_z_min, b.normal_z_min);
  EXPECT_EQ(parsed.grid.size, hfsd::GridParams().size);
}

TEST(ParamTable, SensorChoicesAreThePresets) {
  const hfsd::ParamSpec* s = hfsd::findParam("sensor");
  ASSERT_NE(s, nullptr);
  std::set<std::string> choices;
  std::stringstream in(s->choices);
  for (std::string item; std::getline(in, item, '|');) choices.insert(item);
  const std::vector<std::string> presets = hfsd::sensorPresetNames();
  EXPECT_EQ(choices, std::set<std::string>(presets.begin(), presets.end()));
}

// Values outside the table's range are refused with a message naming parameter, value and
// range, and the set is unchanged; the bounds themselves are accepted.
TEST(ParamTable, OutOfRangeIsRefusedNotClamped) {
  hfsd::ParamSet s;
  try {
    hfsd::setParam(s, "normal_z_min", "1.5");
    FAIL() << "normal_z_min 1.5 accepted";
  } catch (const hfsd::InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()), "normal_z_min: 1.5 is outside [0, 1]");
  }
  EXPECT_FLOAT_EQ(s.detector.normal_z_min, 0.90F);
  try {
    hfsd::setParam(s, "grid_size", "-3");
    FAIL() << "grid_size -3 accepted";
  } catch (const hfsd::InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()), "grid_size: -3 is outside [1e-06, 100000]");
  }
  EXPECT_FLOAT_EQ(s.grid.size, 40.0F);
  EXPECT_THROW(hfsd::setParam(s, "rows", "12.5"), hfsd::InvalidInput);
  EXPECT_THROW(hfsd::setParam(s, "rows", "12x"), hfsd::InvalidInput);
  EXPECT_THROW(hfsd::setParam(s, "max_range", "nan"), hfsd::InvalidInput);
  EXPECT_THROW(hfsd::setParam(s, "organized_output", "yes"), hfsd::InvalidInput);
  try {
    hfsd::setParam(s, "method", "fast");
    FAIL() << "method fast accepted";
  } catch (const hfsd::InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()), "method: 'fast' is not one of paper, local");
  }
  try {
    hfsd::setParam(s, "normal_zmin", "0.5");
    FAIL() << "a typo accepted";
  } catch (const hfsd::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("unknown parameter 'normal_zmin'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(s.detector.method, hfsd::Method::Local);
  hfsd::setParam(s, "rows", "4096");
  EXPECT_EQ(s.rows, 4096);
  hfsd::setParam(s, "normal_z_min", "1");
  EXPECT_FLOAT_EQ(s.detector.normal_z_min, 1.0F);
}

// The table's numeric ranges agree with the core's own checks: a detector value at a bound
// passes checkParams, one past it fails checkParams too (a C++ user who skips the table gets
// the same answer). Pairs (fov, ranges) and sigma_factor (checkParams: > 0, unbounded) aside.
TEST(ParamTable, RangesAgreeWithCoreChecks) {
  const std::map<std::string, float hfsd::Params::*> fields = {
      {"normal_z_min", &hfsd::Params::normal_z_min},
      {"ground_height", &hfsd::Params::ground_height},
      {"ground_search", &hfsd::Params::ground_search},
      {"tight_tolerance", &hfsd::Params::tight_tolerance},
      {"height_tolerance", &hfsd::Params::height_tolerance},
      {"tolerance_slope", &hfsd::Params::tolerance_slope},
      {"local_normal_z_min", &hfsd::Params::local_normal_z_min},
      {"step_height", &hfsd::Params::step_height},
      {"step_normal_z_min", &hfsd::Params::step_normal_z_min},
      {"min_step_surface", &hfsd::Params::min_step_surface},
      {"max_gradient", &hfsd::Params::max_gradient},
      {"height_noise", &hfsd::Params::height_noise},
      {"stencil_range_ratio", &hfsd::Params::stencil_range_ratio},
      {"reflection_depth", &hfsd::Params::reflection_depth},
      {"down_slope", &hfsd::Params::down_slope},
      {"neighbour_band", &hfsd::Params::neighbour_band},
      {"terrain_roughness", &hfsd::Params::terrain_roughness},
      {"terrain_reference_range", &hfsd::Params::terrain_reference_range},
  };
  const std::set<std::string> aside = {"fov_up", "fov_down", "min_range", "max_range", "sigma_factor"};
  for (const hfsd::ParamSpec& p : hfsd::paramTable()) {
    if (std::string(p.group) != "detector" || p.type != hfsd::ParamType::Double || aside.count(p.name)) continue;
    const auto f = fields.find(p.name);
    ASSERT_NE(f, fields.end()) << p.name << ": add it to this test";
    for (const double bound : {p.min, p.max}) {
      hfsd::Params d;
      d.*(f->second) = static_cast<float>(bound);
      EXPECT_EQ(hfsd::checkParams(d), "") << p.name << " = " << bound;
    }
    for (const double outside : {p.min - 1.0, p.max + 1.0}) {
      hfsd::Params d;
      d.*(f->second) = static_cast<float>(outside);
      EXPECT_NE(hfsd::checkParams(d), "") << p.name << " = " << outside << " passes checkParams";
      hfsd::ParamSet s;
      EXPECT_THROW(hfsd::setParam(s, p.name, std::to_string(outside)), hfsd::InvalidInput) << p.name;
    }
  }
  hfsd::Params d;
  d.stencil_range_ratio = 0.5F;
  EXPECT_NE(hfsd::checkParams(d), "") << "stencil_range_ratio 0.5: 0 (off) or >= 1";
  d = hfsd::Params();
  d.threads = hfsd::findParam("threads")->max + 1;
  EXPECT_NE(hfsd::checkParams(d), "");
}

TEST(ParamTable, SensorOverrides) {
  hfsd::ParamSet s;
  hfsd::setParam(s, "sensor", "os0-128");
  EXPECT_EQ(hfsd::resolveSensor(s).sensor.rows, 128);
  hfsd::setParam(s, "rows", "64");
  hfsd::setParam(s, "fov_up", "10");
  const hfsd::Params p = hfsd::resolveSensor(s);
  EXPECT_EQ(p.sensor.rows, 64);
  EXPECT_EQ(p.sensor.cols, 2048);
  EXPECT_FLOAT_EQ(p.sensor.fov_up_deg, 10.0F);
  EXPECT_FLOAT_EQ(p.sensor.fov_down_deg, 0.0F);  // fov_up and fov_down replace the preset's together
  EXPECT_THROW(hfsd::setParam(s, "sensor", "os9"), hfsd::InvalidInput);
}

// cfg/HFSD.cfg: every gen.add is a table row with the same type and default; every live row
// of the table is in the cfg.
TEST(ParamTable, DynamicReconfigureMatches) {
  const std::string cfg = readFile("cfg/HFSD.cfg");
  const std::regex add(R"re(gen\.add\("(\w+)",\s*(\w+),\s*\d+,\s*"[^"]*",\s*("[^"]*"|[-\w.]+))re");
  std::set<std::string> in_cfg;
  for (auto it = std::sregex_iterator(cfg.begin(), cfg.end(), add); it != std::sregex_iterator(); ++it) {
    const std::string name = (*it)[1], type = (*it)[2], def = (*it)[3];
    in_cfg.insert(name);
    const hfsd::ParamSpec* p = hfsd::findParam(name);
    ASSERT_NE(p, nullptr) << "HFSD.cfg has '" << name << "', the table has not";
    const std::map<hfsd::ParamType, std::string> types = {{hfsd::ParamType::Double, "double_t"},
                                                          {hfsd::ParamType::Int, "int_t"},
                                                          {hfsd::ParamType::Bool, "bool_t"},
                                                          {hfsd::ParamType::String, "str_t"}};
    EXPECT_EQ(type, types.at(p->type)) << name;
    EXPECT_TRUE(sameValue(*p, def, p->default_text)) << name << ": HFSD.cfg " << def << ", table " << p->default_text;
    EXPECT_TRUE(p->live) << name << " is in HFSD.cfg but marked read-once";
  }
  EXPECT_GT(in_cfg.size(), 30U) << "the pattern no longer reads HFSD.cfg";
  // No min/max on numbers: dynamic_reconfigure would clamp silently where the table refuses.
  const std::regex clamped(R"re(gen\.add\("(\w+)",\s*(int_t|double_t),\s*\d+,\s*"[^"]*",\s*[-\w.]+\s*,)re");
  for (auto it = std::sregex_iterator(cfg.begin(), cfg.end(), clamped); it != std::sregex_iterator(); ++it) {
    ADD_FAILURE() << "HFSD.cfg gives '" << (*it)[1] << "' a min/max: out-of-range values would be clamped, not refused";
  }
  for (const hfsd::ParamSpec& p : hfsd::paramTable()) {
    if (p.live) {
      EXPECT_EQ(in_cfg.count(p.name), 1U) << p.name << " is missing from HFSD.cfg";
    }
  }
}

// config/hfsd.yaml: every row of the table, with its default, and nothing else.
TEST(ParamTable, YamlMatches) {
  const std::string yaml = readFile("config/hfsd.yaml");
  const std::regex line(R"re(^(\w+):\s*("[^"]*"|\S+))re");
  std::set<std::string> in_yaml;
  std::stringstream in(yaml);
  for (std::string l; std::getline(in, l);) {
    std::smatch m;
    if (!std::regex_search(l, m, line)) continue;
    const std::string name = m[1], def = m[2];
    in_yaml.insert(name);
    const hfsd::ParamSpec* p = hfsd::findParam(name);
    ASSERT_NE(p, nullptr) << "hfsd.yaml has '" << name << "', the table has not";
    EXPECT_TRUE(sameValue(*p, def, p->default_text)) << name << ": hfsd.yaml " << def << ", table " << p->default_text;
  }
  for (const hfsd::ParamSpec& p : hfsd::paramTable()) EXPECT_EQ(in_yaml.count(p.name), 1U) << p.name;
}

// The README's parameter tables: a row `| `name` | `default` | ...` per table row.
TEST(ParamTable, ReadmeMatches) {
  const std::string readme = readFile("README.md");
  const std::regex row(R"re(^\| `(\w+)` \| `?([^`|]*?)`? \|)re");
  std::map<std::string, std::string> in_readme;
  std::stringstream in(readme);
  for (std::string l; std::getline(in, l);) {
    std::smatch m;
    if (std::regex_search(l, m, row)) in_readme[m[1]] = m[2];
  }
  for (const hfsd::ParamSpec& p : hfsd::paramTable()) {
    const auto it = in_readme.find(p.name);
    if (it == in_readme.end()) {
      ADD_FAILURE() << p.name << " has no row in the README's parameter tables";
      continue;
    }
    std::string def = it->second;
    if (def == "\"\"") def = "";
    EXPECT_TRUE(sameValue(p, def, p.default_text)) << p.name << ": README " << it->second << ", table " << p.default_text;
  }
}

}  // namespace
