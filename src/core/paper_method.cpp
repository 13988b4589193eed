// Method paper: the paper's H-FSD on the image (eq. 7, 8).
#include "hfsd/free_space_detector.hpp"
#include "simd.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>

namespace hfsd {

namespace {

// Eq. 7 for one row: kGround (a candidate: in V) where the pixel has a normal with
// |n_z| >= thr, kObstacle for the other valid pixels, kInvalid elsewhere. NaN (no normal)
// fails the test.
HFSD_SIMD_CLONES void paperVRow(const std::uint8_t* __restrict ok, const std::uint8_t* __restrict hn,
                                const float* __restrict nz, float thr, int cols, std::uint8_t* __restrict lab) {
  for (int c = 0; c < cols; ++c) {
    const bool in_v = (hn[c] != 0) & (std::abs(nz[c]) >= thr);
    lab[c] = !ok[c] ? static_cast<std::uint8_t>(kInvalid)
             : in_v ? static_cast<std::uint8_t>(kGround)
                    : static_cast<std::uint8_t>(kObstacle);
  }
}

// Eq. 8 for one row: a candidate farther than `band` from mu becomes an obstacle (band 0:
// only the candidates exactly at mu stay).
HFSD_SIMD_CLONES void paperGRow(const float* __restrict z, double mu, double band, int cols,
                                std::uint8_t* __restrict lab) {
  for (int c = 0; c < cols; ++c) {
    const double d = std::abs(static_cast<double>(z[c]) - mu);
    const bool keep = (d < band) | ((band == 0.0) & (d == 0.0));
    lab[c] = lab[c] == kGround && !keep ? static_cast<std::uint8_t>(kObstacle) : lab[c];
  }
}

}  // namespace

// Height change features (Methods C): cos(gamma) = n_z in the vehicle frame, taken
// sign-independently; V by eq. 7; G by eq. 8 with k = sigma_factor.
void FreeSpaceDetector::classifyPaper() {
  Result& res = result_;
  const int rows = res.image.rows(), cols = res.image.cols();
  const float thr = params_.normal_z_min;

  // Eq. 7 per row (vector pass: labels, kGround marking the candidates of V), then the
  // running sums over V in pixel order (one chain, branch-free: adding 0 for a pixel outside
  // V leaves a sum unchanged, so the sums are those of the plain loop, bit for bit).
  double sum = 0.0, sum_sq = 0.0;
  std::size_t n_v = 0;
  for (int r = 0; r < rows; ++r) {
    const float* z = res.z_target.ptr<float>(r);
    std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    paperVRow(res.image.valid.ptr<std::uint8_t>(r), res.has_normal.ptr<std::uint8_t>(r), res.normal_z.ptr<float>(r),
              thr, cols, lab);
    for (int c = 0; c < cols; ++c) {
      const bool in_v = lab[c] == kGround;
      const double zc = in_v ? static_cast<double>(z[c]) : 0.0;
      sum += zc;
      sum_sq += zc * zc;
      n_v += in_v;
    }
  }
  res.n_vertical = n_v;
  res.mu_v = n_v ? sum / static_cast<double>(n_v) : 0.0;
  const double var = n_v ? sum_sq / static_cast<double>(n_v) - res.mu_v * res.mu_v : 0.0;
  res.sigma_v = var > 0.0 ? std::sqrt(var) : 0.0;

  // Eq. 8: G = {p in V : |z - mu| < k sigma}. With sigma == 0 (a perfectly flat V) the
  // strict inequality would empty G; points exactly at mu are kept then.
  const double band = params_.sigma_factor * res.sigma_v;
  for (int r = 0; r < rows; ++r)
    paperGRow(res.z_target.ptr<float>(r), res.mu_v, band, cols, res.labels.ptr<std::uint8_t>(r));
}

}  // namespace hfsd
