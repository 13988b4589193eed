#include "tools/eval/metrics.hpp"

#include <limits>
#include <cstdio>
#include <sstream>

#include "tools/eval/errors.hpp"
#include "io/kitti.hpp"
#include "hfsd/free_space_detector.hpp"

namespace hfsd {
namespace eval {
namespace {

double ratio(std::uint64_t num, std::uint64_t den) {
  return den == 0 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(num) / static_cast<double>(den);
}

}  // namespace

Protocol parseProtocol(const std::string& s) {
  if (s == "hfsd") return Protocol::Hfsd;
  if (s == "benchmark") return Protocol::Benchmark;
  throw UsageError("unknown protocol '" + s + "' (known: hfsd, benchmark)");
}

const char* toString(Protocol p) {
  switch (p) {
    case Protocol::Hfsd: return "hfsd";
    case Protocol::Benchmark: return "benchmark";
  }
  return "?";
}

const char* describe(Protocol p) {
  switch (p) {
    case Protocol::Hfsd:
      return "hfsd: ground = {40 road, 44 parking, 48 sidewalk, 49 other-ground, 60 lane-marking}; "
             "all other classes (terrain 72, vegetation 70 included) non-ground; 0, 1 not scored";
    case Protocol::Benchmark:
      return "benchmark: ground = {40, 44, 48, 49, 60, 72 terrain}; 70 vegetation, 0, 1 not scored; "
             "all other classes non-ground";
  }
  return "?";
}

Truth groundTruth(Protocol protocol, std::uint32_t raw_label) {
  const std::uint32_t c = io::semanticClass(raw_label);
  if (c == 0 || c == 1) return Truth::Unscored;
  switch (c) {
    case 40:
    case 44:
    case 48:
    case 49:
    case 60: return Truth::Ground;
    default: break;
  }
  if (protocol == Protocol::Benchmark) {
    if (c == 72) return Truth::Ground;
    if (c == 70) return Truth::Unscored;
  }
  return Truth::NonGround;
}

Metrics computeMetrics(const Confusion& c) {
  Metrics m;
  m.iou = ratio(c.tp, c.tp + c.fp + c.fn);
  m.precision = ratio(c.tp, c.tp + c.fp);
  m.recall = ratio(c.tp, c.tp + c.fn);
  m.f1 = ratio(2 * c.tp, 2 * c.tp + c.fp + c.fn);
  m.iou_nonground = ratio(c.tn, c.tn + c.fn + c.fp);
  m.miou = 0.5 * (m.iou + m.iou_nonground);
  return m;
}

bool predictedGround(Protocol protocol, std::uint8_t label) {
  return protocol == Protocol::Benchmark ? hfsd::isGround(label) : label == hfsd::kGround;
}

Confusion score(Protocol protocol, const std::vector<std::uint8_t>& predicted,
                const std::vector<std::uint32_t>& raw_labels) {
  if (predicted.size() != raw_labels.size()) {
    std::ostringstream s;
    s << "prediction has " << predicted.size() << " points but there are " << raw_labels.size() << " labels";
    throw EvalError(s.str());
  }
  Confusion c;
  for (std::size_t i = 0; i < predicted.size(); ++i) {
    c.add(predictedGround(protocol, predicted[i]), groundTruth(protocol, raw_labels[i]));
  }
  return c;
}

SurfaceSplit& SurfaceSplit::operator+=(const SurfaceSplit& o) {
  paved_as_paved += o.paved_as_paved;
  paved_as_terrain += o.paved_as_terrain;
  terrain_as_paved += o.terrain_as_paved;
  terrain_as_terrain += o.terrain_as_terrain;
  vegetation_as_paved += o.vegetation_as_paved;
  vegetation_as_terrain += o.vegetation_as_terrain;
  return *this;
}

SurfaceSplit surfaceSplit(const std::vector<std::uint8_t>& predicted, const std::vector<std::uint32_t>& raw_labels) {
  if (predicted.size() != raw_labels.size()) throw EvalError("surface split: prediction and labels differ in length");
  SurfaceSplit s;
  for (std::size_t i = 0; i < predicted.size(); ++i) {
    const std::uint8_t p = predicted[i];
    if (!hfsd::isGround(p)) continue;
    const bool t = p == hfsd::kTerrain;
    switch (raw_labels[i] & 0xFFFFU) {
      case 40:
      case 44:
      case 48:
      case 49:
      case 60: (t ? s.paved_as_terrain : s.paved_as_paved)++; break;
      case 72: (t ? s.terrain_as_terrain : s.terrain_as_paved)++; break;
      case 70: (t ? s.vegetation_as_terrain : s.vegetation_as_paved)++; break;
      default: break;
    }
  }
  return s;
}

std::string surfaceLine(const SurfaceSplit& s) {
  const auto share = [](std::uint64_t part, std::uint64_t other) {
    const std::uint64_t n = part + other;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f%%", n ? 100.0 * static_cast<double>(part) / static_cast<double>(n) : 0.0);
    return std::string(buf);
  };
  std::ostringstream o;
  o << "SURFACE paved_ground=" << s.paved_as_paved + s.paved_as_terrain
    << " as_paved=" << share(s.paved_as_paved, s.paved_as_terrain)
    << " terrain_ground=" << s.terrain_as_paved + s.terrain_as_terrain
    << " as_terrain=" << share(s.terrain_as_terrain, s.terrain_as_paved)
    << " vegetation_ground=" << s.vegetation_as_paved + s.vegetation_as_terrain
    << " as_terrain=" << share(s.vegetation_as_terrain, s.vegetation_as_paved);
  return o.str();
}

}  // namespace eval
}  // namespace hfsd
