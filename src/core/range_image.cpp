#include "hfsd/range_image.hpp"

#include <cmath>
#include <limits>

namespace hfsd {

namespace {
constexpr float kPi = 3.14159265358979323846F;
constexpr float kDeg = kPi / 180.0F;
}  // namespace

SphericalProjection::SphericalProjection(const SensorModel& m) : rows_(m.rows), cols_(m.cols) {
  const float fov_up = m.fov_up_deg * kDeg;
  const float fov = (m.fov_up_deg - m.fov_down_deg) * kDeg;
  delta_phi_ = -2.0F * kPi / static_cast<float>(cols_);
  c_phi_ = 0.5F * static_cast<float>(cols_);
  delta_theta_ = -fov / static_cast<float>(rows_);
  c_theta_ = fov_up / fov * static_cast<float>(rows_);
}

bool SphericalProjection::project(float x, float y, float z, int& row, int& col) const {
  const float r = std::sqrt(x * x + y * y + z * z);
  if (!(r > 0.0F)) return false;
  float u, v;
  anglesToImage(std::atan2(y, x), std::asin(z / r), u, v);
  col = static_cast<int>(std::floor(u));
  if (col >= cols_) col -= cols_;  // phi == -pi lands on column w: wrap
  if (col < 0) col += cols_;
  row = static_cast<int>(std::floor(v));
  if (row < 0) row = 0;
  if (row >= rows_) row = rows_ - 1;
  return true;
}

void buildRangeImage(const CloudView& cloud, const Params& params, RangeImage& out) {
  validateCloud(cloud);
  const bool organized_input = cloud.height > 1;
  bool spherical = false;
  switch (params.projection) {
    case ProjectionMode::Auto: spherical = !organized_input; break;
    case ProjectionMode::Spherical: spherical = true; break;
    case ProjectionMode::Organized:
      if (!organized_input) {
        throw InvalidInput("projection 'organized' needs an organized cloud, got height 1 (width " +
                           std::to_string(cloud.width) + ")");
      }
      break;
  }

  int rows, cols;
  if (spherical) {
    rows = params.sensor.rows;
    cols = params.sensor.cols;
  } else if (params.organized_transposed) {
    rows = static_cast<int>(cloud.width);
    cols = static_cast<int>(cloud.height);
  } else {
    rows = static_cast<int>(cloud.height);
    cols = static_cast<int>(cloud.width);
  }
  out.xyz.create(rows, cols, CV_32FC3);
  out.valid.create(rows, cols, CV_8U);
  out.range.create(rows, cols, CV_32F);
  out.xyz.setTo(cv::Scalar::all(0));
  out.valid.setTo(cv::Scalar::all(0));
  out.range.setTo(cv::Scalar::all(0));
  out.point_pixel.resize(cloud.size());
  out.projected = spherical;

  const float min_r = params.min_range;
  const float max_r = params.max_range;
  auto* xyz = out.xyz.ptr<cv::Vec3f>();
  auto* valid = out.valid.ptr<std::uint8_t>();
  auto* range = out.range.ptr<float>();
  const SphericalProjection proj(params.sensor);

  std::size_t i = 0;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    for (std::uint32_t c = 0; c < cloud.width; ++c, ++i) {
      const std::uint8_t* pt = cloud.point(r, c);
      const float x = readField(pt, cloud.x);
      const float y = readField(pt, cloud.y);
      const float z = readField(pt, cloud.z);
      float rng = 0.0F;
      if (!isValidReturn(x, y, z, min_r, max_r, rng)) {
        out.point_pixel[i] = -1;
        continue;
      }
      int pix;
      if (spherical) {
        int row, col;
        proj.project(x, y, z, row, col);
        pix = row * cols + col;
        // Nearest range wins (Methods A).
        if (valid[pix] && range[pix] <= rng) {
          out.point_pixel[i] = pix;
          continue;
        }
      } else if (params.organized_transposed) {
        pix = static_cast<int>(c) * cols + static_cast<int>(r);
      } else {
        pix = static_cast<int>(i);
      }
      xyz[pix] = cv::Vec3f(x, y, z);
      valid[pix] = 255;
      range[pix] = rng;
      out.point_pixel[i] = pix;
    }
  }
}

}  // namespace hfsd
