#include "test_clouds.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <sensor_msgs/PointField.h>

#include "ros/cloud_conversion.hpp"

namespace hfsd_test {

namespace {

constexpr double kPi = 3.14159265358979323846;
using hfsd::ros_conversion::pointField;

// Nearest hit of the ray o + t d with the floor z = -h, a box and a wall; false: no return.
bool cast(const double d[3], double h, double p[3]) {
  double best = 40.0;  // max range
  bool hit = false;
  const auto take = [&](double t) {
    if (t > 0.1 && t < best) {
      best = t;
      hit = true;
    }
  };
  if (d[2] < -1e-6) take(-h / d[2]);  // floor
  // Box x in [4, 5.5], y in [-1, 1], z in [-h, -h + 1.2] (slab test).
  {
    const double lo[3] = {4.0, -1.0, -h}, hi[3] = {5.5, 1.0, -h + 1.2};
    double t0 = 0.0, t1 = best;
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      if (std::abs(d[k]) < 1e-12) {
        ok = 0.0 >= lo[k] && 0.0 <= hi[k];
        continue;
      }
      double a = (lo[k]) / d[k], b = (hi[k]) / d[k];
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
      ok = t0 <= t1;
    }
    if (ok) take(t0);
  }
  // Wall y = 8 (left side), 3 m high.
  if (d[1] > 1e-6) {
    const double t = 8.0 / d[1];
    const double z = t * d[2];
    if (z >= -h && z <= -h + 3.0) take(t);
  }
  if (!hit) return false;
  for (int k = 0; k < 3; ++k) p[k] = best * d[k];
  return true;
}

}  // namespace

sensor_msgs::PointCloud2 makeScan(const ScanOptions& o) {
  using sensor_msgs::PointField;
  sensor_msgs::PointCloud2 msg;
  msg.header.frame_id = o.frame_id;
  const std::uint8_t type = o.float64 ? PointField::FLOAT64 : PointField::FLOAT32;
  const std::uint32_t s = o.float64 ? 8 : 4;
  // f32: x 0, y 4, z 8, pad, intensity 16, index 20, pad to 32.  f64: x 0, y 8, z 16, intensity 24, index 28.
  const std::uint32_t intensity_off = o.float64 ? 24 : 16;
  const std::uint32_t index_off = intensity_off + 4;
  msg.fields = {pointField("x", 0, type), pointField("y", s, type), pointField("z", 2 * s, type),
                pointField("intensity", intensity_off, PointField::FLOAT32),
                pointField("index", index_off, PointField::UINT32)};
  msg.point_step = o.float64 ? 40 : 32;
  msg.is_bigendian = false;

  struct P {
    double x, y, z;
    bool valid;
  };
  std::vector<P> pts;
  pts.reserve(static_cast<std::size_t>(o.rows) * o.cols);
  const double fov_up = 2.0 * kPi / 180.0, fov_down = -24.0 * kPi / 180.0;
  for (int r = 0; r < o.rows; ++r) {
    const double theta = fov_up - (r + 0.5) * (fov_up - fov_down) / o.rows;
    for (int c = 0; c < o.cols; ++c) {
      const double phi = kPi - (c + 0.5) * 2.0 * kPi / o.cols;  // column w/2 looks along +x
      const double d[3] = {std::cos(theta) * std::cos(phi), std::cos(theta) * std::sin(phi), std::sin(theta)};
      double p[3] = {0, 0, 0};
      const bool valid = cast(d, o.sensor_height, p);
      pts.push_back({p[0], p[1], p[2], valid});
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (o.organized && o.nan_points) {
    for (std::size_t i = 0; i < pts.size(); i += 97) pts[i] = {nan, nan, nan, false};
  }
  std::vector<P> kept;
  if (o.organized) {
    kept = pts;
    msg.height = static_cast<std::uint32_t>(o.rows);
    msg.width = static_cast<std::uint32_t>(o.cols);
  } else {
    for (const P& p : pts) {
      if (p.valid) kept.push_back(p);
    }
    msg.height = 1;
    msg.width = static_cast<std::uint32_t>(kept.size());
  }
  msg.is_dense = false;
  msg.row_step = msg.width * msg.point_step + o.row_padding;
  msg.data.assign(static_cast<std::size_t>(msg.row_step) * msg.height, 0xAB);  // padding is not zero
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < msg.height; ++r) {
    for (std::uint32_t c = 0; c < msg.width; ++c, ++i) {
      std::uint8_t* pt = msg.data.data() + static_cast<std::size_t>(r) * msg.row_step + c * msg.point_step;
      const P& p = kept[i];
      const double xyz[3] = {p.valid ? p.x : (std::isnan(p.x) ? nan : 0.0),
                             p.valid ? p.y : (std::isnan(p.y) ? nan : 0.0),
                             p.valid ? p.z : (std::isnan(p.z) ? nan : 0.0)};
      for (int k = 0; k < 3; ++k) {
        if (o.float64) {
          std::memcpy(pt + k * 8, &xyz[k], 8);
        } else {
          const float f = static_cast<float>(xyz[k]);
          std::memcpy(pt + k * 4, &f, 4);
        }
      }
      const float intensity = static_cast<float>(i % 256) / 255.0F;
      const auto index = static_cast<std::uint32_t>(i);
      std::memcpy(pt + intensity_off, &intensity, 4);
      std::memcpy(pt + index_off, &index, 4);
    }
  }
  return msg;
}

int fieldOffset(const sensor_msgs::PointCloud2& cloud, const std::string& name) {
  for (const auto& f : cloud.fields) {
    if (f.name == name) return static_cast<int>(f.offset);
  }
  return -1;
}

double readAs(const sensor_msgs::PointCloud2& cloud, std::uint32_t row, std::uint32_t col, const std::string& name) {
  for (const auto& f : cloud.fields) {
    if (f.name != name) continue;
    const std::uint8_t* p =
        cloud.data.data() + static_cast<std::size_t>(row) * cloud.row_step + col * cloud.point_step + f.offset;
    switch (f.datatype) {
      case sensor_msgs::PointField::FLOAT32: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case sensor_msgs::PointField::FLOAT64: {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
      case sensor_msgs::PointField::UINT32: {
        std::uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case sensor_msgs::PointField::UINT16: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      default: throw std::runtime_error("readAs: unsupported datatype of field '" + name + "'");
    }
  }
  throw std::runtime_error("readAs: no field '" + name + "'");
}

}  // namespace hfsd_test
