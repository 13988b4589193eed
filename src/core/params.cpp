#include "hfsd/params.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "hfsd/cloud_view.hpp"
#include "hfsd/param_table.hpp"

namespace hfsd {
namespace {

// Beam elevations in degrees, in the makers' laser order (the presets sort them).
// Hesai Pandar64 and Pandar40P: the nominal angle-correction tables of Hesai's drivers.
const std::vector<float> kPandar64 = {
    14.882F, 11.032F, 8.059F,  5.057F,   3.04F,    2.028F,   1.86F,   1.688F,   1.522F,  1.351F,  1.184F,
    1.013F,  0.846F,  0.675F,  0.508F,   0.337F,   0.169F,   0.0F,    -0.169F,  -0.337F, -0.508F, -0.675F,
    -0.845F, -1.013F, -1.184F, -1.351F,  -1.522F,  -1.688F,  -1.86F,  -2.028F,  -2.198F, -2.365F, -2.536F,
    -2.7F,   -2.873F, -3.04F,  -3.21F,   -3.375F,  -3.548F,  -3.712F, -3.884F,  -4.05F,  -4.221F, -4.385F,
    -4.558F, -4.72F,  -4.892F, -5.057F,  -5.229F,  -5.391F,  -5.565F, -5.726F,  -5.898F, -6.061F, -7.063F,
    -8.059F, -9.06F,  -9.885F, -11.032F, -12.006F, -12.974F, -13.93F, -18.889F, -24.897F};
const std::vector<float> kPandar40P = {15.0F, 11.0F,  8.0F,   5.0F,   3.0F,   2.0F,   1.67F,  1.33F,  1.0F,   0.67F,
                                       0.33F, 0.0F,   -0.33F, -0.67F, -1.0F,  -1.33F, -1.66F, -2.0F,  -2.33F, -2.67F,
                                       -3.0F, -3.33F, -3.67F, -4.0F,  -4.33F, -4.67F, -5.0F,  -5.33F, -5.67F, -6.0F,
                                       -7.0F, -8.0F,  -9.0F,  -10.0F, -11.0F, -12.0F, -13.0F, -14.0F, -19.0F, -25.0F};
// Velodyne VLP-32C (user manual's laser table, laser ids 0..31).
const std::vector<float> kVlp32c = {-25.0F,  -1.0F,  -1.667F, -15.639F, -11.31F, 0.0F,   -0.667F, -8.843F,
                                    -7.254F, 0.333F, -0.333F, -6.148F,  -5.333F, 1.333F, 0.667F,  -4.0F,
                                    -4.667F, 1.667F, 1.0F,    -3.667F,  -3.333F, 3.333F, 2.333F,  -2.667F,
                                    -3.0F,   7.0F,   4.667F,  -2.333F,  -2.0F,   15.0F,  10.333F, -1.333F};
// Velodyne HDL-32E (velodyne_pointcloud's 32db.yaml, vert_correction in degrees, lasers 0..31).
const std::vector<float> kHdl32 = {-30.67F, -9.33F, -29.33F, -8.0F,  -28.0F,  -6.67F, -26.67F, -5.33F,
                                   -25.33F, -4.0F,  -24.0F,  -2.67F, -22.67F, -1.33F, -21.33F, 0.0F,
                                   -20.0F,  1.33F,  -18.67F, 2.67F,  -17.33F, 4.0F,   -16.0F,  5.33F,
                                   -14.67F, 6.67F,  -13.33F, 8.0F,   -12.0F,  9.33F,  -10.67F, 10.67F};

// Ouster OS1-32 with gradient beam spacing (OS-1-32-G: dense near the horizon): the
// beam_altitude_angles of the unit in the Ouster SDK's published sample metadata (firmware
// 2.1.1, tests/pcaps/OS-1-32-G_v2.1.1_1024x10.json), rows 0..31. Each unit's own angles differ by
// a few hundredths of a degree.
const std::vector<float> kOs1_32Gradient = {12.75F, 10.03F, 7.27F,  4.47F,  3.41F,   2.35F,   2.02F,   1.65F,
                                            1.29F,  0.93F,  0.6F,   0.23F,  -0.13F,  -0.49F,  -0.83F,  -1.17F,
                                            -1.54F, -1.88F, -2.24F, -2.6F,  -2.96F,  -3.65F,  -4.36F,  -5.06F,
                                            -5.76F, -7.17F, -8.57F, -9.95F, -11.31F, -12.66F, -14.01F, -15.32F};
// A preset whose rows are the beams of a table: sorted from the highest beam (row 0) down; the
// field of view reaches half a beam gap beyond the outermost beams (the uniform K matrix's
// edges, used only when the table is dropped).
SensorModel beamPreset(std::vector<float> beams, int cols) {
  std::sort(beams.begin(), beams.end(), [](float a, float b) { return a > b; });
  SensorModel m;
  m.rows = static_cast<int>(beams.size());
  m.cols = cols;
  m.fov_up_deg = beams.front() + 0.5F * (beams[0] - beams[1]);
  m.fov_down_deg = beams.back() - 0.5F * (beams[beams.size() - 2] - beams.back());
  m.beam_elevation_deg = std::move(beams);
  return m;
}

const std::map<std::string, SensorModel>& presets() {
  // Vertical fields of view from the data sheets; columns = azimuth increments.
  static const std::map<std::string, SensorModel> p = {
      {"kitti", {64, 2048, 2.0F, -24.9F, {}}},
      {"hdl64", {64, 2048, 2.0F, -24.9F, {}}},
      {"vlp16", {16, 1800, 15.0F, -15.0F, {}}},
      {"os0-32", {32, 2048, 45.0F, -45.0F, {}}},
      {"os0-64", {64, 2048, 45.0F, -45.0F, {}}},
      {"os0-128", {128, 2048, 45.0F, -45.0F, {}}},
      {"os1-32", {32, 2048, 22.5F, -22.5F, {}}},
      {"os1-64", {64, 2048, 22.5F, -22.5F, {}}},
      {"os1-128", {128, 2048, 22.5F, -22.5F, {}}},
      {"os2-32", {32, 2048, 11.25F, -11.25F, {}}},
      {"os2-64", {64, 2048, 11.25F, -11.25F, {}}},
      {"os2-128", {128, 2048, 11.25F, -11.25F, {}}},
      // 0.2 degrees of azimuth at 10 Hz (Pandar: 1800 firings per turn; Velodyne: 1808)
      {"pandar64", beamPreset(kPandar64, 1800)},
      {"pandar40p", beamPreset(kPandar40P, 1800)},
      {"vlp32c", beamPreset(kVlp32c, 1808)},
      {"os1-32-g", beamPreset(kOs1_32Gradient, 1024)},
      {"hdl32", beamPreset(kHdl32, 2048)},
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

namespace {
std::string checkBeamTable(const SensorModel& m) {
  const auto& b = m.beam_elevation_deg;
  if (b.empty()) return {};
  std::ostringstream s;
  if (static_cast<int>(b.size()) != m.rows) {
    s << "beam table has " << b.size() << " elevations, rows is " << m.rows;
    return s.str();
  }
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (!std::isfinite(b[i]) || b[i] > 90.0F || b[i] < -90.0F) {
      s << "beam elevation " << i << " (" << b[i] << ") must be finite and within [-90, 90] degrees";
      return s.str();
    }
    if (i > 0 && !(b[i] < b[i - 1])) {
      s << "beam elevations must fall from row 0 down: row " << i << " (" << b[i] << ") is not below row " << i - 1
        << " (" << b[i - 1] << ")";
      return s.str();
    }
  }
  return {};
}
}  // namespace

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
  } else if (!finite(p.sensor.fov_up_deg) || !finite(p.sensor.fov_down_deg) || p.sensor.fov_up_deg > 90.0F ||
             p.sensor.fov_down_deg < -90.0F) {
    s << "fov_up " << p.sensor.fov_up_deg << " / fov_down " << p.sensor.fov_down_deg
      << " must be finite and within [-90, 90] degrees";
  } else if (p.sensor.fov_up_deg <= p.sensor.fov_down_deg) {
    s << "fov_up " << p.sensor.fov_up_deg << " must be greater than fov_down " << p.sensor.fov_down_deg;
  } else if (const std::string e = checkBeamTable(p.sensor); !e.empty()) {
    s << e;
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
    case RowSource::Ring: return "ring";
  }
  return "?";
}

RowSource parseRowSource(const std::string& s) {
  if (s == "inclination") return RowSource::Inclination;
  if (s == "firing_order") return RowSource::FiringOrder;
  if (s == "auto") return RowSource::Auto;
  if (s == "ring") return RowSource::Ring;
  throw InvalidInput("unknown row source '" + s + "' (known: inclination, firing_order, auto, ring)");
}

}  // namespace hfsd
