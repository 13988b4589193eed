#include "tools/eval/breakdown.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <unordered_map>

#include "tools/eval/errors.hpp"
#include "io/kitti.hpp"
#include "hfsd/free_space_detector.hpp"

namespace hfsd {
namespace eval {

const std::array<float, kRangeBands + 1> kRangeBandEdges = {
    0.0F, 10.0F, 20.0F, 30.0F, 40.0F, 60.0F, std::numeric_limits<float>::infinity()};
const std::array<float, kHeightBands - 1> kHeightBandEdges = {
    -0.1F, 0.1F, 0.3F, 0.5F, 1.0F, 2.0F, std::numeric_limits<float>::infinity()};

Breakdown& Breakdown::operator+=(const Breakdown& o) {
  for (const auto& [k, v] : o.per_class) {
    Count& c = per_class[k];
    c.fp += v.fp;
    c.fn += v.fn;
    c.truth += v.truth;
  }
  for (int i = 0; i < kRangeBands; ++i) {
    per_range[i].fp += o.per_range[i].fp;
    per_range[i].fn += o.per_range[i].fn;
    per_range[i].truth += o.per_range[i].truth;
  }
  for (int i = 0; i < kHeightBands; ++i) {
    fp_per_height[i] += o.fp_per_height[i];
    fn_per_height[i] += o.fn_per_height[i];
  }
  return *this;
}

int rangeBand(float range) {
  for (int i = 0; i < kRangeBands; ++i) {
    if (range < kRangeBandEdges[i + 1]) return i;
  }
  return kRangeBands - 1;
}

int heightBand(float h) {
  if (std::isnan(h)) return kHeightBands - 1;
  for (int i = 0; i < kHeightBands - 1; ++i) {
    if (h < kHeightBandEdges[i]) return i;
  }
  return kHeightBands - 2;
}

std::string rangeBandName(int band) {
  std::ostringstream s;
  s << kRangeBandEdges[band] << '-';
  if (band == kRangeBands - 1) {
    s << "inf";
  } else {
    s << kRangeBandEdges[band + 1];
  }
  return s.str();
}

std::string heightBandName(int band) {
  if (band == kHeightBands - 1) return "no-ground";
  std::ostringstream s;
  if (band == 0) {
    s << "<" << kHeightBandEdges[0];
  } else if (band == kHeightBands - 2) {
    s << ">=" << kHeightBandEdges[band - 1];
  } else {
    s << kHeightBandEdges[band - 1] << ".." << kHeightBandEdges[band];
  }
  return s.str();
}

std::string className(std::uint32_t c) {
  switch (c) {
    case 0: return "unlabeled";
    case 1: return "outlier";
    case 10: return "car";
    case 11: return "bicycle";
    case 13: return "bus";
    case 15: return "motorcycle";
    case 16: return "on-rails";
    case 18: return "truck";
    case 20: return "other-vehicle";
    case 30: return "person";
    case 31: return "bicyclist";
    case 32: return "motorcyclist";
    case 40: return "road";
    case 44: return "parking";
    case 48: return "sidewalk";
    case 49: return "other-ground";
    case 50: return "building";
    case 51: return "fence";
    case 52: return "other-structure";
    case 60: return "lane-marking";
    case 70: return "vegetation";
    case 71: return "trunk";
    case 72: return "terrain";
    case 80: return "pole";
    case 81: return "traffic-sign";
    case 99: return "other-object";
    case 252: return "moving-car";
    case 253: return "moving-bicyclist";
    case 254: return "moving-person";
    case 255: return "moving-motorcyclist";
    case 256: return "moving-on-rails";
    case 257: return "moving-bus";
    case 258: return "moving-truck";
    case 259: return "moving-other-vehicle";
    default: return "class-" + std::to_string(c);
  }
}

namespace {

Eigen::Vector3f targetPoint(const hfsd::CloudView& cloud, const Eigen::Isometry3f& t, std::size_t i) {
  const std::uint32_t row = static_cast<std::uint32_t>(i / cloud.width);
  const std::uint32_t col = static_cast<std::uint32_t>(i % cloud.width);
  const std::uint8_t* pt = cloud.point(row, col);
  return t * Eigen::Vector3f(readField(pt, cloud.x), readField(pt, cloud.y), readField(pt, cloud.z));
}

std::int64_t cellKey(float x, float y, int dx, int dy) {
  const std::int64_t cx = static_cast<std::int64_t>(std::floor(x / kGroundCell)) + dx;
  const std::int64_t cy = static_cast<std::int64_t>(std::floor(y / kGroundCell)) + dy;
  return (cx << 32) ^ (cy & 0xffffffffLL);
}

void checkSizes(const hfsd::CloudView& cloud, std::size_t a, std::size_t b) {
  if (a != cloud.size() || b != cloud.size()) {
    std::ostringstream s;
    s << "breakdown: " << cloud.size() << " points but " << a << " predictions and " << b << " labels";
    throw EvalError(s.str());
  }
}

}  // namespace

std::vector<float> localGroundHeight(const hfsd::CloudView& cloud, const Eigen::Isometry3f& sensor_to_target,
                                     const std::vector<std::uint32_t>& raw_labels, Protocol protocol) {
  checkSizes(cloud, raw_labels.size(), raw_labels.size());
  const std::size_t n = cloud.size();
  std::vector<Eigen::Vector3f> p(n);
  std::unordered_map<std::int64_t, std::vector<float>> cells;
  for (std::size_t i = 0; i < n; ++i) {
    p[i] = targetPoint(cloud, sensor_to_target, i);
    if (!p[i].allFinite()) continue;
    if (groundTruth(protocol, raw_labels[i]) == Truth::Ground)
      cells[cellKey(p[i].x(), p[i].y(), 0, 0)].push_back(p[i].z());
  }
  // The median of each 3 x 3 block, computed once per cell that has a point.
  std::unordered_map<std::int64_t, float> median;
  std::vector<float> block;
  std::vector<float> out(n, std::numeric_limits<float>::quiet_NaN());
  for (std::size_t i = 0; i < n; ++i) {
    if (!p[i].allFinite()) continue;
    const std::int64_t key = cellKey(p[i].x(), p[i].y(), 0, 0);
    auto it = median.find(key);
    if (it == median.end()) {
      block.clear();
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          const auto c = cells.find(cellKey(p[i].x(), p[i].y(), dx, dy));
          if (c != cells.end()) block.insert(block.end(), c->second.begin(), c->second.end());
        }
      }
      float m = std::numeric_limits<float>::quiet_NaN();
      if (!block.empty()) {
        const auto mid = block.begin() + static_cast<std::ptrdiff_t>(block.size() / 2);
        std::nth_element(block.begin(), mid, block.end());
        m = *mid;
      }
      it = median.emplace(key, m).first;
    }
    out[i] = it->second;
  }
  return out;
}

Breakdown breakdown(const hfsd::CloudView& cloud, const Eigen::Isometry3f& sensor_to_target,
                    const std::vector<std::uint8_t>& predicted, const std::vector<std::uint32_t>& raw_labels,
                    Protocol protocol) {
  checkSizes(cloud, predicted.size(), raw_labels.size());
  const std::vector<float> ground = localGroundHeight(cloud, sensor_to_target, raw_labels, protocol);
  Breakdown b;
  for (std::size_t i = 0; i < predicted.size(); ++i) {
    const Truth t = groundTruth(protocol, raw_labels[i]);
    if (t == Truth::Unscored) continue;
    const Eigen::Vector3f q = targetPoint(cloud, sensor_to_target, i);
    const bool pg = predictedGround(protocol, predicted[i]);
    const bool fp = pg && t == Truth::NonGround, fn = !pg && t == Truth::Ground;
    Breakdown::Count& c = b.per_class[io::semanticClass(raw_labels[i])];
    Breakdown::Count& r = b.per_range[rangeBand(std::hypot(q.x(), q.y()))];
    c.truth++;
    r.truth++;
    c.fp += fp;
    c.fn += fn;
    r.fp += fp;
    r.fn += fn;
    if (fp) b.fp_per_height[heightBand(q.z() - ground[i])]++;
    if (fn) b.fn_per_height[heightBand(q.z() - ground[i])]++;
  }
  return b;
}

void printBreakdown(const Breakdown& b, const std::string& title) {
  std::uint64_t fp = 0, fn = 0;
  for (const auto& r : b.per_range) {
    fp += r.fp;
    fn += r.fn;
  }
  const auto share = [](std::uint64_t v, std::uint64_t of) { return of ? 100.0 * double(v) / double(of) : 0.0; };
  std::printf("\nBREAKDOWN %s: FP %llu, FN %llu (scored points only)\n", title.c_str(),
              static_cast<unsigned long long>(fp), static_cast<unsigned long long>(fn));
  std::printf("  %-22s %9s %9s %6s %9s %6s\n", "class", "points", "FP", "FP%", "FN", "FN%");
  for (const auto& [k, v] : b.per_class) {
    if (v.fp == 0 && v.fn == 0) continue;
    std::printf("  %-22s %9llu %9llu %6.1f %9llu %6.1f\n", (std::to_string(k) + " " + className(k)).c_str(),
                static_cast<unsigned long long>(v.truth), static_cast<unsigned long long>(v.fp), share(v.fp, fp),
                static_cast<unsigned long long>(v.fn), share(v.fn, fn));
  }
  std::printf("  %-22s %9s %9s %6s %9s %6s\n", "range m", "points", "FP", "FP%", "FN", "FN%");
  for (int i = 0; i < kRangeBands; ++i) {
    const auto& v = b.per_range[i];
    std::printf("  %-22s %9llu %9llu %6.1f %9llu %6.1f\n", rangeBandName(i).c_str(),
                static_cast<unsigned long long>(v.truth), static_cast<unsigned long long>(v.fp), share(v.fp, fp),
                static_cast<unsigned long long>(v.fn), share(v.fn, fn));
  }
  std::printf("  %-22s %9s %6s %9s %6s\n", "height above gnd m", "FP", "FP%", "FN", "FN%");
  for (int i = 0; i < kHeightBands; ++i) {
    std::printf("  %-22s %9llu %6.1f %9llu %6.1f\n", heightBandName(i).c_str(),
                static_cast<unsigned long long>(b.fp_per_height[i]), share(b.fp_per_height[i], fp),
                static_cast<unsigned long long>(b.fn_per_height[i]), share(b.fn_per_height[i], fn));
  }
}

}  // namespace eval
}  // namespace hfsd
