#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "hfsd/surface_normals.hpp"
#include "normals_in_target.hpp"
#include "simd.hpp"
#include "bands.hpp"
#include "height_histogram.hpp"

namespace hfsd {

namespace {

// One-pixel border: columns wrap around the 360-degree seam (or replicate), rows replicate.
void padForStencil(const cv::Mat& src, cv::Mat& dst, bool wrap_columns) {
  cv::Mat tmp;
  cv::copyMakeBorder(src, tmp, 0, 0, 1, 1, wrap_columns ? cv::BORDER_WRAP : cv::BORDER_REPLICATE);
  cv::copyMakeBorder(tmp, dst, 1, 1, 0, 0, cv::BORDER_REPLICATE);
}

}  // namespace

void computeSurfaceNormals(const RangeImage& image, cv::Mat& normals, cv::Mat& has_normal, bool wrap_columns) {
  const int rows = image.rows();
  const int cols = image.cols();
  normals.create(rows, cols, CV_32FC3);
  has_normal.create(rows, cols, CV_8U);
  const cv::Rect inner(1, 1, cols, rows);

  // Eq. 3 and 4: Scharr derivatives of I_x, I_y, I_z along u and along v (six convolutions).
  cv::Mat du[3], dv[3];
  const cv::Mat* planes[3] = {&image.x, &image.y, &image.z};
  for (int k = 0; k < 3; ++k) {
    cv::Mat padded;
    padForStencil(*planes[k], padded, wrap_columns);
    cv::Scharr(padded, du[k], CV_32F, 1, 0);
    cv::Scharr(padded, dv[k], CV_32F, 0, 1);
    du[k] = du[k](inner);
    dv[k] = dv[k](inner);
  }
  // A pixel has a normal only when its whole 3x3 stencil is valid.
  cv::Mat padded_valid, stencil_valid;
  padForStencil(image.valid, padded_valid, wrap_columns);
  cv::erode(padded_valid, stencil_valid, cv::Mat::ones(3, 3, CV_8U));
  stencil_valid = stencil_valid(inner);

  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* ok = stencil_valid.ptr<std::uint8_t>(r);
    auto* n = normals.ptr<cv::Vec3f>(r);
    auto* hn = has_normal.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      const cv::Vec3f a(du[0].at<float>(r, c), du[1].at<float>(r, c), du[2].at<float>(r, c));
      const cv::Vec3f b(dv[0].at<float>(r, c), dv[1].at<float>(r, c), dv[2].at<float>(r, c));
      // Eq. 5: normalised cross product of the two tangent vectors.
      const cv::Vec3f cr = a.cross(b);
      const float len = std::sqrt(cr.dot(cr));
      // A degenerate stencil (all points on a line) has a zero normal that no bound accepts.
      n[c] = ok[c] && len > 0.0F ? cr * (1.0F / len) : cv::Vec3f(0.0F, 0.0F, 0.0F);
      hn[c] = ok[c] ? 255 : 0;
    }
  }
}

// ------------------------------------------------------------------------------------------
// The fused kernel: per pixel, the Scharr stencils of I_x, I_y, I_z (the same sums as the
// filters above), the cross product, the normal's z in the target frame, has_normal, the
// target-frame height and distance. Planes are contiguous and the loops have no branches,
// so they vectorise; the seam columns wrap.
namespace {

struct Rot {
  float r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz;
  float coherence;  // largest max/min range ratio in a stencil with a trusted normal
};

// The stencils are separable (as in OpenCV's Scharr): per image row, horizontal
// differences D = p[c+1] - p[c-1] and smoothings S = 10 p[c] + 3 (p[c-1] + p[c+1]) of x, y,
// z and the 3-pixel range minimum and maximum; per output row, d/du = 10 D1 + 3 (D0 + D2)
// and d/dv = S2 - S0 over the three rows. The sums are the same as the direct 3x3 stencil's,
// in the same order, so the results are bit-identical to it. The image is swept in chunks
// of kChunk columns, so the three rows of horizontal sums stay in L1 and every array is a
// fixed offset from one pointer.
constexpr int kChunk = 256;
enum HArray { kDx, kDy, kDz, kSx, kSy, kSz, kMin, kMax, kHArrays };
using HRow = float[kHArrays][kChunk];

// Horizontal sums of image column c (neighbours l and r) into chunk slot j of h.
inline void hOne(const float* x, const float* y, const float* z, const float* g, int c, int l, int r, HRow& h, int j) {
  h[kDx][j] = x[r] - x[l];
  h[kDy][j] = y[r] - y[l];
  h[kDz][j] = z[r] - z[l];
  h[kSx][j] = x[c] * 10.0F + (x[l] + x[r]) * 3.0F;
  h[kSy][j] = y[c] * 10.0F + (y[l] + y[r]) * 3.0F;
  h[kSz][j] = z[c] * 10.0F + (z[l] + z[r]) * 3.0F;
  h[kMin][j] = std::min(std::min(g[l], g[c]), g[r]);
  h[kMax][j] = std::max(std::max(g[l], g[c]), g[r]);
}

HFSD_SIMD_CLONES void hInner(const float* __restrict x, const float* __restrict y, const float* __restrict z,
                             const float* __restrict g, int c0, int j0, int j1, HRow& __restrict h) {
  for (int j = j0; j < j1; ++j) {
    const int c = c0 + j;
    hOne(x, y, z, g, c, c - 1, c + 1, h, j);
  }
}

// Horizontal sums of chunk columns [c0, c0 + m) of one image row into h.
void hChunk(const float* x, const float* y, const float* z, const float* g, int cols, int c0, int m, HRow& h) {
  // The seam wraps: column 0's left neighbour is w - 1, column w - 1's right is 0.
  const int j0 = c0 == 0 ? 1 : 0, j1 = c0 + m == cols ? m - 1 : m;
  if (j1 > j0) hInner(x, y, z, g, c0, j0, j1, h);
  if (c0 == 0) hOne(x, y, z, g, 0, cols - 1, cols > 1 ? 1 : 0, h, 0);
  if (c0 + m == cols && cols > 1) hOne(x, y, z, g, cols - 1, cols - 2, 0, h, m - 1);
}

// One output row of a chunk from the horizontal sums of the rows above (h0), at (h1) and
// below (h2); x1, y1, z1, g1 and the outputs point at the chunk's first column.
template <bool kKeepNormals, bool kDistance>
HFSD_SIMD_CLONES void vChunk(const HRow& __restrict h0, const HRow& __restrict h1, const HRow& __restrict h2,
                             const float* __restrict x1, const float* __restrict y1, const float* __restrict z1,
                             const float* __restrict g1, int m, const Rot& R, float* __restrict nz_out,
                             std::uint8_t* __restrict has_out, float* __restrict zt_out, float* __restrict n3_out,
                             float* __restrict dist_out) {
  for (int c = 0; c < m; ++c) {
    // d/du (Scharr x): differences along the row, then [3 10 3] down the column.
    const float ax = h1[kDx][c] * 10.0F + (h0[kDx][c] + h2[kDx][c]) * 3.0F;
    const float ay = h1[kDy][c] * 10.0F + (h0[kDy][c] + h2[kDy][c]) * 3.0F;
    const float az = h1[kDz][c] * 10.0F + (h0[kDz][c] + h2[kDz][c]) * 3.0F;
    // d/dv (Scharr y): [3 10 3] along the row, then the difference down the column.
    const float bx = h2[kSx][c] - h0[kSx][c];
    const float by = h2[kSy][c] - h0[kSy][c];
    const float bz = h2[kSz][c] - h0[kSz][c];
    // Eq. 5: cross product, normalised.
    const float nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
    const float len2 = nx * nx + ny * ny + nz * nz;
    const float gmin = std::min(std::min(h0[kMin][c], h1[kMin][c]), h2[kMin][c]);
    const float gmax = std::max(std::max(h0[kMax][c], h1[kMax][c]), h2[kMax][c]);
    // Masks by arithmetic, not branches, so the loop vectorises: a valid range is >= 1e-30,
    // so min(range * 1e30, 1) is 1 for a complete stencil and 0 otherwise.
    const float ok = std::min(gmin * 1e30F, 1.0F);
    const float inv = ok / std::sqrt(std::max(len2, 1e-30F));
    const float ux = nx * inv, uy = ny * inv, uz = nz * inv;
    const float nzt = R.r20 * ux + R.r21 * uy + R.r22 * uz;
    // A stencil across a depth jump mixes surfaces: its normal means nothing (0, "not up").
    const float trusted = gmax <= R.coherence * gmin ? nzt : 0.0F;
    nz_out[c] = ok > 0.5F ? trusted : std::numeric_limits<float>::quiet_NaN();  // NaN: no normal
    has_out[c] = gmin > 0.0F ? 255 : 0;                                         // the whole 3x3 stencil is valid
    zt_out[c] = std::min(g1[c] * 1e30F, 1.0F) * (R.r20 * x1[c] + R.r21 * y1[c] + R.r22 * z1[c] + R.tz);
    if (kDistance) {  // horizontal distance in the target frame, -1 where invalid
      const float xt = R.r00 * x1[c] + R.r01 * y1[c] + R.r02 * z1[c] + R.tx;
      const float yt = R.r10 * x1[c] + R.r11 * y1[c] + R.r12 * z1[c] + R.ty;
      dist_out[c] = g1[c] > 0.0F ? std::sqrt(xt * xt + yt * yt) : -1.0F;
    }
    if (kKeepNormals) {
      n3_out[3 * c + 0] = R.r00 * ux + R.r01 * uy + R.r02 * uz;
      n3_out[3 * c + 1] = R.r10 * ux + R.r11 * uy + R.r12 * uz;
      n3_out[3 * c + 2] = nzt;
    }
  }
}

// The ground height histogram's bin (detail::histogramBin) of every kHistogramColumnStride-th
// of n pixels, into bin[0, ceil(n / stride)), from the outputs vChunk has just written (still
// in L1). A loop of its own, so both vectorise.
HFSD_SIMD_CLONES void histogramBins(const float* __restrict d, const float* __restrict nz, const float* __restrict zt,
                                    int n, float lo, float nz_min, float fbins, std::int32_t* __restrict bin) {
  constexpr int s = detail::kHistogramColumnStride;
  for (int k = 0; k * s < n; ++k) bin[k] = detail::histogramBin(zt[s * k], nz[s * k], d[s * k], lo, nz_min, fbins);
}

}  // namespace

namespace detail {

void computeNormalsInTarget(const RangeImage& image, const Eigen::Isometry3f& sensor_to_target,
                            const NormalsOptions& options, const NormalsOutputs& out) {
  cv::Mat& normal_z = out.normal_z;
  cv::Mat& has_normal = out.has_normal;
  cv::Mat& z_target = out.z_target;
  cv::Mat* const normals = out.normals;
  cv::Mat* const horizontal_distance = out.horizontal_distance;
  const HeightHistogram* const histogram = out.histogram;
  const float max_range_ratio = options.max_range_ratio;
  const int threads = options.threads;
  const int rows = image.rows(), cols = image.cols();
  for (const cv::Mat* m : {&image.y, &image.z, &image.range, &image.valid}) {
    if (m->rows != rows || m->cols != cols || !m->isContinuous()) {
      throw InvalidInput("range image planes x, y, z, range and valid must be continuous and of one size");
    }
  }
  normal_z.create(rows, cols, CV_32F);
  has_normal.create(rows, cols, CV_8U);
  z_target.create(rows, cols, CV_32F);
  if (normals) normals->create(rows, cols, CV_32FC3);
  if (horizontal_distance) horizontal_distance->create(rows, cols, CV_32F);
  const Eigen::Matrix3f& M = sensor_to_target.linear();
  const Eigen::Vector3f& t = sensor_to_target.translation();
  const Rot R{M(0, 0),
              M(0, 1),
              M(0, 2),
              M(1, 0),
              M(1, 1),
              M(1, 2),
              M(2, 0),
              M(2, 1),
              M(2, 2),
              t.x(),
              t.y(),
              t.z(),
              max_range_ratio > 0.0F ? max_range_ratio : std::numeric_limits<float>::infinity()};
  const bool bins = histogram && horizontal_distance;
  const auto v_run = normals ? (horizontal_distance ? vChunk<true, true> : vChunk<true, false>)
                             : (horizontal_distance ? vChunk<false, true> : vChunk<false, false>);
  forBandsIndexed(rows, threads, [&](int band, int r_begin, int r_end) {
    alignas(64) HRow h[3];  // horizontal sums of image rows k, in slot k % 3
    alignas(64) std::int32_t bin[kChunk];
    static_assert(kHistogramCopies == 4, "the counting below is unrolled for four copies");
    std::uint32_t* copy[kHistogramCopies] = {};
    for (int k = 0; bins && k < kHistogramCopies; ++k) {
      copy[k] = histogram->counts + histogram->stride() * static_cast<std::size_t>(kHistogramCopies * band + k);
    }
    for (int c0 = 0; c0 < cols; c0 += kChunk) {
      const int m = std::min(kChunk, cols - c0);
      const auto sums = [&](int k) {
        hChunk(image.x.ptr<float>(k), image.y.ptr<float>(k), image.z.ptr<float>(k), image.range.ptr<float>(k), cols, c0,
               m, h[k % 3]);
      };
      int next = std::max(r_begin - 1, 0);  // the next image row whose sums are still to do
      for (int r = r_begin; r < r_end; ++r) {
        const int rr[3] = {std::max(r - 1, 0), r, std::min(r + 1, rows - 1)};  // rows replicate
        for (; next <= rr[2]; ++next) sums(next);
        v_run(h[rr[0] % 3], h[rr[1] % 3], h[rr[2] % 3], image.x.ptr<float>(r) + c0, image.y.ptr<float>(r) + c0,
              image.z.ptr<float>(r) + c0, image.range.ptr<float>(r) + c0, m, R, normal_z.ptr<float>(r) + c0,
              has_normal.ptr<std::uint8_t>(r) + c0, z_target.ptr<float>(r) + c0,
              normals ? normals->ptr<float>(r) + 3 * c0 : nullptr,
              horizontal_distance ? horizontal_distance->ptr<float>(r) + c0 : nullptr);
        if (bins) {
          histogramBins(horizontal_distance->ptr<float>(r) + c0, normal_z.ptr<float>(r) + c0,
                        z_target.ptr<float>(r) + c0, m, histogram->lo, histogram->nz_min,
                        static_cast<float>(histogram->bins), bin);
          // Every kHistogramColumnStride-th image column counts (kChunk is a multiple of it),
          // the next such column into the next copy.
          const int counted = (m + kHistogramColumnStride - 1) / kHistogramColumnStride;
          int k = 0;
          for (; k + 4 <= counted; k += 4) {
            ++copy[0][bin[k]];
            ++copy[1][bin[k + 1]];
            ++copy[2][bin[k + 2]];
            ++copy[3][bin[k + 3]];
          }
          for (; k < counted; ++k) ++copy[0][bin[k]];
        }
      }
    }
  });
}

}  // namespace detail

}  // namespace hfsd
