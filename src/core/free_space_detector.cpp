#include "hfsd/free_space_detector.hpp"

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
  computeSurfaceNormals(res.image, res.normals, res.has_normal);
  switch (params_.method) {
    case Method::Paper: classifyPaper(sensor_to_target); break;
  }
  labelPoints();
  return res;
}

// Height change features (Methods C): transform to the vehicle frame (eq. 6),
// cos(gamma) = n_z (sign-independent), V by eq. 7, G by eq. 8 with k = sigma_factor.
void FreeSpaceDetector::classifyPaper(const Eigen::Isometry3f& T) {
  Result& res = result_;
  const RangeImage& img = res.image;
  const int rows = img.rows(), cols = img.cols();
  res.z_target.create(rows, cols, CV_32F);
  res.labels.create(rows, cols, CV_8U);
  const Eigen::Matrix3f R = T.linear();
  const Eigen::Vector3f t = T.translation();
  const float thr = params_.normal_z_min;

  double sum = 0.0, sum_sq = 0.0;
  std::size_t n_v = 0;
  for (int r = 0; r < rows; ++r) {
    const auto* p = img.xyz.ptr<cv::Vec3f>(r);
    const auto* ok = img.valid.ptr<std::uint8_t>(r);
    auto* n = res.normals.ptr<cv::Vec3f>(r);
    const auto* hn = res.has_normal.ptr<std::uint8_t>(r);
    auto* z = res.z_target.ptr<float>(r);
    auto* lab = res.labels.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      if (!ok[c]) {
        z[c] = 0.0F;
        lab[c] = kInvalid;
        continue;
      }
      const Eigen::Vector3f pt(p[c][0], p[c][1], p[c][2]);
      z[c] = R.row(2).dot(pt) + t.z();
      lab[c] = kObstacle;
      if (!hn[c]) continue;
      const Eigen::Vector3f nt = R * Eigen::Vector3f(n[c][0], n[c][1], n[c][2]);
      n[c] = cv::Vec3f(nt.x(), nt.y(), nt.z());
      if (std::abs(nt.z()) >= thr) {  // eq. 7: p in V
        lab[c] = kGround;             // candidate; eq. 8 below may take it back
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
    const auto* z = res.z_target.ptr<float>(r);
    auto* lab = res.labels.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      if (lab[c] != kGround) continue;
      const double d = std::abs(static_cast<double>(z[c]) - res.mu_v);
      if (!(d < band || (band == 0.0 && d == 0.0))) lab[c] = kObstacle;
    }
  }
}

void FreeSpaceDetector::labelPoints() {
  Result& res = result_;
  const auto& pix = res.image.point_pixel;
  res.point_labels.resize(pix.size());
  res.n_points = pix.size();
  res.n_ground = res.n_obstacle = res.n_invalid = 0;
  const std::uint8_t* lab = res.labels.ptr<std::uint8_t>();
  for (std::size_t i = 0; i < pix.size(); ++i) {
    const std::uint8_t l = pix[i] < 0 ? static_cast<std::uint8_t>(kInvalid) : lab[pix[i]];
    res.point_labels[i] = l;
    res.n_ground += l == kGround;
    res.n_obstacle += l == kObstacle;
  }
  res.n_invalid = res.n_points - res.n_ground - res.n_obstacle;
}

}  // namespace hfsd
