// The parameter tables (hfsd/param_table.hpp, ros/nodelet_params.hpp) and what is derived from
// them: the core's range checks, cfg/HFSD.cfg, config/hfsd.yaml and the README's tables (the
// checked-in files must be what the generator writes, and hold every row with its default and
// range). A row changed without ./scripts/gen_params.sh fails here.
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
#include "ros/nodelet_params.hpp"
#include "tools/param_files.hpp"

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
    if (v.size() >= 2 && (v.front() == '"' || v.front() == '\'') && v.back() == v.front())
      v = v.substr(1, v.size() - 2);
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

// A set parsed from the table's defaults equals the default set (the resolved detector too):
// the default texts read back exactly.
TEST(ParamTable, DefaultsReadBack) {
  hfsd::ParamSet parsed;
  parsed.detector.normal_z_min = 0.0F;  // something else first, so the table's value must land
  parsed.grid.size = 1.0F;
  parsed.detector.max_points = 7;
  for (const hfsd::ParamSpec& p : hfsd::paramTable()) hfsd::setParam(parsed, p.name, p.default_text);
  const hfsd::ParamSet defaults;
  for (const hfsd::ParamSpec& p : hfsd::paramTable()) {
    EXPECT_EQ(hfsd::getParam(parsed, p.name), hfsd::getParam(defaults, p.name)) << p.name;
  }
  const hfsd::Params a = hfsd::resolveSensor(parsed), b = hfsd::Params();
  EXPECT_EQ(a.sensor.rows, b.sensor.rows);
  EXPECT_EQ(a.sensor.cols, b.sensor.cols);
  EXPECT_EQ(a.sensor.fov_up_deg, b.sensor.fov_up_deg);
  EXPECT_EQ(a.sensor.fov_down_deg, b.sensor.fov_down_deg);
  EXPECT_EQ(a.normal_z_min, b.normal_z_min);
  EXPECT_EQ(a.max_points, b.max_points);
  EXPECT_EQ(parsed.grid.size, hfsd::GridParams().size);
  EXPECT_EQ(std::string(hfsd::findParam("max_points")->default_text), std::to_string(hfsd::Params().max_points));
}

// The nodelet's table is the core's rows, then the wrapper's; the fusion's grid rows are the
// core's (same range and meaning).
TEST(ParamTable, RosTables) {
  const std::vector<hfsd::ParamSpec>& core = hfsd::paramTable();
  const std::vector<hfsd::ParamSpec>& nodelet = hfsd::nodeletParamTable().specs();
  ASSERT_GT(nodelet.size(), core.size());
  for (std::size_t k = 0; k < core.size(); ++k) {
    EXPECT_STREQ(nodelet[k].name, core[k].name);
    EXPECT_STREQ(nodelet[k].default_text, core[k].default_text);
  }
  std::set<std::string> names;
  for (const hfsd::ParamSpec& p : nodelet) {
    EXPECT_TRUE(names.insert(p.name).second) << p.name << " twice";
    if (hfsd::findParam(p.name) == nullptr) EXPECT_STREQ(p.group, "wrapper") << p.name;
    EXPECT_GT(std::string(p.meaning).size(), 5U) << p.name << " has no meaning";
  }
  EXPECT_EQ(hfsd::checkNodeletParams(hfsd::NodeletParams()), "");
  hfsd::NodeletParams n;
  hfsd::nodeletParamTable().set(n, "tf_timeout", "0.5");
  hfsd::nodeletParamTable().set(n, "max_range", "20");
  EXPECT_DOUBLE_EQ(n.wrapper.tf_timeout, 0.5);
  EXPECT_FLOAT_EQ(n.detector.max_range, 20.0F);
  EXPECT_THROW(hfsd::nodeletParamTable().set(n, "output_frame", "elsewhere"), hfsd::InvalidInput);
  EXPECT_THROW(hfsd::nodeletParamTable().set(n, "queue_size", "0"), hfsd::InvalidInput);

  const hfsd::ParamTable<hfsd::FusionParams>& fusion = hfsd::fusionParamTable();
  for (const char* grid : {"grid_resolution", "grid_size"}) {
    const hfsd::ParamSpec *f = fusion.find(grid), *c = hfsd::findParam(grid);
    ASSERT_NE(f, nullptr) << grid;
    EXPECT_EQ(f->min, c->min);
    EXPECT_EQ(f->max, c->max);
    EXPECT_STREQ(f->meaning, c->meaning);
    EXPECT_STREQ(f->default_text, c->default_text);
  }
  EXPECT_EQ(hfsd::checkFusionParams(hfsd::FusionParams()), "");
  hfsd::FusionParams f;
  fusion.set(f, "tf_queue_size", "3");
  EXPECT_EQ(f.tf_queue_size, 3);
  EXPECT_THROW(fusion.set(f, "tf_queue_size", "0"), hfsd::InvalidInput);
  EXPECT_THROW(fusion.set(f, "max_age", "-1"), hfsd::InvalidInput);
  fusion.set(f, "frame", "");
  EXPECT_NE(hfsd::checkFusionParams(f), "");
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
  EXPECT_THROW(hfsd::setParam(s, "terrain_class", "yes"), hfsd::InvalidInput);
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

// Every number of every table has a range: finite, min < max (a row without one would let
// anything through the table's checks and the core's).
TEST(ParamTable, EveryNumberHasARange) {
  std::vector<hfsd::ParamSpec> all = hfsd::nodeletParamTable().specs();
  for (const hfsd::ParamSpec& p : hfsd::fusionParamTable().specs()) all.push_back(p);
  for (const hfsd::ParamSpec& p : all) {
    if (p.type != hfsd::ParamType::Double && p.type != hfsd::ParamType::Int) continue;
    EXPECT_TRUE(std::isfinite(p.min) && std::isfinite(p.max) && p.min < p.max)
        << p.name << " has no range: [" << p.min << ", " << p.max << "]";
  }
}

// checkParams is derived from the table's ranges: a detector value at a bound passes it, one
// past a bound fails it (a C++ user who skips the table gets the same answer as the nodelet
// and the tools) and setParam refuses it. Rows whose bounds meet other rules aside (rows x
// cols, fov_up > fov_down, max_range > min_range).
TEST(ParamTable, RangesAreTheCoreChecks) {
  const std::set<std::string> aside = {"rows", "cols", "fov_up", "fov_down", "min_range", "max_range"};
  int checked = 0;
  for (const hfsd::ParamRow<hfsd::ParamSet>& r : hfsd::coreParamTable().rows()) {
    const hfsd::ParamSpec& p = r.spec;
    if (std::string(p.group) != "detector" || aside.count(p.name)) continue;
    if (p.type != hfsd::ParamType::Double && p.type != hfsd::ParamType::Int) continue;
    for (const double bound : {p.min, p.max}) {
      hfsd::ParamSet s;
      r.store(s, hfsd::formatParamNumber(bound));
      EXPECT_EQ(hfsd::checkParams(hfsd::resolveSensor(s)), "") << p.name << " = " << bound;
    }
    for (const double outside : {p.min - 1.0, p.max + 1.0}) {
      if (p.type == hfsd::ParamType::Int && !(outside >= -2147483648.0 && outside <= 2147483647.0)) continue;
      hfsd::ParamSet s;
      r.store(s, hfsd::formatParamNumber(outside));
      const std::string problem = hfsd::checkParams(hfsd::resolveSensor(s));
      EXPECT_NE(problem.find(std::string(p.name) + " "), std::string::npos)
          << p.name << " = " << outside << ": checkParams says '" << problem << "'";
      hfsd::ParamSet t;
      EXPECT_THROW(hfsd::setParam(t, p.name, hfsd::formatParamNumber(outside)), hfsd::InvalidInput) << p.name;
    }
    ++checked;
  }
  EXPECT_GT(checked, 20);
  hfsd::Params d;
  d.stencil_range_ratio = 0.5F;
  EXPECT_NE(hfsd::checkParams(d), "") << "stencil_range_ratio 0.5: 0 (off) or >= 1";
  d = hfsd::Params();
  d.method = static_cast<hfsd::Method>(7);
  EXPECT_NE(hfsd::checkParams(d).find("method"), std::string::npos) << "an enumeration outside its choices";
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

// The checked-in derived files are what the generator writes from the tables now: a row
// changed (default, range, meaning, added, removed) without ./scripts/gen_params.sh fails.
TEST(ParamTable, GeneratedFilesAreCurrent) {
  const std::vector<std::pair<std::string, std::string>> files = {
      {"cfg/HFSD.cfg", hfsd::param_files::dynamicReconfigure()},
      {"config/hfsd.yaml", hfsd::param_files::yaml()},
      {"README.md", hfsd::param_files::updateMarkdown(readFile("README.md"))},
  };
  for (const auto& [rel, expected] : files) {
    const std::string actual = readFile(rel);
    if (actual == expected) continue;
    std::stringstream a(actual), e(expected);
    std::string la, le;
    int line = 0;
    while (true) {
      ++line;
      const bool more_a = static_cast<bool>(std::getline(a, la)), more_e = static_cast<bool>(std::getline(e, le));
      if (!more_a && !more_e) break;
      if (la != le || more_a != more_e) break;
    }
    ADD_FAILURE() << rel << " is not what the parameter tables give (run ./scripts/gen_params.sh); line " << line
                  << ":\n  file:      " << la << "\n  generated: " << le;
  }
}

// The contract, read from the checked-in files themselves (not from the generator): every
// live row of the nodelet's table is in cfg/HFSD.cfg with its type and default; every row is
// in config/hfsd.yaml with its default and range; every row of every table is in the README
// with its default and range; and the files hold no other parameter.
TEST(ParamTable, FilesHoldEveryRow) {
  const hfsd::ParamTable<hfsd::NodeletParams>& table = hfsd::nodeletParamTable();
  const std::map<hfsd::ParamType, std::string> types = {{hfsd::ParamType::Double, "double_t"},
                                                        {hfsd::ParamType::Int, "int_t"},
                                                        {hfsd::ParamType::Bool, "bool_t"},
                                                        {hfsd::ParamType::String, "str_t"}};
  const std::string cfg = readFile("cfg/HFSD.cfg");
  const std::regex add(R"re(gen\.add\("(\w+)",\s*(\w+),\s*\d+,\s*"[^"]*",\s*("[^"]*"|[-\w.]+))re");
  std::set<std::string> in_cfg;
  for (auto it = std::sregex_iterator(cfg.begin(), cfg.end(), add); it != std::sregex_iterator(); ++it) {
    const std::string name = (*it)[1], type = (*it)[2], def = (*it)[3];
    in_cfg.insert(name);
    const hfsd::ParamSpec* p = table.find(name);
    ASSERT_NE(p, nullptr) << "HFSD.cfg has '" << name << "', the table has not";
    EXPECT_EQ(type, types.at(p->type)) << name;
    EXPECT_TRUE(sameValue(*p, def, p->default_text)) << name << ": HFSD.cfg " << def << ", table " << p->default_text;
    EXPECT_TRUE(p->live) << name << " is in HFSD.cfg but read once at load";
  }
  // No min/max on numbers: dynamic_reconfigure would clamp where the nodelet refuses.
  const std::regex clamped(R"re(gen\.add\("(\w+)",\s*(int_t|double_t),\s*\d+,\s*"[^"]*",\s*[-\w.]+\s*,)re");
  for (auto it = std::sregex_iterator(cfg.begin(), cfg.end(), clamped); it != std::sregex_iterator(); ++it) {
    ADD_FAILURE() << "HFSD.cfg gives '" << (*it)[1] << "' a min/max: out-of-range values would be clamped, not refused";
  }

  const std::regex yaml_line(R"re(^(\w+):\s*("[^"]*"|\S+)\s*#\s*(.*)$)re");
  std::set<std::string> in_yaml;
  std::stringstream yaml(readFile("config/hfsd.yaml"));
  for (std::string l; std::getline(yaml, l);) {
    std::smatch m;
    if (!std::regex_search(l, m, yaml_line)) continue;
    const std::string name = m[1], def = m[2], comment = m[3];
    in_yaml.insert(name);
    const hfsd::ParamSpec* p = table.find(name);
    ASSERT_NE(p, nullptr) << "hfsd.yaml has '" << name << "', the table has not";
    EXPECT_TRUE(sameValue(*p, def, p->default_text)) << name << ": hfsd.yaml " << def << ", table " << p->default_text;
    if (p->type == hfsd::ParamType::Double || p->type == hfsd::ParamType::Int) {
      EXPECT_NE(comment.find(hfsd::paramRangeText(*p)), std::string::npos) << name << ": no range in " << comment;
    }
  }

  // README: `| `name` | default | unit | range |` per row, per table.
  const std::string readme = readFile("README.md");
  const std::regex row(R"re(^\| `(\w+)` \| `?([^`|]*?)`? \| [^|]* \| ([^|]*) \|)re");
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> in_readme;
  std::stringstream in(readme);
  for (std::string l; std::getline(in, l);) {
    std::smatch m;
    if (std::regex_search(l, m, row)) in_readme[m[1]].emplace_back(m[2], m[3]);
  }
  std::vector<hfsd::ParamSpec> all = table.specs();
  for (const hfsd::ParamSpec& p : hfsd::fusionParamTable().specs()) all.push_back(p);
  for (const hfsd::ParamSpec& p : all) {
    if (p.live) EXPECT_EQ(in_cfg.count(p.name), 1U) << p.name << " is missing from HFSD.cfg";
    if (std::string(p.group) != "fusion")
      EXPECT_EQ(in_yaml.count(p.name), 1U) << p.name << " is missing from hfsd.yaml";
    const auto it = in_readme.find(p.name);
    if (it == in_readme.end()) {
      ADD_FAILURE() << p.name << " has no row in the README's parameter tables";
      continue;
    }
    bool found = false;
    for (auto [def, range] : it->second) {
      if (def == "\"\"") def = "";
      const bool range_ok = !(p.type == hfsd::ParamType::Double || p.type == hfsd::ParamType::Int) ||
                            range == hfsd::formatParamNumber(p.min) + " – " + hfsd::formatParamNumber(p.max);
      if (sameValue(p, def, p.default_text) && range_ok) found = true;
    }
    EXPECT_TRUE(found) << p.name << ": no README row with default " << p.default_text << " and its range";
  }
}

}  // namespace
