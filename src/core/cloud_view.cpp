#include "hfsd/cloud_view.hpp"

#include <limits>
#include <sstream>

namespace hfsd {
namespace {

std::string checkField(const char* name, const FieldLayout& f, std::uint32_t point_step) {
  if (!f.present) return std::string("field '") + name + "' missing";
  if (static_cast<std::uint64_t>(f.offset) + f.size() > point_step) {
    std::ostringstream s;
    s << "field '" << name << "' at offset " << f.offset << " (" << f.size() << " bytes) does not fit in point_step "
      << point_step;
    return s.str();
  }
  return {};
}

}  // namespace

std::string checkCloud(const CloudView& c) {
  if (c.is_bigendian) return "big-endian point data is not supported";
  for (const auto& [name, f] : {std::pair<const char*, const FieldLayout&>{"x", c.x}, {"y", c.y}, {"z", c.z}}) {
    if (!f.present) return std::string("field '") + name + "' missing";
  }
  // Smallest point that holds all three coordinate fields.
  std::uint32_t needed = 0;
  for (const FieldLayout* f : {&c.x, &c.y, &c.z}) {
    needed = std::max<std::uint32_t>(needed, f->offset + f->size());
  }
  if (c.point_step < needed) {
    std::ostringstream s;
    s << "point_step " << c.point_step << " < " << needed << " bytes needed by the x, y, z fields";
    return s.str();
  }
  for (const auto& [name, f] : {std::pair<const char*, const FieldLayout&>{"x", c.x}, {"y", c.y}, {"z", c.z}}) {
    std::string e = checkField(name, f, c.point_step);
    if (!e.empty()) return e;
  }
  for (const auto& [name, f] :
       {std::pair<const char*, const FieldLayout&>{"x", c.x}, {"y", c.y}, {"z", c.z}, {"intensity", c.intensity}}) {
    if (f.present && !f.isFloat()) return std::string("field '") + name + "' must be FLOAT32 or FLOAT64";
  }
  if (c.intensity.present) {
    std::string e = checkField("intensity", c.intensity, c.point_step);
    if (!e.empty()) return e;
  }
  if (c.ring.present) {
    std::string e = checkField("ring", c.ring, c.point_step);
    if (!e.empty()) return e;
  }
  if (c.width == 0 || c.height == 0) {
    std::ostringstream s;
    s << "empty cloud (width " << c.width << ", height " << c.height << ")";
    return s.str();
  }
  const std::uint64_t min_row = static_cast<std::uint64_t>(c.width) * c.point_step;
  if (c.row_step < min_row) {
    std::ostringstream s;
    s << "row_step " << c.row_step << " < width " << c.width << " * point_step " << c.point_step;
    return s.str();
  }
  const std::uint64_t needed_bytes = static_cast<std::uint64_t>(c.row_step) * c.height;
  if (c.data == nullptr) return "point data pointer is null";
  if (c.data_size < needed_bytes) {
    std::ostringstream s;
    s << "data holds " << c.data_size << " bytes < row_step " << c.row_step << " * height " << c.height << " = "
      << needed_bytes;
    return s.str();
  }
  if (c.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    return "cloud has more points than a range image can index";
  }
  return {};
}

void validateCloud(const CloudView& cloud) {
  const std::string e = checkCloud(cloud);
  if (!e.empty()) throw InvalidInput(e);
}

CloudView packedFloatView(const float* data, std::size_t n_points, std::uint32_t floats_per_point,
                          std::uint32_t height) {
  CloudView v;
  v.data = reinterpret_cast<const std::uint8_t*>(data);
  v.data_size = n_points * floats_per_point * sizeof(float);
  v.height = height == 0 ? 1 : height;
  v.width = static_cast<std::uint32_t>(n_points / v.height);
  v.point_step = floats_per_point * static_cast<std::uint32_t>(sizeof(float));
  v.row_step = v.width * v.point_step;
  v.x = {0, FieldType::Float32, true};
  v.y = {4, FieldType::Float32, true};
  v.z = {8, FieldType::Float32, true};
  if (floats_per_point >= 4) v.intensity = {12, FieldType::Float32, true};
  return v;
}

}  // namespace hfsd
