#include "hfsd/params.hpp"

#include <cmath>
#include <map>
#include <sstream>

#include "hfsd/cloud_view.hpp"
#include "hfsd/param_table.hpp"

namespace hfsd {
namespace {

const std::map<std::string, SensorModel>& presets() {
  // Vertical fields of view from the data sheets; columns = azimuth increments.
  static const std::map<std::string, SensorModel> p = {
      {"kitti", {64, 2048, 2.0F, -24.9F}},    {"hdl64", {64, 2048, 2.0F, -24.9F}},
      {"vlp16", {16, 1800, 15.0F, -15.0F}},   {"os0-32", {32, 2048, 45.0F, -45.0F}},
      {"os0-64", {64, 2048, 45.0F, -45.0F}},  {"os0-128", {128, 2048, 45.0F, -45.0F}},
      {"os1-32", {32, 2048, 22.5F, -22.5F}},  {"os1-64", {64, 2048, 22.5F, -22.5F}},
      {"os1-128", {128, 2048, 22.5F, -22.5F}}, {"os2-32", {32, 2048, 11.25F, -11.25F}},
      {"os2-64", {64, 2048, 11.25F, -11.25F}}, {"os2-128", {128, 2048, 11.25F, -11.25F}},
  };
  return p;
}

}  // namespace

std::vector<std::string> sensorPresetNames() {
  std::vector<std::string> names;
  for (const auto& kv : presets()) names.push_back(kv.first);
  return names;
}

SensorModel sensorPreset(const std::string& name) {
  const auto it = presets().find(name);
  if (it == presets().end()) {
    std::ostringstream s;
    s << "unknown sensor preset '" << name << "' (known:";
    for (const auto& n : sensorPresetNames()) s << ' ' << n;
    s << ')';
    throw InvalidInput(s.str());
  }
  return it->second;
}

std::string checkParams(const Params& p) {
  std::ostringstream s;
  const auto finite = [](float v) { return std::isfinite(v); };
  // The resolved sensor geometry (the table's rows, cols, fov_up, fov_down are overrides of a
  // preset, 0 = the preset's), then every detector row's range or choices (the table's,
  // hfsd/param_table.hpp), then what one row's range cannot say.
  if (p.sensor.rows <= 0 || p.sensor.rows > 4096) {
    s << "rows " << p.sensor.rows << " must be in [1, 4096]";
  } else if (p.sensor.cols < 3 || p.sensor.cols > 65536) {
    s << "cols " << p.sensor.cols << " must be in [3, 65536]";
  } else if (static_cast<long>(p.sensor.rows) * p.sensor.cols > kMaxImagePixels) {
    s << "rows x cols = " << p.sensor.rows << " x " << p.sensor.cols << " = "
      << static_cast<long>(p.sensor.rows) * p.sensor.cols << " pixels exceeds " << kMaxImagePixels
      << " (the image buffers would take gigabytes)";
  } else if (!finite(p.sensor.fov_up_deg) || !finite(p.sensor.fov_down_deg) ||
             p.sensor.fov_up_deg > 90.0F || p.sensor.fov_down_deg < -90.0F) {
    s << "fov_up " << p.sensor.fov_up_deg << " / fov_down " << p.sensor.fov_down_deg
      << " must be finite and within [-90, 90] degrees";
  } else if (p.sensor.fov_up_deg <= p.sensor.fov_down_deg) {
    s << "fov_up " << p.sensor.fov_up_deg << " must be greater than fov_down " << p.sensor.fov_down_deg;
  } else {
    const std::string range = checkDetectorRanges(p);
    if (!range.empty()) {
      s << range;
    } else if (!(p.max_range > p.min_range)) {
      s << "max_range " << p.max_range << " must be greater than min_range " << p.min_range;
    } else if (p.stencil_range_ratio != 0.0F && p.stencil_range_ratio < 1.0F) {
      s << "stencil_range_ratio " << p.stencil_range_ratio << " must be 0 (off) or >= 1";
    }
  }
  return s.str();
}

void validateParams(const Params& p) {
  const std::string e = checkParams(p);
  if (!e.empty()) throw InvalidInput(e);
}

const char* toString(Method m) {
  switch (m) {
    case Method::Paper: return "paper";
    case Method::Local: return "local";
  }
  return "?";
}

const char* toString(ProjectionMode m) {
  switch (m) {
    case ProjectionMode::Auto: return "auto";
    case ProjectionMode::Organized: return "organized";
    case ProjectionMode::Spherical: return "spherical";
  }
  return "?";
}

Method parseMethod(const std::string& s) {
  if (s == "paper") return Method::Paper;
  if (s == "local") return Method::Local;
  throw InvalidInput("unknown method '" + s + "' (known: paper, local)");
}

ProjectionMode parseProjection(const std::string& s) {
  if (s == "auto") return ProjectionMode::Auto;
  if (s == "organized") return ProjectionMode::Organized;
  if (s == "spherical") return ProjectionMode::Spherical;
  throw InvalidInput("unknown projection '" + s + "' (known: auto, organized, spherical)");
}

const char* toString(RowSource s) {
  switch (s) {
    case RowSource::Inclination: return "inclination";
    case RowSource::FiringOrder: return "firing_order";
    case RowSource::Auto: return "auto";
  }
  return "?";
}

RowSource parseRowSource(const std::string& s) {
  if (s == "inclination") return RowSource::Inclination;
  if (s == "firing_order") return RowSource::FiringOrder;
  if (s == "auto") return RowSource::Auto;
  throw InvalidInput("unknown row source '" + s + "' (known: inclination, firing_order, auto)");
}

}  // namespace hfsd
