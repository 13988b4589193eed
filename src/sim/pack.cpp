// Packing into the byte layouts of real drivers, and the SemanticKITTI writers.
#include <cmath>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "sim/pack.hpp"

#include "io/kitti.hpp"

namespace hfsd {
namespace sim {

namespace {

using Field = PackedCloud::Field;

template <typename T>
void put(std::uint8_t* dst, std::uint32_t offset, T value) {
  std::memcpy(dst + offset, &value, sizeof value);  // unaligned-safe (22-byte points)
}

// One Ouster revolution at 10 Hz spread over the columns, as the driver's `t` field.
constexpr double kScanPeriodNs = 1.0e8;

struct LayoutSpec {
  std::vector<Field> fields;
  std::uint32_t point_step;
};

LayoutSpec layoutSpec(PointLayout layout) {
  using P = PackedCloud;
  switch (layout) {
    case PointLayout::Xyz12: return {{{"x", 0, P::FLOAT32, 1}, {"y", 4, P::FLOAT32, 1}, {"z", 8, P::FLOAT32, 1}}, 12};
    case PointLayout::Kitti16:
      return {
          {{"x", 0, P::FLOAT32, 1}, {"y", 4, P::FLOAT32, 1}, {"z", 8, P::FLOAT32, 1}, {"intensity", 12, P::FLOAT32, 1}},
          16};
    case PointLayout::OusterPcd22:
      return {{{"x", 0, P::FLOAT32, 1},
               {"y", 4, P::FLOAT32, 1},
               {"z", 8, P::FLOAT32, 1},
               {"intensity", 12, P::FLOAT32, 1},
               {"ring", 16, P::UINT16, 1},
               {"range", 18, P::UINT32, 1}},
              22};
    case PointLayout::OusterRos48:
      return {{{"x", 0, P::FLOAT32, 1},
               {"y", 4, P::FLOAT32, 1},
               {"z", 8, P::FLOAT32, 1},
               {"intensity", 16, P::FLOAT32, 1},
               {"t", 20, P::UINT32, 1},
               {"reflectivity", 24, P::UINT16, 1},
               {"ring", 26, P::UINT16, 1},
               {"ambient", 28, P::UINT16, 1},
               {"range", 32, P::UINT32, 1}},
              48};
    case PointLayout::Float64Xyz:
      return {{{"x", 0, P::FLOAT64, 1}, {"y", 8, P::FLOAT64, 1}, {"z", 16, P::FLOAT64, 1}}, 24};
  }
  throw std::invalid_argument("pack: unknown PointLayout");
}

}  // namespace

const char* toString(PointLayout layout) {
  switch (layout) {
    case PointLayout::Xyz12: return "xyz12";
    case PointLayout::Kitti16: return "kitti16";
    case PointLayout::OusterPcd22: return "ouster_pcd22";
    case PointLayout::OusterRos48: return "ouster_ros48";
    case PointLayout::Float64Xyz: return "float64_xyz";
  }
  return "unknown";
}

std::vector<PointLayout> allPointLayouts() {
  return {PointLayout::Xyz12, PointLayout::Kitti16, PointLayout::OusterPcd22, PointLayout::OusterRos48,
          PointLayout::Float64Xyz};
}

PackedCloud pack(const SimCloud& cloud, PointLayout layout, bool with_label_field) {
  LayoutSpec spec = layoutSpec(layout);
  PackedCloud out;
  out.fields = std::move(spec.fields);
  out.point_step = spec.point_step;
  if (with_label_field) {
    out.fields.push_back({kGroundTruthField, out.point_step, PackedCloud::UINT32, 1});
    out.point_step += 4;
  }
  out.width = cloud.width;
  out.height = cloud.height;
  out.row_step = out.width * out.point_step;
  if (static_cast<std::size_t>(cloud.width) * cloud.height != cloud.points.size())
    throw std::invalid_argument("pack: width * height != number of points");
  out.bytes.assign(cloud.points.size() * out.point_step, 0);  // padding stays zero

  const double dt_ns = cloud.model.cols > 0 ? kScanPeriodNs / cloud.model.cols : 0.0;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const SimPoint& p = cloud.points[i];
    std::uint8_t* dst = out.bytes.data() + i * out.point_step;
    if (with_label_field) put<std::uint32_t>(dst, out.point_step - 4, p.label);
    // No-returns carry x = y = z = range = 0 already (ring and t stay, like the Ouster driver).
    switch (layout) {
      case PointLayout::Float64Xyz:
        put<double>(dst, 0, p.x);
        put<double>(dst, 8, p.y);
        put<double>(dst, 16, p.z);
        break;
      case PointLayout::OusterRos48:
        put<float>(dst, 0, p.x);
        put<float>(dst, 4, p.y);
        put<float>(dst, 8, p.z);
        put<float>(dst, 16, p.intensity);
        put<std::uint32_t>(dst, 20, static_cast<std::uint32_t>(std::lround(p.col * dt_ns)));
        put<std::uint16_t>(dst, 24, static_cast<std::uint16_t>(std::lround(p.intensity * 255.0F)));
        put<std::uint16_t>(dst, 26, p.ring);
        put<std::uint16_t>(dst, 28, 0);
        put<std::uint32_t>(dst, 32, p.range_mm);
        break;
      default:  // Xyz12, Kitti16, OusterPcd22 share the leading x y z (intensity ring range)
        put<float>(dst, 0, p.x);
        put<float>(dst, 4, p.y);
        put<float>(dst, 8, p.z);
        if (layout == PointLayout::Xyz12) break;
        put<float>(dst, 12, p.intensity);
        if (layout == PointLayout::Kitti16) break;
        put<std::uint16_t>(dst, 16, p.ring);
        put<std::uint32_t>(dst, 18, p.range_mm);
        break;
    }
  }
  return out;
}

void writeKittiBin(const std::string& path, const SimCloud& cloud) {
  const PackedCloud packed = pack(cloud, PointLayout::Kitti16);
  std::vector<float> xyzi(packed.bytes.size() / sizeof(float));
  std::memcpy(xyzi.data(), packed.bytes.data(), xyzi.size() * sizeof(float));
  io::writeKittiBin(path, xyzi);
}

void writeLabels(const std::string& path, const SimCloud& cloud) {
  std::vector<std::uint32_t> labels;
  labels.reserve(cloud.points.size());
  for (const auto& p : cloud.points) labels.push_back(p.label);
  io::writeKittiLabels(path, labels);
}

}  // namespace sim
}  // namespace hfsd
