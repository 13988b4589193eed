#include "hfsd/free_space_detector.hpp"
#include "hfsd/simd.hpp"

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
      const bool in_v = hn[c] && std::abs(nz[c]) >= thr;  // eq. 7: p in V (NaN: no normal)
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

namespace {

struct LocalRule {
  float tight, tol, slope, lnz, step, snz, max_slope, refl, refl_on, slope_on;
  float r00, r01, r02, r10, r11, r12, tx, ty;
};

// One row of the local method, all columns at once: each column reads and writes only its
// own state, so the loop is branch-free and vectorises. Labels go out as int32 first.
HFSD_SIMD_CLONES void localRow(const LocalRule& q, int cols, const float* __restrict X, const float* __restrict Y,
              const float* __restrict Z, const float* __restrict rng, const float* __restrict zt,
              const float* __restrict nz, float* __restrict cz, float* __restrict cd, float* __restrict cs,
              std::int32_t* __restrict lab) {
  // Conditions are 0/1 floats combined with max (or) and * (and): selects, not branches.
  for (int c = 0; c < cols; ++c) {
    const float valid = rng[c] > 0.0F ? 1.0F : 0.0F;
    const float xt = q.r00 * X[c] + q.r01 * Y[c] + q.r02 * Z[c] + q.tx;
    const float yt = q.r10 * X[c] + q.r11 * Y[c] + q.r12 * Z[c] + q.ty;
    const float d = std::sqrt(xt * xt + yt * yt);
    const float z = zt[c], z_last = cz[c], d_last = cd[c], slope_last = cs[c];  // state in locals
    const float dd = std::max(d - d_last, 0.0F);
    const float dz = z - (z_last + slope_last * dd);
    const float adz = std::abs(dz);
    const float n = std::abs(nz[c]);                      // NaN: no normal
    const float normal_ok = std::max(n >= q.lnz ? 1.0F : 0.0F, n != n ? 1.0F : 0.0F);
    const float grow = q.slope * dd;
    const float a = adz <= q.tight + 0.02F * dd ? 1.0F : 0.0F;
    const float b = (adz <= q.tol + grow ? 1.0F : 0.0F) * normal_ok;
    const float st = (adz <= q.step + grow ? 1.0F : 0.0F) * (n >= q.snz ? 1.0F : 0.0F);
    const float ground = valid * std::max(a, std::max(b, st));
    const float below = dz < -(q.refl + grow) ? q.refl_on : 0.0F;
    // Follow slopes (ramps, yards): the slope of the last step, limited and smoothed.
    const float s = std::min(std::max((z - z_last) / std::max(dd, 1e-3F), -q.max_slope), q.max_slope);
    const float follow = dd > 0.5F ? ground * q.slope_on : 0.0F;
    // Blends with 0/1 weights (exact: every value is finite): GCC if-converts only a few
    // selects per loop, arithmetic keeps the loop vectorised.
    cs[c] = follow * (0.5F * (slope_last + s)) + (1.0F - follow) * slope_last;
    cz[c] = ground * z + (1.0F - ground) * z_last;
    cd[c] = ground * d + (1.0F - ground) * d_last;
    const float obstacle = valid * (1.0F - ground) * (1.0F - below);
    lab[c] = static_cast<std::int32_t>(ground * kGround + obstacle * kObstacle);  // kInvalid = 0
  }
}

}  // namespace

// Local ground: sweep the rows from the bottom (nearest ground for a spinning LiDAR) to the
// top, keeping per column the last ground pixel's height, horizontal distance and the
// ground slope seen so far. Ground is connected and continuous in the range image, so a
// pixel is ground when its height continues that column's ground (see Params). Points far
// below the expected ground are reflections: invalid, not ground.
void FreeSpaceDetector::classifyLocal(const Eigen::Isometry3f& T) {
  Result& res = result_;
  const Params& p = params_;
  const int rows = res.image.rows(), cols = res.image.cols();
  col_z_.assign(cols, p.ground_height);
  col_d_.assign(cols, 0.0F);
  col_slope_.assign(cols, 0.0F);
  row_labels_.resize(cols);
  const Eigen::Matrix3f& R = T.linear();
  const LocalRule q{p.tight_tolerance, p.height_tolerance, p.tolerance_slope, p.local_normal_z_min,
                    p.step_height,     p.step_normal_z_min, p.max_slope,      p.reflection_depth,
                    p.reflection_depth > 0.0F ? 1.0F : 0.0F, p.max_slope > 0.0F ? 1.0F : 0.0F,
                    R(0, 0),           R(0, 1),             R(0, 2),          R(1, 0),
                    R(1, 1),           R(1, 2),             T.translation().x(), T.translation().y()};
  for (int r = rows - 1; r >= 0; --r) {
    localRow(q, cols, res.image.x.ptr<float>(r), res.image.y.ptr<float>(r), res.image.z.ptr<float>(r),
             res.image.range.ptr<float>(r), res.z_target.ptr<float>(r), res.normal_z.ptr<float>(r), col_z_.data(),
             col_d_.data(), col_slope_.data(), row_labels_.data());
    std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) lab[c] = static_cast<std::uint8_t>(row_labels_[c]);
  }
  res.n_vertical = 0;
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
