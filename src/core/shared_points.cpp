// Method local, projected clouds: the shared points' window test (shared_points.hpp) and
// FreeSpaceDetector::promoteSharedPoints.
#include "hfsd/free_space_detector.hpp"
#include "detector_workspace.hpp"
#include "simd.hpp"
#include "local_stages.hpp"
#include "shared_points.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>

namespace hfsd {

using detail::kWindowCols;
using detail::kWindowRows;

// Spherical projection puts several points on some pixels, and the pixel keeps its nearest
// (Methods A): the others take its label. Where that label is obstacle, a point behind the
// nearest one is often ground the image does not hold (about one KITTI point in ten shares a
// pixel, and these are 45 % of the ground the walk misses: road and terrain seen past a grass
// blade, a kerb edge, a car's lower edge, rings that fall on the same pixel row). Such a point
// becomes ground when its own height is within tight_tolerance of a ground pixel at most
// kWindowRows rows and kWindowCols columns away. The labels image is unchanged.
namespace detail {
namespace {

static_assert(kWindowRows == 1, "the window's rows: the one above, the point's own and the one below");
constexpr int kWindowWidth = 2 * kWindowCols + 1;  // columns of the window
static_assert(kWindowWidth <= 16, "a row of the window fits one AVX-512 vector");

// The window of a shared point: its height and the ground heights of rows r - 1, r, r + 1
// from column c - 4 (a row beyond the image's edge is row r once more, which changes no "or").
struct WindowRows {
  float h;
  const float *up, *mid, *down;
};
inline WindowRows windowRows(const SharedWindow& q, const SharedPoint& sp) {
  const std::int32_t p = q.point_pixel[sp.index];
  const int r = p / q.cols, c = p % q.cols;
  const std::size_t step = q.ground_step;
  const float* g = q.ground_z + static_cast<std::size_t>(r) * step + static_cast<std::size_t>(c);
  return {q.zrow[0] * sp.x + q.zrow[1] * sp.y + q.zrow[2] * sp.z + q.zrow[3], r > 0 ? g - step : g, g,
          r + 1 < q.rows ? g + step : g};
}

// The portable loop: branch-free over the window (ground_z is NaN off the ground and in its
// margins where nothing wraps, and NaN compares false).
// Both loops read a local copy of the window: the labels' byte stores could alias `w`.
std::size_t promotePortable(const SharedWindow& w, std::size_t begin, std::size_t end) {
  const SharedWindow q = w;
  std::size_t promoted = 0;
  for (std::size_t k = begin; k < end; ++k) {
    const SharedPoint& sp = q.shared[k];
    if (q.point_labels[sp.index] != kObstacle) continue;
    const WindowRows w3 = windowRows(q, sp);
    const float h = w3.h;
    bool near = false;
    for (int j = 0; j < kWindowWidth; ++j) {
      near |=
          (std::abs(h - w3.up[j]) <= q.tol) | (std::abs(h - w3.mid[j]) <= q.tol) | (std::abs(h - w3.down[j]) <= q.tol);
    }
    if (near) {
      q.point_labels[sp.index] = kGround;
      ++promoted;
    }
  }
  return promoted;
}

#if defined(HFSD_AVX512)
// One masked vector compare per row of the window (9 lanes of 16), operation for operation
// the portable test: |h - g| (the sign bit cleared) <= tol, ordered (NaN: false). A row beyond
// the image's edge is the point's own row once more, which changes no "or". The division
// stays: a reciprocal or a multiply-shift in its place measured no faster here.
HFSD_AVX512_TARGET std::size_t promoteAvx512(const SharedWindow& w, std::size_t begin, std::size_t end) {
  const SharedWindow q = w;
  const __mmask16 row_lanes = static_cast<__mmask16>((1U << kWindowWidth) - 1U);
  const __m512 tol = _mm512_set1_ps(q.tol);
  const __m512 magnitude = _mm512_castsi512_ps(_mm512_set1_epi32(0x7FFFFFFF));
  std::size_t promoted = 0;
  for (std::size_t k = begin; k < end; ++k) {
    const SharedPoint& sp = q.shared[k];
    if (q.point_labels[sp.index] != kObstacle) continue;
    const WindowRows w3 = windowRows(q, sp);
    const __m512 hv = _mm512_set1_ps(w3.h);
    const __m512 d0 = _mm512_and_ps(_mm512_sub_ps(hv, _mm512_maskz_loadu_ps(row_lanes, w3.up)), magnitude);
    const __m512 d1 = _mm512_and_ps(_mm512_sub_ps(hv, _mm512_maskz_loadu_ps(row_lanes, w3.mid)), magnitude);
    const __m512 d2 = _mm512_and_ps(_mm512_sub_ps(hv, _mm512_maskz_loadu_ps(row_lanes, w3.down)), magnitude);
    const __mmask16 near = _mm512_mask_cmp_ps_mask(row_lanes, d0, tol, _CMP_LE_OQ) |
                           _mm512_mask_cmp_ps_mask(row_lanes, d1, tol, _CMP_LE_OQ) |
                           _mm512_mask_cmp_ps_mask(row_lanes, d2, tol, _CMP_LE_OQ);
    if (near != 0) {
      q.point_labels[sp.index] = kGround;
      ++promoted;
    }
  }
  return promoted;
}
#endif

}  // namespace

std::size_t promoteShared(const SharedWindow& w, std::size_t begin, std::size_t end, SimdPath path) {
#if defined(HFSD_AVX512)
  if (path == SimdPath::Fastest && haveAvx512()) return promoteAvx512(w, begin, end);
#endif
  (void)path;
  return promotePortable(w, begin, end);
}

}  // namespace detail

std::size_t FreeSpaceDetector::promoteSharedPoints(const Eigen::Isometry3f& sensor_to_target, std::size_t begin,
                                                   std::size_t end) {
  Result& res = result_;
  const Eigen::Matrix<float, 1, 4> zrow = sensor_to_target.matrix().row(2);
  const detail::SharedWindow w{ws_->shared_.data(),
                               res.image.point_pixel.data(),
                               ws_->ground_z_.ptr<float>(0),
                               ws_->ground_z_.step1(),
                               res.image.rows(),
                               res.image.cols(),
                               {zrow(0), zrow(1), zrow(2), zrow(3)},
                               params_.tight_tolerance,
                               res.point_labels.data()};
  return detail::promoteShared(w, begin, end, detail::SimdPath::Fastest);
}

}  // namespace hfsd
