// The one parameter table: every parameter of the detector, the free-space grid and the
// obstacle clusters, declared once as a row (name, unit, valid range or choices, group, live or
// read at load, one-line meaning, where the value lives); its default is the struct member's
// own initializer (Params, GridParams, ClusterParams), read from a default-constructed set.
// The range checks (checkParams), the tools' `--param` and `--list-params`, the nodelet's
// dynamic_reconfigure mapping, cfg/HFSD.cfg, config/hfsd.yaml and the README's tables are
// derived from the rows (docs/parameters.md: how to add one). The ROS wrapper registers its
// own rows the same way (ParamTable<Set> over its own settings).
#pragma once

#include <cstdlib>
#include <functional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "hfsd/params.hpp"

namespace hfsd {

/// Every value the core's table sets. The sensor geometry is a preset plus overrides (0 = the
/// preset's value), resolved into `detector.sensor` by resolveSensor().
struct ParamSet {
  Params detector;
  std::string sensor = "kitti";  ///< preset name (sensorPreset)
  int rows = 0;                  ///< 0: the preset's
  int cols = 0;                  ///< 0: the preset's
  float fov_up = 0.0F;           ///< deg; fov_up = fov_down = 0: the preset's
  float fov_down = 0.0F;
  GridParams grid;
  ClusterParams clusters;  ///< min/max_height are the grid's (the nodelet copies them)
};

enum class ParamType { Double, Int, Bool, String };

/// One row of a table.
struct ParamSpec {
  const char* name;
  ParamType type;
  const char* default_text;  ///< the default-constructed set's value, as getParam writes it
  const char* unit;          ///< "" when unitless
  double min, max;           ///< valid range, inclusive (numbers only)
  const char* choices;       ///< String: the accepted values separated by '|', "" = any
  const char* group;         ///< "detector", "grid", "clusters"; the ROS layer's "wrapper", "fusion"
  const char* meaning;       ///< one line (Markdown: `code`; the generators write plain text from it)
  bool live;                 ///< changeable with dynamic_reconfigure (else read once at load)
};

/// Checks `value` (text) against the row: a finite number within [min, max] (an integer for
/// Int), true/false/1/0 for Bool, one of the choices for String. Returns the number (0 for Bool
/// and String). Throws InvalidInput naming parameter, value and what is accepted, e.g.
/// "normal_z_min: 1.5 is outside [0, 1]".
double checkParamValue(const ParamSpec& spec, const std::string& value);

/// The shortest text that reads back as the same double / float.
std::string formatParamNumber(double v);
std::string formatParamFloat(float v);

/// "[min, max]" as the messages write it.
std::string paramRangeText(const ParamSpec& spec);

/// A row bound to where its value lives in a `Set`.
template <class Set>
struct ParamRow {
  ParamSpec spec;
  std::function<std::string(const Set&)> get;
  std::function<void(Set&, const std::string&)> set;  ///< refuses what checkParamValue refuses
  /// Stores `value` unchecked (a number outside the range too): for tests of the checks.
  std::function<void(Set&, const std::string&)> store;
  /// A number's (or bool's) value, without formatting it; empty for strings.
  std::function<double(const Set&)> number;
};

namespace param_detail {
inline std::string text(float v) { return formatParamFloat(v); }
inline std::string text(double v) { return formatParamNumber(v); }
inline std::string text(int v) { return std::to_string(v); }
inline std::string text(bool v) { return v ? "true" : "false"; }
inline std::string text(const std::string& v) { return v; }
template <class T>
double number(const T& v) {
  return static_cast<double>(v);
}
inline double number(const std::string&) { return 0.0; }
inline void assign(float& f, const std::string&, double v) { f = static_cast<float>(v); }
inline void assign(double& f, const std::string&, double v) { f = v; }
inline void assign(int& f, const std::string&, double v) { f = static_cast<int>(v); }
inline void assign(bool& f, const std::string& s, double) { f = s == "true" || s == "1"; }
inline void assign(std::string& f, const std::string& s, double) { f = s; }
template <class T>
constexpr ParamType typeOf() {
  if (std::is_same<T, float>::value || std::is_same<T, double>::value) return ParamType::Double;
  if (std::is_same<T, int>::value) return ParamType::Int;
  if (std::is_same<T, bool>::value) return ParamType::Bool;
  return ParamType::String;
}
}  // namespace param_detail

/// A row for the field `field(set)` returns a reference to (float, double, int, bool or
/// std::string); its type follows the field's. `min`/`max`: numbers only; `choices`: strings only.
template <class Set, class Field>
ParamRow<Set> paramRow(const char* name, const char* unit, double min, double max, const char* choices,
                       const char* group, bool live, const char* meaning, Field field) {
  using T = std::decay_t<decltype(field(std::declval<Set&>()))>;
  ParamRow<Set> r;
  r.spec = ParamSpec{name, param_detail::typeOf<T>(), "", unit, min, max, choices, group, meaning, live};
  r.get = [field](const Set& s) { return param_detail::text(field(const_cast<Set&>(s))); };
  r.set = [field, spec = r.spec](Set& s, const std::string& v) {
    param_detail::assign(field(s), v, checkParamValue(spec, v));
  };
  r.store = [field](Set& s, const std::string& v) {
    param_detail::assign(field(s), v, std::strtod(v.c_str(), nullptr));
  };
  if (!std::is_same<T, std::string>::value)
    r.number = [field](const Set& s) { return param_detail::number(field(const_cast<Set&>(s))); };
  return r;
}

/// A String row over an enumeration: `get` names the value, `set` parses a checked choice.
template <class Set>
ParamRow<Set> enumRow(const char* name, const char* choices, const char* group, bool live, const char* meaning,
                      std::function<std::string(const Set&)> get, std::function<void(Set&, const std::string&)> set) {
  ParamRow<Set> r;
  r.spec = ParamSpec{name, ParamType::String, "", "", 0, 0, choices, group, meaning, live};
  r.get = std::move(get);
  r.set = [set = std::move(set), spec = r.spec](Set& s, const std::string& v) {
    checkParamValue(spec, v);
    set(s, v);
  };
  r.store = r.set;
  return r;
}

/// The rows of `inner` on the `Inner` part of an `Outer` (`part(outer)`), e.g. the core's rows
/// in a settings struct that derives from ParamSet.
template <class Outer, class Inner, class Part>
std::vector<ParamRow<Outer>> liftRows(const std::vector<ParamRow<Inner>>& inner, Part part) {
  std::vector<ParamRow<Outer>> out;
  for (const ParamRow<Inner>& r : inner) {
    ParamRow<Outer> o;
    o.spec = r.spec;
    o.get = [get = r.get, part](const Outer& s) { return get(part(const_cast<Outer&>(s))); };
    o.set = [set = r.set, part](Outer& s, const std::string& v) { set(part(s), v); };
    o.store = [store = r.store, part](Outer& s, const std::string& v) { store(part(s), v); };
    if (r.number) o.number = [number = r.number, part](const Outer& s) { return number(part(const_cast<Outer&>(s))); };
    out.push_back(std::move(o));
  }
  return out;
}

/// A table over `Set`: its rows, in order, and their defaults (a default-constructed Set's
/// values). Not copyable: the specs point into it.
template <class Set>
class ParamTable {
 public:
  explicit ParamTable(std::vector<ParamRow<Set>> rows) : rows_(std::move(rows)) {
    const Set defaults{};
    defaults_.reserve(rows_.size());
    for (ParamRow<Set>& r : rows_) {
      defaults_.push_back(r.get(defaults));
      r.spec.default_text = defaults_.back().c_str();
      specs_.push_back(r.spec);
    }
  }
  ParamTable(const ParamTable&) = delete;
  ParamTable& operator=(const ParamTable&) = delete;

  const std::vector<ParamRow<Set>>& rows() const { return rows_; }
  const std::vector<ParamSpec>& specs() const { return specs_; }

  /// The row of `name`, nullptr when there is none.
  const ParamRow<Set>* findRow(const std::string& name) const {
    for (const ParamRow<Set>& r : rows_) {
      if (name == r.spec.name) return &r;
    }
    return nullptr;
  }
  const ParamSpec* find(const std::string& name) const {
    for (const ParamSpec& s : specs_) {
      if (name == s.name) return &s;
    }
    return nullptr;
  }

  /// Sets one parameter from its text; refuses (throws InvalidInput, `set` unchanged) an
  /// unknown name or a value checkParamValue refuses.
  void set(Set& s, const std::string& name, const std::string& value) const {
    const ParamRow<Set>* r = findRow(name);
    if (!r) {
      std::string known;
      for (const ParamSpec& p : specs_) known += (known.empty() ? "" : ", ") + std::string(p.name);
      throw InvalidInput("unknown parameter '" + name + "' (known: " + known + ")");
    }
    r->set(s, value);
  }

  /// The value of one parameter as text (numbers with enough digits to read back exactly).
  std::string get(const Set& s, const std::string& name) const {
    const ParamRow<Set>* r = findRow(name);
    if (!r) throw InvalidInput("unknown parameter '" + name + "'");
    return r->get(s);
  }

 private:
  std::vector<ParamRow<Set>> rows_;
  std::vector<std::string> defaults_;
  std::vector<ParamSpec> specs_;
};

/// The core's table (groups detector, grid, clusters), in the order of config/hfsd.yaml.
const ParamTable<ParamSet>& coreParamTable();

/// The core table's rows.
const std::vector<ParamSpec>& paramTable();

/// The row of `name`, nullptr when there is none.
const ParamSpec* findParam(const std::string& name);

/// Sets one parameter from its text ("0.25", "local", "true"). Refuses (throws InvalidInput,
/// `set` unchanged) an unknown name, a value that does not parse, a number outside the valid
/// range or a string outside the choices; the message names the parameter, the value and
/// what is accepted, e.g. "normal_z_min: 1.5 is outside [0, 1]".
void setParam(ParamSet& set, const std::string& name, const std::string& value);

/// The value of one parameter as text (numbers with enough digits to read back exactly).
std::string getParam(const ParamSet& set, const std::string& name);

/// Applies "name=value" (a tool's --param); throws InvalidInput as setParam.
void applyAssignment(ParamSet& set, const std::string& assignment);

/// The rows of `group` as help text, one parameter a line: name, default, unit, range or
/// choices, meaning (the tools' --list-params).
std::string paramHelp(const std::vector<ParamSpec>& specs, const std::string& group);

/// `base` with the overrides of `set`: rows / cols when > 0, fov_up / fov_down unless both 0.
SensorModel applySensorOverrides(const SensorModel& base, const ParamSet& set);

/// set.detector with its sensor geometry from set.sensor's preset and the overrides.
/// Throws InvalidInput for an unknown preset.
Params resolveSensor(const ParamSet& set);

/// Empty when the whole set is usable (checkParams of the resolved detector parameters,
/// checkGridParams, checkClusterParams), else what is wrong.
std::string checkParamSet(const ParamSet& set);

/// What checkParams finds wrong with a value of a detector row (outside its range, not one
/// of its choices), in the table's order: "normal_z_min 1.5 must be in [0, 1]"; "" if nothing.
std::string checkDetectorRanges(const Params& p);
/// The same for the grid's rows (checkGridParams) and the clusters' (checkClusterParams).
std::string checkGridRanges(const GridParams& p);
std::string checkClusterRanges(const ClusterParams& p);

}  // namespace hfsd
