#include "tools/param_files.hpp"

#include <cctype>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "ros/nodelet_params.hpp"

namespace hfsd {
namespace param_files {
namespace {

// The second line of a generated file's header comment.
const char* const kGenerated =
    "# Generated from the parameter tables (src/core/param_table.cpp, src/ros/nodelet_params.cpp)\n"
    "# by ./scripts/gen_params.sh: do not edit (docs/parameters.md).\n";

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, sep);) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// A number as a literal Python and YAML read as a float (a Double row) or an int.
std::string literal(const ParamSpec& s, std::string v) {
  if (s.type != ParamType::Double) return v;
  if (v.find_first_of(".eEn") == std::string::npos) return v + ".0";
  const std::size_t e = v.find_first_of("eE");
  if (e != std::string::npos && v.find('.') == std::string::npos) v.insert(e, ".0");
  return v;
}

std::string quoted(const std::string& v) {
  std::string out = "\"";
  for (char c : v) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string identifier(const std::string& v) {
  std::string out;
  for (char c : v) out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return out;
}

// What the rows of the nodelet's and the fusion's tables are, with a group's.
std::vector<ParamSpec> specsOf(const std::string& group) {
  std::vector<ParamSpec> out;
  const std::vector<ParamSpec>& all = group == "fusion" ? fusionParamTable().specs() : nodeletParamTable().specs();
  for (const ParamSpec& s : all) {
    if (group == s.group) out.push_back(s);
  }
  if (out.empty()) throw std::runtime_error("no parameter has the group '" + group + "'");
  return out;
}

std::string markdownCell(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

std::string markdownDefault(const ParamSpec& s) {
  const std::string d = s.default_text;
  if (s.type == ParamType::String) return d.empty() ? "`\"\"`" : "`" + d + "`";
  if (s.type == ParamType::Bool) return "`" + d + "`";
  return literal(s, d);
}

std::string markdownRange(const ParamSpec& s) {
  if (s.type == ParamType::Double || s.type == ParamType::Int) {
    return formatParamNumber(s.min) + " – " + formatParamNumber(s.max);
  }
  if (*s.choices) {
    std::string out;
    for (const std::string& c : split(s.choices, '|')) out += (out.empty() ? "" : ", ") + ("`" + c + "`");
    return out;
  }
  return "—";
}

}  // namespace

std::string plainText(const std::string& meaning) {
  static const std::vector<std::pair<std::string, std::string>> symbols = {
      {"γ", "gamma"}, {"θ", "theta"}, {"μ", "mu"},   {"σ", "sigma"}, {"×", "x"}, {"±", "+-"},  {"−", "-"}, {"→", "->"},
      {"≤", "<="},    {"≥", ">="},    {"°", " deg"}, {"–", "-"},     {"—", "-"}, {"…", "..."}, {"`", ""},  {"\"", "'"},
  };
  std::string out = meaning;
  for (const auto& [from, to] : symbols) {
    for (std::size_t at = out.find(from); at != std::string::npos; at = out.find(from, at + to.size())) {
      out.replace(at, from.size(), to);
    }
  }
  for (char c : out) {
    if (static_cast<unsigned char>(c) >= 0x80)
      throw std::runtime_error("no ASCII spelling for a symbol in: " + meaning);
  }
  return out;
}

std::string dynamicReconfigure() {
  std::ostringstream o;
  o << "#!/usr/bin/python3\n"
    << "# Live-tunable parameters of hfsd/FreeSpaceNodelet (dynamic_reconfigure).\n"
    << kGenerated
    << "# No min/max on purpose: dynamic_reconfigure would clamp an out-of-range value before the nodelet\n"
    << "# sees it (normal_z_min 1.5 -> 1.0). The nodelet refuses it with an error naming parameter, value\n"
    << "# and valid range, keeps the previous configuration (the reply carries it) and publishes the\n"
    << "# table's ranges in the parameter description, which rqt_reconfigure shows.\n"
    << "PACKAGE = \"hfsd\"\n\n"
    << "from dynamic_reconfigure.parameter_generator_catkin import ParameterGenerator, str_t, int_t, double_t, "
       "bool_t\n\n"
    << "gen = ParameterGenerator()\n\n";
  const std::map<ParamType, const char*> types = {{ParamType::Double, "double_t"},
                                                  {ParamType::Int, "int_t"},
                                                  {ParamType::Bool, "bool_t"},
                                                  {ParamType::String, "str_t"}};
  std::string group;
  for (const ParamSpec& s : nodeletParamTable().specs()) {
    if (!s.live) continue;
    if (group != s.group) {
      group = s.group;
      o << "# --- " << group << "\n";
    }
    std::string description = plainText(s.meaning);
    if (*s.unit) description += ", " + std::string(s.unit);
    std::string def;
    switch (s.type) {
      case ParamType::Bool: def = std::string(s.default_text) == "true" ? "True" : "False"; break;
      case ParamType::String: def = quoted(s.default_text); break;
      default: def = literal(s, s.default_text);
    }
    std::string edit;
    if (*s.choices) {
      const std::string e = std::string(s.name) + "_enum";
      o << e << " = gen.enum([";
      bool first = true;
      for (const std::string& c : split(s.choices, '|')) {
        o << (first ? "" : ",\n" + std::string(e.size() + 13, ' ')) << "gen.const("
          << quoted(identifier(s.name) + "_" + identifier(c)) << ", str_t, " << quoted(c) << ", " << quoted(c) << ")";
        first = false;
      }
      o << "],\n" << std::string(e.size() + 12, ' ') << quoted(s.name) << ")\n";
      edit = ", edit_method=" + e;
    }
    o << "gen.add(" << quoted(s.name) << ", " << types.at(s.type) << ", 0,\n        " << quoted(description)
      << ",\n        " << def << edit << ")\n";
  }
  o << "\nexit(gen.generate(PACKAGE, \"hfsd\", \"HFSD\"))\n";
  return o.str();
}

std::string yaml() {
  std::ostringstream o;
  o << "# Parameters of hfsd/FreeSpaceNodelet (private namespace).\n"
    << kGenerated << "# Loaded by launch/hfsd.launch; every one can be changed live with dynamic_reconfigure\n"
    << "# (cfg/HFSD.cfg) but those marked \"read once at load\".\n";
  std::string group;
  for (const ParamSpec& s : nodeletParamTable().specs()) {
    if (group != s.group) {
      group = s.group;
      o << "\n# --- " << group << "\n";
    }
    std::string v = s.default_text;
    if (s.type == ParamType::String) {
      if (v.empty() || v == "true" || v == "false" || v == "yes" || v == "no" || v == "on" || v == "off" ||
          v == "null") {
        v = quoted(v);
      }
    } else {
      v = literal(s, v);
    }
    std::string comment;
    if (*s.unit) comment += std::string(s.unit) + "; ";
    if (s.type == ParamType::Double || s.type == ParamType::Int) comment += paramRangeText(s) + "; ";
    if (*s.choices) {
      std::string c = s.choices;
      for (char& ch : c) {
        if (ch == '|') ch = ' ';
      }
      comment += "{" + c + "}; ";
    }
    comment += plainText(s.meaning);
    if (!s.live) comment += " (read once at load)";
    std::string line = std::string(s.name) + ": " + v;
    if (line.size() < 28) line.resize(28, ' ');
    o << line << "  # " << comment << "\n";
  }
  return o.str();
}

std::string markdownTable(const std::string& groups) {
  std::ostringstream o;
  o << "| name | default | unit | range | meaning |\n|---|---|---|---|---|\n";
  for (const std::string& g : split(groups, ' ')) {
    for (const ParamSpec& s : specsOf(g)) {
      std::string meaning = markdownCell(s.meaning);
      if (!s.live && g != "fusion") meaning += " (read once at load)";  // the fusion's: all
      o << "| `" << s.name << "` | " << markdownDefault(s) << " | " << (*s.unit ? s.unit : "—") << " | "
        << markdownRange(s) << " | " << meaning << " |\n";
    }
  }
  return o.str();
}

std::string updateMarkdown(const std::string& readme) {
  static const std::string begin = "<!-- params:begin ", end = "<!-- params:end -->";
  std::string out;
  std::size_t at = 0;
  for (std::size_t b = readme.find(begin); b != std::string::npos; b = readme.find(begin, at)) {
    const std::size_t close = readme.find("-->", b);
    const std::size_t e = readme.find(end, b);
    if (close == std::string::npos || e == std::string::npos) {
      throw std::runtime_error("a '" + begin + "...' marker without '" + end + "'");
    }
    const std::string groups = readme.substr(b + begin.size(), close - b - begin.size());
    out += readme.substr(at, close + 3 - at) + "\n" + markdownTable(groups);
    at = e;
  }
  return out + readme.substr(at);
}

}  // namespace param_files
}  // namespace hfsd
