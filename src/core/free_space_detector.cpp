#include "hfsd/free_space_detector.hpp"

#include <algorithm>
#include <cmath>

namespace hfsd {

FreeSpaceDetector::FreeSpaceDetector(const Params& params) { setParams(params); }

void FreeSpaceDetector::setParams(const Params& params) {
  validateParams(params);
  params_ = params;
}

const Result& FreeSpaceDetector::detect(const CloudView& cloud, const Eigen::Isometry3f& sensor_to_target) {
  if (!sensor_to_target.matrix().allFinite()) throw InvalidInput("sensor-to-target transform is not finite");
  Result& res = result_;
  buildRangeImage(cloud, params_, res.image);
  // Eq. 2-6: normals and heights in the target frame, one fused sweep.
  computeNormalsInTarget(res.image, sensor_to_target, res.normal_z, res.has_normal, res.z_target,
                         params_.keep_normals ? &res.normals : nullptr);
  if (!params_.keep_normals) res.normals.release();
  res.labels.create(res.image.rows(), res.image.cols(), CV_8U);
  res.n_vertical = 0;
  res.mu_v = res.sigma_v = 0.0;
  switch (params_.method) {
    case Method::Paper: classifyPaper(); break;
    case Method::Local: classifyLocal(sensor_to_target); break;
  }
  labelPoints();
  return res;
}

// Height change features (Methods C): cos(gamma) = n_z in the vehicle frame, taken
// sign-independently; V by eq. 7; G by eq. 8 with k = sigma_factor.
void FreeSpaceDetector::classifyPaper() {
  Result& res = result_;
  const int rows = res.image.rows(), cols = res.image.cols();
  const float thr = params_.normal_z_min;

  double sum = 0.0, sum_sq = 0.0;
  std::size_t n_v = 0;
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* ok = res.image.valid.ptr<std::uint8_t>(r);
    const std::uint8_t* hn = res.has_normal.ptr<std::uint8_t>(r);
    const float* nz = res.normal_z.ptr<float>(r);
    const float* z = res.z_target.ptr<float>(r);
    std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      const bool in_v = hn[c] && std::abs(nz[c]) >= thr;  // eq. 7: p in V
      lab[c] = !ok[c] ? kInvalid : in_v ? kGround : kObstacle;  // kGround: candidate for eq. 8
      if (in_v) {
        sum += z[c];
        sum_sq += static_cast<double>(z[c]) * z[c];
        ++n_v;
      }
    }
  }
  res.n_vertical = n_v;
  res.mu_v = n_v ? sum / static_cast<double>(n_v) : 0.0;
  const double var = n_v ? sum_sq / static_cast<double>(n_v) - res.mu_v * res.mu_v : 0.0;
  res.sigma_v = var > 0.0 ? std::sqrt(var) : 0.0;

  // Eq. 8: G = {p in V : |z - mu| < k sigma}. With sigma == 0 (a perfectly flat V) the
  // strict inequality would empty G; points exactly at mu are kept then.
  const double band = params_.sigma_factor * res.sigma_v;
  for (int r = 0; r < rows; ++r) {
    const float* z = res.z_target.ptr<float>(r);
    std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      if (lab[c] != kGround) continue;
      const double d = std::abs(static_cast<double>(z[c]) - res.mu_v);
      if (!(d < band || (band == 0.0 && d == 0.0))) lab[c] = kObstacle;
    }
  }
}

// Local ground: sweep the rows from the bottom (nearest ground for a spinning LiDAR) to the
// top, keeping per column the last ground pixel's height, horizontal distance and the
// ground slope seen so far. Ground is connected and continuous in the range image, so a
// pixel is ground when its height continues that column's ground (see Params).
void FreeSpaceDetector::classifyLocal(const Eigen::Isometry3f& T) {
  Result& res = result_;
  const Params& p = params_;
  const int rows = res.image.rows(), cols = res.image.cols();
  col_z_.assign(cols, p.ground_height);
  col_d_.assign(cols, 0.0F);
  col_slope_.assign(cols, 0.0F);
  const Eigen::Matrix3f& R = T.linear();
  const Eigen::Vector3f t = T.translation();
  const float r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2), r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2);
  const float tx = t.x(), ty = t.y();
  std::size_t n_v = 0;

  for (int r = rows - 1; r >= 0; --r) {
    const std::uint8_t* ok = res.image.valid.ptr<std::uint8_t>(r);
    const std::uint8_t* hn = res.has_normal.ptr<std::uint8_t>(r);
    const float* nz = res.normal_z.ptr<float>(r);
    const float* z = res.z_target.ptr<float>(r);
    const float* X = res.image.x.ptr<float>(r);
    const float* Y = res.image.y.ptr<float>(r);
    const float* Z = res.image.z.ptr<float>(r);
    std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      if (!ok[c]) {
        lab[c] = kInvalid;
        continue;
      }
      const float xt = r00 * X[c] + r01 * Y[c] + r02 * Z[c] + tx;
      const float yt = r10 * X[c] + r11 * Y[c] + r12 * Z[c] + ty;
      const float d = std::sqrt(xt * xt + yt * yt);
      const float dd = std::max(d - col_d_[c], 0.0F);
      const float dz = z[c] - (col_z_[c] + col_slope_[c] * dd);
      const float adz = std::abs(dz);
      const float n = hn[c] ? std::abs(nz[c]) : -1.0F;  // -1: no normal
      n_v += n >= p.normal_z_min;
      const float grow = p.tolerance_slope * dd;
      const bool ground = adz <= p.tight_tolerance + 0.02F * dd ||
                          (adz <= p.height_tolerance + grow && (n < 0.0F || n >= p.local_normal_z_min)) ||
                          (adz <= p.step_height + grow && n >= p.step_normal_z_min);
      if (ground) {
        lab[c] = kGround;
        if (p.max_slope > 0.0F && dd > 0.5F) {
          // Follow slopes (ramps, yards): the slope of the last step, limited and smoothed.
          const float s = std::clamp((z[c] - col_z_[c]) / dd, -p.max_slope, p.max_slope);
          col_slope_[c] = 0.5F * (col_slope_[c] + s);
        }
        col_z_[c] = z[c];
        col_d_[c] = d;
      } else if (p.reflection_depth > 0.0F && dz < -(p.reflection_depth + grow)) {
        lab[c] = kInvalid;  // below the ground: a reflection, not a surface
      } else {
        lab[c] = kObstacle;
      }
    }
  }
  res.n_vertical = n_v;
}

void FreeSpaceDetector::labelPoints() {
  Result& res = result_;
  const auto& pix = res.image.point_pixel;
  res.point_labels.resize(pix.size());
  res.n_points = pix.size();
  res.n_ground = res.n_obstacle = 0;
  const std::uint8_t* lab = res.labels.ptr<std::uint8_t>();
  std::size_t counts[3] = {0, 0, 0};
  for (std::size_t i = 0; i < pix.size(); ++i) {
    const std::uint8_t l = pix[i] < 0 ? static_cast<std::uint8_t>(kInvalid) : lab[pix[i]];
    res.point_labels[i] = l;
    ++counts[l];
  }
  res.n_ground = counts[kGround];
  res.n_obstacle = counts[kObstacle];
  res.n_invalid = counts[kInvalid];
}

}  // namespace hfsd
