#include "ros/nodelet_config.hpp"

#include <algorithm>
#include <cstdio>
#include <set>

#include <boost/any.hpp>
#include <ros/param.h>
#include <xmlrpcpp/XmlRpcValue.h>

namespace hfsd {
namespace {

// A dynamic_reconfigure value as the table's text (doubles with 17 digits: read back exactly).
std::string textOf(const boost::any& v) {
  if (const double* d = boost::any_cast<double>(&v)) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", *d);
    return b;
  }
  if (const int* i = boost::any_cast<int>(&v)) return std::to_string(*i);
  if (const bool* b = boost::any_cast<bool>(&v)) return *b ? "true" : "false";
  if (const std::string* s = boost::any_cast<std::string>(&v)) return *s;
  throw InvalidInput("a dynamic_reconfigure value of an unexpected type");
}

}  // namespace

NodeletParams paramSetFrom(const HFSDConfig& config) {
  const ParamTable<NodeletParams>& table = nodeletParamTable();
  NodeletParams set;
  for (const HFSDConfig::AbstractParamDescriptionConstPtr& d : HFSDConfig::__getParamDescriptions__()) {
    boost::any v;
    d->getValue(config, v);
    table.set(set, d->name, textOf(v));
  }
  set.wrapper.target_frame = stripSlash(set.wrapper.target_frame);
  set.wrapper.grid_frame = stripSlash(set.wrapper.grid_frame);
  const std::string problem = checkNodeletParams(set);
  if (!problem.empty()) throw InvalidInput(problem);
  return set;
}

Settings settingsFrom(const HFSDConfig& config) { return settingsFrom(paramSetFrom(config)); }

std::string closestName(const std::string& name, const std::vector<std::string>& known) {
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const std::string& k : known) {
    // Levenshtein distance, one row at a time
    std::vector<std::size_t> row(k.size() + 1);
    for (std::size_t j = 0; j <= k.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= name.size(); ++i) {
      std::size_t diag = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= k.size(); ++j) {
        const std::size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (name[i - 1] == k[j - 1] ? 0 : 1)});
        diag = up;
      }
    }
    if (row[k.size()] < best_d) {
      best_d = row[k.size()];
      best = k;
    }
  }
  return best;
}

namespace {

const char* typeName(ParamType t) {
  switch (t) {
    case ParamType::Double: return "a number";
    case ParamType::Int: return "an integer";
    case ParamType::Bool: return "true or false";
    case ParamType::String: return "a string";
  }
  return "";
}

// The parameter server's value as the table's text, or "" with `why` set when its type does
// not fit the row's (a string for a number, a number for a string, a list, ...).
std::string serverText(const XmlRpc::XmlRpcValue& v, const ParamSpec& s, std::string& why) {
  using X = XmlRpc::XmlRpcValue;
  XmlRpc::XmlRpcValue copy = v;
  const X::Type t = copy.getType();
  if ((s.type == ParamType::Double || s.type == ParamType::Int) && t == X::TypeInt) {
    return std::to_string(static_cast<int>(copy));
  }
  if ((s.type == ParamType::Double || s.type == ParamType::Int) && t == X::TypeDouble) {
    return textOf(static_cast<double>(copy));
  }
  if (s.type == ParamType::Bool && t == X::TypeBoolean) return static_cast<bool>(copy) ? "true" : "false";
  if (s.type == ParamType::String && t == X::TypeString) return static_cast<std::string>(copy);
  std::string shown = t == X::TypeString ? "'" + static_cast<std::string>(copy) + "'" : copy.toXml();
  if (t == X::TypeInt) shown = std::to_string(static_cast<int>(copy));
  if (t == X::TypeDouble) shown = textOf(static_cast<double>(copy));
  if (t == X::TypeBoolean) shown = static_cast<bool>(copy) ? "true" : "false";
  why = std::string(s.name) + ": " + shown + " is not " + typeName(s.type);
  return {};
}

}  // namespace

bool privateParamText(ros::NodeHandle& pnh, const ParamSpec& s, std::string& text, std::string& why) {
  XmlRpc::XmlRpcValue v;
  if (!pnh.getParam(s.name, v)) return false;
  text = serverText(v, s, why);
  return true;
}

void writePrivateParam(ros::NodeHandle& pnh, const ParamSpec& s, const std::string& text) {
  switch (s.type) {
    case ParamType::Double: pnh.setParam(s.name, std::strtod(text.c_str(), nullptr)); break;
    case ParamType::Int: pnh.setParam(s.name, std::stoi(text)); break;
    case ParamType::Bool: pnh.setParam(s.name, text == "true"); break;
    case ParamType::String: pnh.setParam(s.name, text); break;
  }
}

void warnUnknownParams(ros::NodeHandle& pnh, const std::vector<std::string>& known,
                       const std::function<void(const std::string&)>& warning) {
  // Unknown names (the first component below the private namespace).
  std::vector<std::string> all;
  ros::param::getParamNames(all);
  const std::string prefix = pnh.getNamespace() + "/";
  std::set<std::string> seen;
  for (const std::string& n : all) {
    if (n.rfind(prefix, 0) != 0) continue;
    const std::string child = n.substr(prefix.size(), n.find('/', prefix.size()) - prefix.size());
    if (child.empty() || !seen.insert(child).second) continue;
    if (std::find(known.begin(), known.end(), child) != known.end()) continue;
    warning("unknown parameter ~" + child + " is ignored (did you mean " + closestName(child, known) + "?)");
  }
}

void rangesOf(HFSDConfig& min, HFSDConfig& max) {
  min = HFSDConfig::__getMin__();
  max = HFSDConfig::__getMax__();
  dynamic_reconfigure::Config lo, hi;
  for (const HFSDConfig::AbstractParamDescriptionConstPtr& d : HFSDConfig::__getParamDescriptions__()) {
    const ParamSpec* s = nodeletParamTable().find(d->name);
    if (!s) continue;
    if (s->type == ParamType::Double) {
      lo.doubles.emplace_back();
      lo.doubles.back().name = s->name;
      lo.doubles.back().value = s->min;
      hi.doubles.emplace_back();
      hi.doubles.back().name = s->name;
      hi.doubles.back().value = s->max;
    } else if (s->type == ParamType::Int) {
      lo.ints.emplace_back();
      lo.ints.back().name = s->name;
      lo.ints.back().value = static_cast<int>(s->min);
      hi.ints.emplace_back();
      hi.ints.back().name = s->name;
      hi.ints.back().value = static_cast<int>(s->max);
    }
  }
  for (const HFSDConfig::AbstractParamDescriptionConstPtr& d : HFSDConfig::__getParamDescriptions__()) {
    d->fromMessage(lo, min);
    d->fromMessage(hi, max);
  }
}

}  // namespace hfsd
