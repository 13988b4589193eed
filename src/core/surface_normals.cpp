#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/simd.hpp"
#include "bands.hpp"
#include "height_histogram.hpp"
#include "avx512.hpp"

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
inline void hOne(const float* x, const float* y, const float* z, const float* g, int c, int l, int r, HRow& h,
                 int j) {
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
    has_out[c] = gmin > 0.0F ? 255 : 0;  // the whole 3x3 stencil is valid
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

// Adds n bins to the histogram, bin k into copy k % 4 (kHistogramCopies).
void countBins(const std::int32_t* bin, int n, std::uint32_t* const* copy) {
  static_assert(detail::kHistogramCopies == 4, "the counting is unrolled for four copies");
  int k = 0;
  for (; k + 4 <= n; k += 4) {
    ++copy[0][bin[k]];
    ++copy[1][bin[k + 1]];
    ++copy[2][bin[k + 2]];
    ++copy[3][bin[k + 3]];
  }
  for (; k < n; ++k) ++copy[0][bin[k]];
}

#if defined(HFSD_AVX512)
using detail::firstLanes;
using detail::HeightHistogram;
using detail::kHistogramBin;
using detail::kHistogramColumnStride;
using detail::kHistogramCopies;
using detail::kHistogramNear;
using detail::maxPs;
using detail::minPs;

// The fused kernel on AVX-512, by vertical strips of 16 columns: the horizontal sums of the
// three rows a stencil needs stay in registers and roll down the strip, where the portable
// kernel writes each row's sums to memory and reads them back three times. Every operation
// is the portable kernel's (hOne, vChunk, histogramBin), in its order, so the outputs are the
// same bit for bit (test_simd).
struct HSums {
  __m512 dx, dy, dz, sx, sy, sz, mn, mx;
};

// Columns c0 - 1, c0 and c0 + 1 onwards of one plane row, 16 each. kEdge: a strip at the
// seam or the last one (c0 < 1 or c0 + 17 > cols): the seam wraps as in hChunk, and lanes
// from m on are zero.
template <bool kEdge>
HFSD_AVX512_TARGET inline void neighbours(const float* row, int c0, int m, int cols, __m512& l, __m512& c,
                                          __m512& r) {
  if (!kEdge) {
    l = _mm512_loadu_ps(row + c0 - 1);
    c = _mm512_loadu_ps(row + c0);
    r = _mm512_loadu_ps(row + c0 + 1);
    return;
  }
  alignas(64) float t[18 + 14] = {};
  t[0] = row[(c0 + cols - 1) % cols];
  for (int j = 0; j < m; ++j) t[1 + j] = row[c0 + j];
  t[m + 1] = row[(c0 + m) % cols];
  l = _mm512_loadu_ps(t);
  c = _mm512_loadu_ps(t + 1);
  r = _mm512_loadu_ps(t + 2);
}

// a1 * 10 + (a0 + a2) * 3: the [3 10 3] smoothing (hOne's S along a row, vChunk's down a column).
HFSD_AVX512_TARGET inline __m512 smooth(__m512 a0, __m512 a1, __m512 a2) {
  return _mm512_add_ps(_mm512_mul_ps(a1, _mm512_set1_ps(10.0F)),
                       _mm512_mul_ps(_mm512_add_ps(a0, a2), _mm512_set1_ps(3.0F)));
}

// Lanes 0-3 (as castps512_ps128, which warns in GCC 12 as maxPs explains).
HFSD_AVX512_TARGET inline __m128 low4(__m512 v) { return _mm512_maskz_extractf32x4_ps(0xF, v, 0); }

// a x + b y + c z + t, summed left to right.
HFSD_AVX512_TARGET inline __m512 affine(__m512 a, __m512 b, __m512 c, __m512 t, __m512 x, __m512 y, __m512 z) {
  return _mm512_add_ps(_mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(a, x), _mm512_mul_ps(b, y)), _mm512_mul_ps(c, z)), t);
}

template <bool kEdge>
HFSD_AVX512_TARGET __attribute__((always_inline)) inline HSums hSums(const RangeImage& image, int row, int c0, int m,
                                                                     int cols) {
  HSums h;
  __m512 l, c, r;
  neighbours<kEdge>(image.x.ptr<float>(row), c0, m, cols, l, c, r);
  h.dx = _mm512_sub_ps(r, l);
  h.sx = smooth(l, c, r);  // x[c] * 10 + (x[l] + x[r]) * 3
  neighbours<kEdge>(image.y.ptr<float>(row), c0, m, cols, l, c, r);
  h.dy = _mm512_sub_ps(r, l);
  h.sy = smooth(l, c, r);
  neighbours<kEdge>(image.z.ptr<float>(row), c0, m, cols, l, c, r);
  h.dz = _mm512_sub_ps(r, l);
  h.sz = smooth(l, c, r);
  neighbours<kEdge>(image.range.ptr<float>(row), c0, m, cols, l, c, r);
  h.mn = minPs(r, minPs(c, l));  // std::min(std::min(l, c), r)
  h.mx = maxPs(r, maxPs(c, l));
  return h;
}

struct StripOut {
  float* nz;
  std::uint8_t* has;
  float* zt;
  float* dist;  // null: no distances
};

// Constants of the strips: the transform and the histogram's window, broadcast.
struct StripConsts {
  __m512 one, big, tiny, half, nan, zero, minus_one, coherence;
  __m512 r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz;
  __m128 h_lo, h_nz_min, h_bins, h_bin, h_near, abs4, minus_one4;
};

HFSD_AVX512_TARGET StripConsts stripConsts(const Rot& R, const HeightHistogram* hist) {
  StripConsts k;
  k.one = _mm512_set1_ps(1.0F);
  k.big = _mm512_set1_ps(1e30F);
  k.tiny = _mm512_set1_ps(1e-30F);
  k.half = _mm512_set1_ps(0.5F);
  k.nan = _mm512_set1_ps(std::numeric_limits<float>::quiet_NaN());
  k.zero = _mm512_setzero_ps();
  k.minus_one = _mm512_set1_ps(-1.0F);
  k.coherence = _mm512_set1_ps(R.coherence);
  k.r00 = _mm512_set1_ps(R.r00);
  k.r01 = _mm512_set1_ps(R.r01);
  k.r02 = _mm512_set1_ps(R.r02);
  k.r10 = _mm512_set1_ps(R.r10);
  k.r11 = _mm512_set1_ps(R.r11);
  k.r12 = _mm512_set1_ps(R.r12);
  k.r20 = _mm512_set1_ps(R.r20);
  k.r21 = _mm512_set1_ps(R.r21);
  k.r22 = _mm512_set1_ps(R.r22);
  k.tx = _mm512_set1_ps(R.tx);
  k.ty = _mm512_set1_ps(R.ty);
  k.tz = _mm512_set1_ps(R.tz);
  k.h_lo = _mm_set1_ps(hist ? hist->lo : 0.0F);
  k.h_nz_min = _mm_set1_ps(hist ? hist->nz_min : 0.0F);
  k.h_bins = _mm_set1_ps(hist ? static_cast<float>(hist->bins) : 0.0F);
  k.h_bin = _mm_set1_ps(kHistogramBin);
  k.h_near = _mm_set1_ps(kHistogramNear);
  k.abs4 = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
  k.minus_one4 = _mm_set1_ps(-1.0F);
  return k;
}

// The bins of counted pixels, added to the histogram in batches: increments one after another
// in the strip loop wait on each other's stores.
struct BinQueue {
  static constexpr int kSize = 1024;
  alignas(64) std::int32_t bin[kSize];
  int n = 0;
  std::uint32_t* const* copy;
  explicit BinQueue(std::uint32_t* const* copies) : copy(copies) {}
  void flush() {
    countBins(bin, n, copy);
    n = 0;
  }
  HFSD_AVX512_TARGET void push(__mmask8 which, __m128i bins) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(bin + n), _mm_maskz_compress_epi32(which, bins));
    n += __builtin_popcount(which);
    if (n > kSize - 4) flush();
  }
};

// One strip of 16 columns from c0, rows [r_begin, r_end).
template <bool kDistance, bool kHistogram, bool kEdge>
HFSD_AVX512_TARGET __attribute__((always_inline)) inline void normalStrip(const RangeImage& image, const StripConsts& k,
                                                                         int c0, int r_begin, int r_end,
                                                                         const StripOut& out, BinQueue& q) {
  const int rows = image.rows(), cols = image.cols();
  const __m512 one = k.one, big = k.big, tiny = k.tiny, half = k.half, nan = k.nan, zero = k.zero;
  const __m512 minus_one = k.minus_one, coherence = k.coherence;
  const __m512 r00 = k.r00, r01 = k.r01, r02 = k.r02, r10 = k.r10, r11 = k.r11, r12 = k.r12;
  const __m512 r20 = k.r20, r21 = k.r21, r22 = k.r22, tx = k.tx, ty = k.ty, tz = k.tz;
  const __m128 h_lo = k.h_lo, h_nz_min = k.h_nz_min, h_bins = k.h_bins, h_bin = k.h_bin, h_near = k.h_near;
  const __m128 abs4 = k.abs4, minus_one4 = k.minus_one4;
  static_assert(kHistogramColumnStride == 4, "lanes 0, 4, 8 and 12 of a strip count");
  const int m = std::min(16, cols - c0);
  const __mmask16 lanes = firstLanes(m);
  // Rolling down the strip: the sums of the rows above (h0) and at (h1) the output row, and
  // the inner min / max of the range over those two rows (vChunk's std::min(h0, h1)).
  HSums h0 = hSums<kEdge>(image, std::max(r_begin - 1, 0), c0, m, cols);
  HSums h1 = hSums<kEdge>(image, r_begin, c0, m, cols);
  __m512 pmin = minPs(h1.mn, h0.mn), pmax = maxPs(h1.mx, h0.mx);
  for (int r = r_begin; r < r_end; ++r) {
    // The row below, plane by plane, each used at once (fewer values live at a time):
    // d/du (Scharr x) = [3 10 3] down the column of the row differences, d/dv (Scharr y)
    // = difference down the column of the row smoothings, as in vChunk.
    const int below = std::min(r + 1, rows - 1);
    HSums h2;
    __m512 l, c, rt;
    for (const cv::Mat* plane : {&image.x, &image.y, &image.z, &image.range}) {
      _mm_prefetch(reinterpret_cast<const char*>(plane->ptr<float>(below) + c0 + 32), _MM_HINT_T0);
    }
    neighbours<kEdge>(image.x.ptr<float>(below), c0, m, cols, l, c, rt);
    h2.dx = _mm512_sub_ps(rt, l);
    h2.sx = smooth(l, c, rt);
    const __m512 ax = smooth(h0.dx, h1.dx, h2.dx), bx = _mm512_sub_ps(h2.sx, h0.sx);
    neighbours<kEdge>(image.y.ptr<float>(below), c0, m, cols, l, c, rt);
    h2.dy = _mm512_sub_ps(rt, l);
    h2.sy = smooth(l, c, rt);
    const __m512 ay = smooth(h0.dy, h1.dy, h2.dy), by = _mm512_sub_ps(h2.sy, h0.sy);
    neighbours<kEdge>(image.z.ptr<float>(below), c0, m, cols, l, c, rt);
    h2.dz = _mm512_sub_ps(rt, l);
    h2.sz = smooth(l, c, rt);
    const __m512 az = smooth(h0.dz, h1.dz, h2.dz), bz = _mm512_sub_ps(h2.sz, h0.sz);
    neighbours<kEdge>(image.range.ptr<float>(below), c0, m, cols, l, c, rt);
    h2.mn = minPs(rt, minPs(c, l));  // std::min(std::min(l, c), r), as hOne
    h2.mx = maxPs(rt, maxPs(c, l));
    const __m512 gmin = minPs(h2.mn, pmin);
    const __m512 gmax = maxPs(h2.mx, pmax);
    pmin = minPs(h2.mn, h1.mn);  // for the next row
    pmax = maxPs(h2.mx, h1.mx);
    h0 = h1;
    h1 = h2;
    const __m512 nx = _mm512_sub_ps(_mm512_mul_ps(ay, bz), _mm512_mul_ps(az, by));
    const __m512 ny = _mm512_sub_ps(_mm512_mul_ps(az, bx), _mm512_mul_ps(ax, bz));
    const __m512 nz = _mm512_sub_ps(_mm512_mul_ps(ax, by), _mm512_mul_ps(ay, bx));
    const __m512 len2 =
        _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(nx, nx), _mm512_mul_ps(ny, ny)), _mm512_mul_ps(nz, nz));
    const __m512 ok = minPs(one, _mm512_mul_ps(gmin, big));
    const __m512 inv = _mm512_div_ps(ok, _mm512_maskz_sqrt_ps(0xFFFF, maxPs(tiny, len2)));
    const __m512 ux = _mm512_mul_ps(nx, inv), uy = _mm512_mul_ps(ny, inv), uz = _mm512_mul_ps(nz, inv);
    const __m512 nzt =
        _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(r20, ux), _mm512_mul_ps(r21, uy)), _mm512_mul_ps(r22, uz));
    const __m512 trusted =
        _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(gmax, _mm512_mul_ps(coherence, gmin), _CMP_LE_OQ), nzt);
    const __m512 nz_out = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(ok, half, _CMP_GT_OQ), nan, trusted);
    const std::size_t at = static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c0);
    _mm512_mask_storeu_ps(out.nz + at, lanes, nz_out);
    _mm_mask_storeu_epi8(out.has + at, lanes,
                         _mm_maskz_mov_epi8(_mm512_cmp_ps_mask(gmin, zero, _CMP_GT_OQ), _mm_set1_epi8(-1)));
    // The pixel's own height and distance in the target frame.
    const __m512 x1 = _mm512_maskz_loadu_ps(lanes, image.x.ptr<float>(r) + c0);
    const __m512 y1 = _mm512_maskz_loadu_ps(lanes, image.y.ptr<float>(r) + c0);
    const __m512 z1 = _mm512_maskz_loadu_ps(lanes, image.z.ptr<float>(r) + c0);
    const __m512 g1 = _mm512_maskz_loadu_ps(lanes, image.range.ptr<float>(r) + c0);
    const __m512 zt = _mm512_mul_ps(minPs(one, _mm512_mul_ps(g1, big)), affine(r20, r21, r22, tz, x1, y1, z1));
    _mm512_mask_storeu_ps(out.zt + at, lanes, zt);
    if (kDistance) {
      const __m512 xt = affine(r00, r01, r02, tx, x1, y1, z1), yt = affine(r10, r11, r12, ty, x1, y1, z1);
      const __m512 d = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(g1, zero, _CMP_GT_OQ), minus_one,
                                            _mm512_maskz_sqrt_ps(0xFFFF, _mm512_add_ps(_mm512_mul_ps(xt, xt), _mm512_mul_ps(yt, yt))));
      _mm512_mask_storeu_ps(out.dist + at, lanes, d);
      if (kHistogram) {
        // histogramBin of lanes 0, 4, 8 and 12 (the image columns = 0 mod 4), gathered
        // into 4 lanes first: a 4-wide division, not a 16-wide one.
        const __m512i every4th = _mm512_setr_epi32(0, 4, 8, 12, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0);
        const __m128 zt4 = low4(_mm512_maskz_permutexvar_ps(0xFFFF, every4th, zt));
        const __m128 nz4 = low4(_mm512_maskz_permutexvar_ps(0xFFFF, every4th, nz_out));
        const __m128 d4 = low4(_mm512_maskz_permutexvar_ps(0xFFFF, every4th, d));
        const __m128 fb = _mm_div_ps(_mm_sub_ps(zt4, h_lo), h_bin);
        const __mmask8 counts = _mm_cmp_ps_mask(_mm_and_ps(nz4, abs4), h_nz_min, _CMP_GE_OQ) &
                                _mm_cmp_ps_mask(d4, h_near, _CMP_NGT_UQ) &
                                _mm_cmp_ps_mask(fb, minus_one4, _CMP_GT_OQ) & _mm_cmp_ps_mask(fb, h_bins, _CMP_LT_OQ);
        // Only the pixels that count are queued (the last counter, of those that do not, is
        // never read), and counted in a batch: increments one after another in this loop
        // wait on each other's stores.
        const __mmask8 queued = counts & static_cast<__mmask8>(firstLanes((m + 3) / 4));
        const __m128i bin = _mm_cvttps_epi32(_mm_mask_blend_ps(counts, h_bins, fb));
        q.push(queued, bin);
      }
    }
  }
}

template <bool kDistance, bool kHistogram>
HFSD_AVX512_TARGET void normalStrips(const RangeImage& image, const Rot& R, int r_begin, int r_end,
                                     const StripOut& out, const HeightHistogram* hist,
                                     std::uint32_t* const* copy) {
  const int cols = image.cols();
  const StripConsts k = stripConsts(R, kHistogram ? hist : nullptr);
  BinQueue q(copy);
  for (int c0 = 0; c0 < cols; c0 += 16) {
    if (c0 >= 1 && c0 + 17 <= cols) {
      normalStrip<kDistance, kHistogram, false>(image, k, c0, r_begin, r_end, out, q);
    } else {
      normalStrip<kDistance, kHistogram, true>(image, k, c0, r_begin, r_end, out, q);
    }
  }
  if (kHistogram) q.flush();
}
#endif

}  // namespace

namespace detail {

void computeNormalsInTarget(const RangeImage& image, const Eigen::Isometry3f& sensor_to_target, cv::Mat& normal_z,
                            cv::Mat& has_normal, cv::Mat& z_target, cv::Mat* normals, float max_range_ratio,
                            cv::Mat* horizontal_distance, int threads, const HeightHistogram* histogram,
                            SimdPath path) {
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
  const Rot R{M(0, 0), M(0, 1), M(0, 2), M(1, 0), M(1, 1), M(1, 2), M(2, 0), M(2, 1), M(2, 2), t.x(), t.y(), t.z(),
              max_range_ratio > 0.0F ? max_range_ratio : std::numeric_limits<float>::infinity()};
  const bool bins = histogram && horizontal_distance;
  const auto v_run = normals ? (horizontal_distance ? vChunk<true, true> : vChunk<true, false>)
                             : (horizontal_distance ? vChunk<false, true> : vChunk<false, false>);
  forBandsIndexed(rows, threads, [&](int band, int r_begin, int r_end) {
    alignas(64) HRow h[3];  // horizontal sums of image rows k, in slot k % 3
    alignas(64) std::int32_t bin[kChunk];
    std::uint32_t* copy[kHistogramCopies] = {};
    for (int k = 0; bins && k < kHistogramCopies; ++k) {
      copy[k] = histogram->counts + histogram->stride() * static_cast<std::size_t>(kHistogramCopies * band + k);
    }
#if defined(HFSD_AVX512)
    if (!normals && path == SimdPath::Fastest && haveAvx512()) {
      const StripOut out{normal_z.ptr<float>(), has_normal.ptr<std::uint8_t>(), z_target.ptr<float>(),
                         horizontal_distance ? horizontal_distance->ptr<float>() : nullptr};
      const auto strips = !horizontal_distance ? normalStrips<false, false>
                          : bins              ? normalStrips<true, true>
                                              : normalStrips<true, false>;
      strips(image, R, r_begin, r_end, out, histogram, copy);
      return;
    }
#endif
    (void)path;
    for (int c0 = 0; c0 < cols; c0 += kChunk) {
      const int m = std::min(kChunk, cols - c0);
      const auto sums = [&](int k) {
        hChunk(image.x.ptr<float>(k), image.y.ptr<float>(k), image.z.ptr<float>(k), image.range.ptr<float>(k), cols,
               c0, m, h[k % 3]);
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
          countBins(bin, (m + kHistogramColumnStride - 1) / kHistogramColumnStride, copy);
        }
      }
    }
  });
}

}  // namespace detail

void computeNormalsInTarget(const RangeImage& image, const Eigen::Isometry3f& sensor_to_target, cv::Mat& normal_z,
                            cv::Mat& has_normal, cv::Mat& z_target, cv::Mat* normals, float max_range_ratio,
                            cv::Mat* horizontal_distance, int threads) {
  detail::computeNormalsInTarget(image, sensor_to_target, normal_z, has_normal, z_target, normals, max_range_ratio,
                                 horizontal_distance, threads, nullptr);
}

}  // namespace hfsd
