// The ground's surface class (method local, the last stage): ground pixels become kTerrain
// where the ground is rough or brighter than the surface under the vehicle (Params, "the
// ground's surface"), and low, rough, gently sloped obstacle pixels become kTerrain too
// (rough ground the column walk rejected). Nothing becomes kGround (paved).
#include "hfsd/free_space_detector.hpp"
#include "detector_workspace.hpp"
#include "simd.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <initializer_list>
#include <type_traits>
#include <utility>

namespace hfsd {

namespace {

constexpr int kWindowRows = 1;       // rows either side of a group's row
constexpr int kWindowGroups = 2;     // groups either side
constexpr float kRoughCap = 5.0F;    // one sample counts at most this many terrain_roughness
constexpr float kMinSamples = 3.0F;  // roughness samples a window needs; fewer: no roughness

// Columns per group: about 0.7 degrees of azimuth (4 of a 2048-column image).
int groupCols(int cols) { return std::max(1, cols / 512); }

// Whether labels [0, n) hold a kGround pixel.
HFSD_SIMD_CLONES bool anyGround(int n, const std::uint8_t* __restrict lab) {
  unsigned any = 0;
  for (int c = 0; c < n; ++c) any |= lab[c] == kGround ? 1U : 0U;
  return any != 0;
}

// One row's cues per pixel, in one pass over the row:
// - roughness samples: v = min(|z(c-k) - 2 z(c) + z(c+k)| / 2, cap) and w = 1 where the pixel
//   and both ring neighbours are kGround, else 0 (0 outside columns [k, cols - k));
// - g = 1 on every kGround pixel;
// - Heights: gz = z on kGround pixels, else 0 (the ground's heights for the rough ground);
// - Intensity (the row of the image's intensity plane, in): where the pixel is kGround and its
//   value usable (finite, >= 0), I = the value and G = 1, else 0; NI / NN the same restricted
//   to distance d < ref_range (the reference's samples).
struct CueRow {
  const std::uint8_t* lab;
  const float *z, *in, *d;
  float *v, *w, *g, *gz, *I, *G, *NI, *NN;
};

// Columns [c0, c1) of a row; Rough: inside [k, cols - k) (the ring neighbours are in the row).
template <bool Intensity, bool Heights, bool Rough>
HFSD_SIMD_CLONES void cueSpan(int c0, int c1, int k, float cap, float ref_range, const std::uint8_t* __restrict lab,
                              const float* __restrict z, const float* __restrict in, const float* __restrict d,
                              float* __restrict v, float* __restrict w, float* __restrict g, float* __restrict gz,
                              float* __restrict I, float* __restrict G, float* __restrict NI, float* __restrict NN) {
  for (int c = c0; c < c1; ++c) {
    const bool ground = lab[c] == kGround;
    g[c] = ground ? 1.0F : 0.0F;
    if (Heights) gz[c] = ground ? z[c] : 0.0F;
    if (Rough) {
      const bool ok = (lab[c - k] == kGround) & ground & (lab[c + k] == kGround);
      const float dz = std::min(std::abs(z[c - k] - 2.0F * z[c] + z[c + k]) * 0.5F, cap);
      v[c] = ok ? dz : 0.0F;
      w[c] = ok ? 1.0F : 0.0F;
    } else {
      v[c] = w[c] = 0.0F;
    }
    if (Intensity) {
      const float x = in[c];
      const bool ok = ground & (x >= 0.0F) & (x <= std::numeric_limits<float>::max());  // not NaN, Inf
      const bool near = ok & (d[c] < ref_range);
      I[c] = ok ? x : 0.0F;
      G[c] = ok ? 1.0F : 0.0F;
      NI[c] = near ? x : 0.0F;
      NN[c] = near ? 1.0F : 0.0F;
    }
  }
}

template <bool Intensity, bool Heights>
void cueRowOf(const CueRow& q, int cols, int k, float cap, float ref_range) {
  const int lo = std::min(k, cols), hi = std::max(cols - k, lo);
  const auto span = [&](auto rough, int c0, int c1) {
    cueSpan<Intensity, Heights, decltype(rough)::value>(c0, c1, k, cap, ref_range, q.lab, q.z, q.in, q.d, q.v, q.w, q.g,
                                                        q.gz, q.I, q.G, q.NI, q.NN);
  };
  span(std::false_type(), 0, lo);
  span(std::true_type(), lo, hi);
  span(std::false_type(), hi, cols);
}

void cueRow(const CueRow& q, int cols, int k, float cap, float ref_range) {
  const bool intensity = q.in != nullptr, heights = q.gz != nullptr;
  if (intensity && heights) {
    cueRowOf<true, true>(q, cols, k, cap, ref_range);
  } else if (intensity) {
    cueRowOf<true, false>(q, cols, k, cap, ref_range);
  } else if (heights) {
    cueRowOf<false, true>(q, cols, k, cap, ref_range);
  } else {
    cueRowOf<false, false>(q, cols, k, cap, ref_range);
  }
}

// out[j] = the sum of rows r0..r1 of the row-major `groups`-wide sums.
HFSD_SIMD_CLONES void verticalSums(int groups, int r0, int r1, const float* __restrict sums, float* __restrict out) {
  const std::size_t g = static_cast<std::size_t>(groups);
  for (int j = 0; j < groups; ++j) out[j] = sums[static_cast<std::size_t>(r0) * g + j];
  for (int rr = r0 + 1; rr <= r1; ++rr) {
    const float* row = sums + static_cast<std::size_t>(rr) * g;
    for (int j = 0; j < groups; ++j) out[j] += row[j];
  }
}

// One row's decisions from the 3-row sums, padded by kWindowGroups on each side (P*[j] is
// group j - kWindowGroups): terrain where the group has ground and
// roughness * relative intensity^Power > thr (inv_ref 0: no intensity). Power is a template
// argument so the loop over groups vectorises.
template <int Power>
inline __attribute__((always_inline)) void decideRowPow(int groups, float thr, float inv_ref,
                                                        const float* __restrict pv, const float* __restrict pw,
                                                        const float* __restrict pi, const float* __restrict pg,
                                                        const float* __restrict own_ground,
                                                        std::uint8_t* __restrict terrain) {
  for (int j = 0; j < groups; ++j) {
    float sv = 0.0F, sw = 0.0F, si = 0.0F, sg = 0.0F;
    for (int d = 0; d <= 2 * kWindowGroups; ++d) {
      sv += pv[j + d];
      sw += pw[j + d];
      si += pi[j + d];
      sg += pg[j + d];
    }
    const float rough = sw >= kMinSamples ? sv / std::max(sw, 1.0F) : 0.0F;
    const float rel = inv_ref > 0.0F && sg > 0.0F ? si / std::max(sg, 1.0F) * inv_ref : 1.0F;
    float f = 1.0F;
    for (int e = 0; e < Power; ++e) f *= rel;
    terrain[j] = (own_ground[j] > 0.0F) & (rough * f > thr) ? 1 : 0;
  }
}

HFSD_SIMD_CLONES void decideRow(int groups, float thr, float inv_ref, int power, const float* __restrict pv,
                                const float* __restrict pw, const float* __restrict pi, const float* __restrict pg,
                                const float* __restrict own_ground, std::uint8_t* __restrict terrain) {
  switch (power) {  // the parameter's range is 0..4
    case 0: decideRowPow<0>(groups, thr, inv_ref, pv, pw, pi, pg, own_ground, terrain); break;
    case 1: decideRowPow<1>(groups, thr, inv_ref, pv, pw, pi, pg, own_ground, terrain); break;
    case 2: decideRowPow<2>(groups, thr, inv_ref, pv, pw, pi, pg, own_ground, terrain); break;
    case 3: decideRowPow<3>(groups, thr, inv_ref, pv, pw, pi, pg, own_ground, terrain); break;
    default: decideRowPow<4>(groups, thr, inv_ref, pv, pw, pi, pg, own_ground, terrain); break;
  }
}

// out[j] = the window's (3-row sums, padded as in decideRow) ground height sum / ground
// pixels; NaN with fewer than nmin ground pixels.
HFSD_SIMD_CLONES void meanRow(int groups, float nmin, const float* __restrict pz, const float* __restrict pn,
                              float* __restrict out) {
  for (int j = 0; j < groups; ++j) {
    float sz = 0.0F, sn = 0.0F;
    for (int d = 0; d <= 2 * kWindowGroups; ++d) {
      sz += pz[j + d];
      sn += pn[j + d];
    }
    out[j] = sn >= nmin ? sz / sn : std::numeric_limits<float>::quiet_NaN();
  }
}

// out = the columns [begin, end) from the first to the last of the row's groups with a mean
// ground height (mz not NaN); begin >= end when none has one. Outside them no pixel is low or
// raised (both compare with the mean).
void meanColumns(int groups, int gc, int cols, const float* mz, int* out) {
  int g0 = 0, g1 = groups;
  while (g0 < groups && std::isnan(mz[g0])) ++g0;
  while (g1 > g0 && std::isnan(mz[g1 - 1])) --g1;
  out[0] = std::min(g0 * gc, cols);
  out[1] = std::min(g1 * gc, cols);
}

// flat = 1 on kObstacle pixels with |normal z| of at least nz_min more than step above the
// window's mean ground height mz (the top of a box, a pallet), 0 elsewhere.
HFSD_SIMD_CLONES void raisedFlat(int cols, float nz_min, float step, const std::uint8_t* __restrict lab,
                                 const float* __restrict z, const float* __restrict nz, const float* __restrict mz,
                                 std::uint8_t* __restrict flat) {
  for (int c = 0; c < cols; ++c) {
    const bool raised = z[c] - mz[c] > step;  // false for NaN
    flat[c] = (lab[c] == kObstacle) & (std::abs(nz[c]) >= nz_min) & raised ? 1 : 0;
  }
}

constexpr std::uint8_t kLenient = 200;           // a pixel about to become kTerrain from kObstacle
constexpr float kLenientSlope = 1.0F;            // dz / horizontal distance (45 degrees)
constexpr float kLenientMargin = 0.01F;          // m of height change allowed on top of the slope
constexpr float kLenientMinGround = 6.0F;        // ground pixels a window needs for its mean height
constexpr float kLenientRingRoughness = 0.001F;  // m: the ring's second difference at the pixel
constexpr float kLenientFlatStep = 0.08F;        // m: a flat obstacle this far above the ground is a box's top

// Whether the column rises from a pixel at z, d to one at zo, do (do > 0: a return) no more
// steeply than slope (the farther one may be higher by slope * the distance between them).
inline bool gentle(float z_near, float d_near, float z_far, float d_far, float slope, float margin) {
  return z_far - z_near <= slope * std::max(d_far - d_near, 0.0F) + margin;
}

// One row's rough ground: kObstacle pixels within h of the window's mean ground height mz
// (NaN: no mean), rough along the ring (second difference over k columns above rough_min: the
// side of a box or a wall's foot is a straight line there), not flat (normal z below nz_min, or none: a flat surface
// reached by a step, a pallet's top, is the column walk's to decide), whose column is gentle towards the nearer
// neighbour (zn, dn) and the two farther ones (zf, df; zf2, df2) where those are returns
// become kLenient. Returns how many.
struct LenientRow {
  float h, slope, margin, rough_min;
  const std::uint8_t* rim;  // 1 beside a raised flat obstacle (dilated, with the rows next to it)
  const float* mz;
  const float *z, *d, *zn, *dn, *zf, *df, *zf2, *df2;
  std::uint8_t* lab;
};

// Columns [c0, c1) of a row, their ring neighbours k columns away (Clamp: held inside the
// row, at its ends), on restrict-qualified locals so the loop vectorises. Returns how many
// became kLenient.
template <bool Clamp>
HFSD_SIMD_CLONES std::uint32_t lenientSpan(int c0, int c1, int k, int cols, float h, float slope, float margin,
                                           float rough_min, const std::uint8_t* __restrict rim,
                                           const float* __restrict mz, const float* __restrict z,
                                           const float* __restrict d, const float* __restrict zn,
                                           const float* __restrict dn, const float* __restrict zf,
                                           const float* __restrict df, const float* __restrict zf2,
                                           const float* __restrict df2, std::uint8_t* __restrict lab) {
  std::uint32_t count = 0;
  for (int c = c0; c < c1; ++c) {
    const int a = Clamp && c - k < 0 ? c : c - k, b = Clamp && c + k >= cols ? c : c + k;
    const float rough = std::abs(z[a] - 2.0F * z[c] + z[b]) * 0.5F;
    const bool ring_ok = (d[a] > 0.0F) & (d[b] > 0.0F) & (rough > rough_min);
    const bool near_ok = !(dn[c] > 0.0F) | gentle(zn[c], dn[c], z[c], d[c], slope, margin);
    const bool far_ok = !(df[c] > 0.0F) | gentle(z[c], d[c], zf[c], df[c], slope, margin);
    const bool far2_ok = !(df2[c] > 0.0F) | gentle(z[c], d[c], zf2[c], df2[c], slope, margin);
    const bool low = std::abs(z[c] - mz[c]) < h;  // false for NaN
    const bool t = (lab[c] == kObstacle) & low & (rim[c] == 0) & ring_ok & near_ok & far_ok & far2_ok;
    lab[c] = t ? kLenient : lab[c];
    count += t ? 1U : 0U;
  }
  return count;
}

// One row's rough ground: kObstacle pixels within h of the window's mean ground height mz
// (NaN: no mean), rough along the ring (second difference over k columns above rough_min, the
// neighbour clamped to the pixel at the row's ends: the side of a box or a wall's foot is a
// straight line there), not beside a raised flat obstacle (a pallet's top: its rim would pass
// the rest), whose column is gentle towards the nearer neighbour (zn, dn) and the two farther
// ones (zf, df; zf2, df2) where those are returns become kLenient. Columns [c0, c1) of the
// row, in runs of blocks of kLenientBlock columns holding a kObstacle pixel (no other pixel can
// change); returns how many.
constexpr int kLenientBlock = 32;

// Whether bytes [0, n) hold `value`: eight a word, then one by one.
inline bool hasByte(const std::uint8_t* p, int n, std::uint8_t value) {
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    std::uint64_t w;
    std::memcpy(&w, p + i, sizeof w);
    const std::uint64_t x = w ^ (0x0101010101010101ULL * value);  // a zero byte where w holds value
    if (((x - 0x0101010101010101ULL) & ~x & 0x8080808080808080ULL) != 0) return true;
  }
  for (; i < n; ++i) {
    if (p[i] == value) return true;
  }
  return false;
}

std::size_t lenientRow(const LenientRow& q, int cols, int k, int c0, int c1) {
  const int lo = std::min(k, cols), hi = std::max(cols - k, lo);
  const auto span = [&](auto clamp, int a, int b) {
    return lenientSpan<decltype(clamp)::value>(a, b, k, cols, q.h, q.slope, q.margin, q.rough_min, q.rim, q.mz, q.z,
                                               q.d, q.zn, q.dn, q.zf, q.df, q.zf2, q.df2, q.lab);
  };
  const auto spans = [&](int a, int b) {  // columns [a, b), the ends' neighbours clamped
    return span(std::true_type(), a, std::min(lo, b)) + span(std::false_type(), std::max(lo, a), std::min(hi, b)) +
           span(std::true_type(), std::max(hi, a), b);
  };
  std::size_t count = 0;
  int run = -1;  // the first column of the current run of blocks with an obstacle, -1: none
  for (int b0 = c0; b0 < c1; b0 += kLenientBlock) {
    if (hasByte(q.lab + b0, std::min(kLenientBlock, c1 - b0), kObstacle)) {
      run = run < 0 ? b0 : run;
    } else if (run >= 0) {
      count += spans(run, b0);
      run = -1;
    }
  }
  return run >= 0 ? count + spans(run, c1) : count;
}

// Labels [0, n): kLenient becomes kTerrain (on restrict-qualified locals, so the loop vectorises).
HFSD_SIMD_CLONES void lenientToTerrain(std::size_t n, std::uint8_t* __restrict lab) {
  for (std::size_t q = 0; q < n; ++q) lab[q] = lab[q] == kLenient ? static_cast<std::uint8_t>(kTerrain) : lab[q];
}

// rim[c] = 1 where flat (the row, padded by 2 zeros each side) holds a 1 within 2 columns, or
// the rows next to it (flat_n, flat_f, also padded) at c.
HFSD_SIMD_CLONES void rimRow(int cols, const std::uint8_t* __restrict flat, const std::uint8_t* __restrict flat_n,
                             const std::uint8_t* __restrict flat_f, std::uint8_t* __restrict rim) {
  for (int c = 0; c < cols; ++c) {
    rim[c] = flat[c] | flat[c + 1] | flat[c + 2] | flat[c + 3] | flat[c + 4] | flat_n[c + 2] | flat_f[c + 2];
  }
}

// out[c] = in[c / gc]: a row of group values per column (GC > 0: gc as a constant), group by
// group (each value copied to its gc columns: the full groups vectorise, where a loop over the
// columns with c / gc as an index does not), then the last, partial group.
template <int GC>
HFSD_SIMD_CLONES void expandFixed(int cols, int gc, const float* __restrict in, float* __restrict out) {
  const int width = GC > 0 ? GC : gc;
  const int full = cols / width;
  for (int j = 0; j < full; ++j) {
    for (int e = 0; e < width; ++e) out[j * width + e] = in[j];
  }
  for (int c = full * width; c < cols; ++c) out[c] = in[full];
}

void expandGroups(int cols, int gc, const float* in, float* out) {
  switch (gc) {
    case 4: expandFixed<4>(cols, gc, in, out); break;
    case 2: expandFixed<2>(cols, gc, in, out); break;
    case 1: expandFixed<1>(cols, gc, in, out); break;
    default: expandFixed<0>(cols, gc, in, out); break;
  }
}

// Points labelled kGround on a kTerrain pixel become kTerrain; returns how many.
HFSD_SIMD_CLONES std::size_t terrainPoints(std::size_t n, const std::int32_t* __restrict pix,
                                           const std::uint8_t* __restrict lab, std::uint8_t* __restrict out) {
  std::uint32_t count = 0;  // n < 2^31 (a validated cloud)
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t p = pix[i];
    const bool t = (out[i] == kGround) & (lab[p < 0 ? 0 : p] == kTerrain);  // kGround implies p >= 0
    out[i] = t ? static_cast<std::uint8_t>(kTerrain) : out[i];
    count += t ? 1U : 0U;
  }
  return count;
}

// out[j] = the sum of x over group j's columns [j * gc, min(j * gc + gc, cols)), added in
// column order. GC > 0: the group width as a constant (the full groups vectorise), 0: any.
template <int GC>
HFSD_SIMD_CLONES void groupSum(int cols, int gc, const float* __restrict x, float* __restrict out) {
  const int width = GC > 0 ? GC : gc;
  const int full = cols / width, groups = (cols + width - 1) / width;
  for (int j = 0; j < full; ++j) {
    const float* a = x + static_cast<std::ptrdiff_t>(j) * width;
    float t = a[0];
    for (int e = 1; e < width; ++e) t += a[e];
    out[j] = t;
  }
  if (full < groups) {
    float t = 0.0F;
    for (int c = full * width; c < cols; ++c) t += x[c];
    out[full] = t;
  }
}

// Per group of `gc` columns: the sums of each of the `n` rows xs[k] into outs[k].
void groupSums(int cols, int gc, std::initializer_list<std::pair<const float*, float*>> arrays) {
  for (const auto& a : arrays) {
    switch (gc) {  // the widths of 2048-, 1024- and 512-column images
      case 4: groupSum<4>(cols, gc, a.first, a.second); break;
      case 2: groupSum<2>(cols, gc, a.first, a.second); break;
      case 1: groupSum<1>(cols, gc, a.first, a.second); break;
      default: groupSum<0>(cols, gc, a.first, a.second); break;
    }
  }
}

// A float32 field read as floats where the cloud's layout allows (aligned offset and
// strides): pixel c of a row is f[base + c * stride] (organized) or f[idx[c] * stride]
// (projected, one row of points).
using AliasFloat = float __attribute__((may_alias));

// Row intensities read from the cloud (cueRow's from a plane): where the pixel is kGround and
// its value usable (finite, >= 0), I = the value and G = 1, else 0; NI / NN the same
// restricted to distance < ref_range (the reference's samples). The value of pixel c is
// f[c * stride].
template <typename T>
HFSD_SIMD_CLONES void intensityRow(int cols, const std::uint8_t* __restrict lab, const T* __restrict f,
                                   std::size_t stride, const float* __restrict d, float ref_range, float* __restrict I,
                                   float* __restrict G, float* __restrict NI, float* __restrict NN) {
  for (int c = 0; c < cols; ++c) {
    const float v = f[static_cast<std::size_t>(c) * stride];
    const bool ok = (lab[c] == kGround) & (v >= 0.0F) & (v <= std::numeric_limits<float>::max());  // not NaN, Inf
    const bool near = ok & (d[c] < ref_range);
    I[c] = ok ? v : 0.0F;
    G[c] = ok ? 1.0F : 0.0F;
    NI[c] = near ? v : 0.0F;
    NN[c] = near ? 1.0F : 0.0F;
  }
}

// acc[k] += the sum of x[i] over i = k mod kLanes (lanes of doubles, so the loop vectorises
// and the sum does not depend on how the row is split).
constexpr int kLanes = 16;
HFSD_SIMD_CLONES void accumulateLanes(int n, const float* __restrict x, double* __restrict acc) {
  int i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (int k = 0; k < kLanes; ++k) acc[k] += static_cast<double>(x[i + k]);
  }
  for (int k = 0; i < n; ++i, ++k) acc[k] += static_cast<double>(x[i]);
}

// Pixel (r, c)'s point, for an image that is not projected.
const std::uint8_t* organizedPoint(const CloudView& cloud, bool transposed, int r, int c) {
  return transposed ? cloud.point(static_cast<std::uint32_t>(c), static_cast<std::uint32_t>(r))
                    : cloud.point(static_cast<std::uint32_t>(r), static_cast<std::uint32_t>(c));
}

}  // namespace

// classifySurface's state and stages: the cues per row, the decisions per group, rough
// ground kept as terrain, the labels.
struct FreeSpaceDetector::SurfacePass {
  SurfacePass(FreeSpaceDetector& d, const CloudView& c, const Eigen::Isometry3f& t);
  void cues();
  void decide();
  void keepRoughGround();
  void label();

  Result& res;
  const Params& params_;
  const CloudView& cloud;
  const Eigen::Isometry3f& sensor_to_target;
  const cv::Mat& dist_;
  // the workspace's buffers of this stage, by their names
  std::vector<float>&sg_rough_, &sg_nrough_, &sg_int_, &sg_nint_, &sg_ground_, &s_row_v_, &s_row_w_, &s_row_i_,
      &s_row_g_, &s_row_gr_, &s_row_ni_, &s_row_nn_, &sg_gz_, &sg_mz_, &s_row_gz_;
  std::vector<std::uint8_t>&sg_terrain_, &s_flat_mask_, &s_row_has_ground_;
  std::vector<int>& s_mean_cols_;
  // the image and the parameters
  int rows, cols, gc, k, groups;
  std::size_t n_cells, nc;
  float thr, cap, ref_range, nz_min;
  bool use_intensity, projected, transposed, single_row, lenient, by_pixel;
  const std::int32_t* pixel_point;
  const detail::SharedPoint* shared_points;  // projected: the first res.image.n_shared
  float *V, *W, *I, *G, *GR, *NI, *NN, *GZ;  // one row's buffers
  std::uint8_t* out;                         // the point labels
  std::size_t n;
  // from the cues: the intensity relative to the reference, its power
  bool relative = false;
  float inv_ref = 0.0F;
  int power = 0;
  std::size_t n_lenient = 0;  // obstacle points kept as terrain
};

FreeSpaceDetector::SurfacePass::SurfacePass(FreeSpaceDetector& d, const CloudView& c, const Eigen::Isometry3f& t)
    : res(d.result_),
      params_(d.params_),
      cloud(c),
      sensor_to_target(t),
      dist_(d.ws_->dist_),
      sg_rough_(d.ws_->sg_rough_),
      sg_nrough_(d.ws_->sg_nrough_),
      sg_int_(d.ws_->sg_int_),
      sg_nint_(d.ws_->sg_nint_),
      sg_ground_(d.ws_->sg_ground_),
      s_row_v_(d.ws_->s_row_v_),
      s_row_w_(d.ws_->s_row_w_),
      s_row_i_(d.ws_->s_row_i_),
      s_row_g_(d.ws_->s_row_g_),
      s_row_gr_(d.ws_->s_row_gr_),
      s_row_ni_(d.ws_->s_row_ni_),
      s_row_nn_(d.ws_->s_row_nn_),
      sg_gz_(d.ws_->sg_gz_),
      sg_mz_(d.ws_->sg_mz_),
      s_row_gz_(d.ws_->s_row_gz_),
      sg_terrain_(d.ws_->sg_terrain_),
      s_flat_mask_(d.ws_->s_flat_mask_),
      s_row_has_ground_(d.ws_->s_row_has_ground_),
      s_mean_cols_(d.ws_->s_mean_cols_) {
  rows = res.image.rows();
  cols = res.image.cols();
  gc = groupCols(cols);
  k = std::max(1, gc / 2);
  groups = (cols + gc - 1) / gc;
  n_cells = static_cast<std::size_t>(rows) * static_cast<std::size_t>(groups);
  nc = static_cast<std::size_t>(cols);
  thr = params_.terrain_roughness;
  cap = kRoughCap * thr;
  ref_range = params_.terrain_reference_range;
  nz_min = params_.normal_z_min;
  use_intensity = cloud.intensity.present && params_.terrain_intensity_power > 0;
  projected = res.image.projected;
  transposed = !projected && !res.image.identity;
  single_row = cloud.height == 1;
  lenient = params_.terrain_rough_height > 0.0F;
  by_pixel = projected || res.image.identity;
  pixel_point = projected ? res.image.pixel_point.ptr<std::int32_t>() : nullptr;
  shared_points = d.ws_->shared_.data();
  // Every cell is written below (group sums, then decisions): no clearing.
  for (std::vector<float>* s : {&sg_rough_, &sg_nrough_, &sg_int_, &sg_nint_, &sg_ground_}) s->resize(n_cells);
  sg_terrain_.resize(n_cells);
  s_row_has_ground_.resize(static_cast<std::size_t>(rows));
  for (std::vector<float>* s :
       {&s_row_v_, &s_row_w_, &s_row_i_, &s_row_g_, &s_row_gr_, &s_row_ni_, &s_row_nn_, &s_row_gz_}) {
    s->resize(nc);
  }
  V = s_row_v_.data();
  W = s_row_w_.data();
  I = s_row_i_.data();
  G = s_row_g_.data();
  GR = s_row_gr_.data();
  NI = s_row_ni_.data();
  NN = s_row_nn_.data();
  GZ = s_row_gz_.data();
  if (lenient) {
    for (std::vector<float>* s : {&sg_gz_, &sg_mz_}) s->resize(n_cells);
    s_mean_cols_.resize(2 * static_cast<std::size_t>(rows));
  }
  out = res.point_labels.data();
  n = res.point_labels.size();
}

// Stage 1: the cues of each row, summed per group, and the reference intensity.
void FreeSpaceDetector::SurfacePass::cues() {
  // Where the intensities are: a projected or organized (not transposed) image has them in its
  // intensity plane (buildRangeImage, wantsIntensity: taken with the points' x, y, z, each
  // point read once); a transposed one's float32 field at aligned offsets is read as floats
  // (the loops vectorise); any other layout point by point.
  const FieldLayout& fi = cloud.intensity;
  const bool plane = use_intensity && !res.image.intensity.empty() && res.image.intensity.rows == rows &&
                     res.image.intensity.cols == cols;
  const bool as_floats = use_intensity && !projected && fi.type == FieldType::Float32 &&
                         reinterpret_cast<std::uintptr_t>(cloud.data + fi.offset) % alignof(float) == 0 &&
                         cloud.point_step % sizeof(float) == 0 && cloud.row_step % sizeof(float) == 0;
  const AliasFloat* const F = as_floats ? reinterpret_cast<const AliasFloat*>(cloud.data + fi.offset) : nullptr;
  const std::size_t point_floats = cloud.point_step / sizeof(float), row_floats = cloud.row_step / sizeof(float);

  // 1. Per row: roughness samples, ground intensity, summed per group; the reference.
  double ref_lanes[kLanes] = {}, near_lanes[kLanes] = {};
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    const std::size_t at = static_cast<std::size_t>(r) * static_cast<std::size_t>(groups);
    // A row without ground (the sky, the upper rows of a wide sensor): every cue 0.
    const bool has_ground = anyGround(cols, lab);
    s_row_has_ground_[static_cast<std::size_t>(r)] = has_ground ? 1 : 0;
    if (!has_ground) {
      for (std::vector<float>* s : {&sg_rough_, &sg_nrough_, &sg_nint_, &sg_int_, &sg_ground_, &sg_gz_}) {
        if (s != &sg_gz_ || lenient) std::fill_n(s->data() + at, groups, 0.0F);
      }
      continue;
    }
    const float* d = dist_.ptr<float>(r);
    // the roughness samples, the ground pixels, the ground's heights (for the rough ground
    // below) and, from the intensity plane, the intensity samples: one pass over the row
    const CueRow q{lab,
                   res.z_target.ptr<float>(r),
                   plane ? res.image.intensity.ptr<float>(r) : nullptr,
                   d,
                   V,
                   W,
                   GR,
                   lenient ? GZ : nullptr,
                   I,
                   G,
                   NI,
                   NN};
    cueRow(q, cols, k, cap, ref_range);
    if (use_intensity && !plane) {  // the intensities from the cloud
      if (as_floats) {
        // organized: pixel (r, c) is point (r, c), or (c, r) when transposed
        const AliasFloat* row =
            transposed ? F + static_cast<std::size_t>(r) * point_floats : F + static_cast<std::size_t>(r) * row_floats;
        intensityRow<AliasFloat>(cols, lab, row, transposed ? row_floats : point_floats, d, ref_range, I, G, NI, NN);
      } else {
        for (int c = 0; c < cols; ++c) {
          float v = 0.0F;
          if (lab[c] == kGround) {
            const std::uint8_t* pt;
            if (projected) {
              const std::size_t idx = static_cast<std::size_t>(pixel_point[static_cast<std::size_t>(r) * nc + c]);
              pt = single_row ? cloud.data + idx * cloud.point_step
                              : cloud.point(static_cast<std::uint32_t>(idx / cloud.width),
                                            static_cast<std::uint32_t>(idx % cloud.width));
            } else {
              pt = organizedPoint(cloud, transposed, r, c);
            }
            v = readField(pt, fi);
          }
          const bool ok = lab[c] == kGround && std::isfinite(v) && v >= 0.0F;
          const bool near = ok && d[c] < ref_range;
          I[c] = ok ? v : 0.0F;
          G[c] = ok ? 1.0F : 0.0F;
          NI[c] = near ? v : 0.0F;
          NN[c] = near ? 1.0F : 0.0F;
        }
      }
    }
    if (use_intensity) {
      accumulateLanes(cols, NI, ref_lanes);
      accumulateLanes(cols, NN, near_lanes);
      groupSums(cols, gc, {{G, sg_nint_.data() + at}, {I, sg_int_.data() + at}});
    }  // else no intensity: decide() reads neither sum
    if (lenient) groupSums(cols, gc, {{GZ, sg_gz_.data() + at}});
    groupSums(cols, gc, {{V, sg_rough_.data() + at}, {W, sg_nrough_.data() + at}, {GR, sg_ground_.data() + at}});
  }
  double ref_sum = 0.0, near_sum = 0.0;
  for (int e = 0; e < kLanes; ++e) {
    ref_sum += ref_lanes[e];
    near_sum += near_lanes[e];
  }
  const std::size_t ref_n = static_cast<std::size_t>(near_sum);
  relative = use_intensity && ref_n > 0 && ref_sum > 0.0;
  const float ref = relative ? static_cast<float>(ref_sum / static_cast<double>(ref_n)) : 0.0F;
  res.reference_intensity = ref;
  inv_ref = relative ? 1.0F / ref : 0.0F;
  power = relative ? params_.terrain_intensity_power : 0;
}

// Stage 2: the decisions per group; the window's mean ground height, the raised flat obstacles.
void FreeSpaceDetector::SurfacePass::decide() {
  // 2. Per group: the window's cues (3 rows, then 5 groups, wrapping across the seam when the
  // row is wide enough) and the decision.
  const bool wraps = groups >= 2 * kWindowGroups + 1;
  const std::size_t padded = static_cast<std::size_t>(groups + 2 * kWindowGroups);
  for (std::vector<float>* v : {&s_row_v_, &s_row_w_, &s_row_i_, &s_row_g_}) {
    if (v->size() < padded) v->resize(padded);
  }
  float* const PV = s_row_v_.data();
  float* const PW = s_row_w_.data();
  float* const PI = s_row_i_.data();
  float* const PG = s_row_g_.data();
  const auto margins = [&](std::initializer_list<float*> arrays) {
    for (float* P : arrays) {
      for (int e = 0; e < kWindowGroups; ++e) {  // the margins: the other end of the row, or nothing
        P[e] = wraps ? P[groups + e] : 0.0F;
        P[kWindowGroups + groups + e] = wraps ? P[kWindowGroups + e] : 0.0F;
      }
    }
  };
  for (int r = 0; r < rows; ++r) {
    const int r0 = std::max(r - kWindowRows, 0), r1 = std::min(r + kWindowRows, rows - 1);
    const std::size_t own = static_cast<std::size_t>(r) * groups;
    bool window_ground = false;  // a ground pixel in rows r0..r1
    for (int rr = r0; rr <= r1; ++rr) window_ground |= s_row_has_ground_[static_cast<std::size_t>(rr)] != 0;
    if (s_row_has_ground_[static_cast<std::size_t>(r)] != 0) {
      verticalSums(groups, r0, r1, sg_rough_.data(), PV + kWindowGroups);
      verticalSums(groups, r0, r1, sg_nrough_.data(), PW + kWindowGroups);
      if (relative) {  // else decideRow reads neither
        verticalSums(groups, r0, r1, sg_int_.data(), PI + kWindowGroups);
        verticalSums(groups, r0, r1, sg_nint_.data(), PG + kWindowGroups);
      }
      margins({PV, PW, PI, PG});
      decideRow(groups, thr, relative ? inv_ref : 0.0F, power, PV, PW, PI, PG, sg_ground_.data() + own,
                sg_terrain_.data() + own);
    } else {
      std::memset(sg_terrain_.data() + own, 0, static_cast<std::size_t>(groups));  // no ground pixel: no terrain
    }
    if (!lenient) continue;
    if (!window_ground) {  // no mean ground height
      std::fill_n(sg_mz_.data() + own, groups, std::numeric_limits<float>::quiet_NaN());
      s_mean_cols_[2 * static_cast<std::size_t>(r)] = s_mean_cols_[2 * static_cast<std::size_t>(r) + 1] = cols;
      continue;
    }
    // the window's mean ground height
    verticalSums(groups, r0, r1, sg_gz_.data(), PV + kWindowGroups);
    verticalSums(groups, r0, r1, sg_ground_.data(), PW + kWindowGroups);
    margins({PV, PW});
    meanRow(groups, kLenientMinGround, PV, PW, sg_mz_.data() + own);
    meanColumns(groups, gc, cols, sg_mz_.data() + own, s_mean_cols_.data() + 2 * static_cast<std::size_t>(r));
  }
  if (lenient) {
    // Flat obstacles raised above the window's ground (the top of a box, a pallet): their
    // neighbours keep their obstacles.
    // rows of cols + 4 (2 zeros each side, so the rim's window needs no clamping)
    const std::size_t stride = nc + 4;
    s_flat_mask_.resize(static_cast<std::size_t>(rows) * stride + nc);  // + a row for the rim
    for (int r = 0; r < rows; ++r) {
      const std::size_t own = static_cast<std::size_t>(r) * static_cast<std::size_t>(groups);
      std::uint8_t* f = s_flat_mask_.data() + static_cast<std::size_t>(r) * stride;
      // outside the columns with a mean ground height nothing is raised above it
      const int c0 = s_mean_cols_[2 * static_cast<std::size_t>(r)],
                c1 = s_mean_cols_[2 * static_cast<std::size_t>(r) + 1];
      std::memset(f, 0, stride);
      if (c0 >= c1) continue;
      expandGroups(cols, gc, sg_mz_.data() + own, GZ);
      raisedFlat(c1 - c0, nz_min, kLenientFlatStep, res.labels.ptr<std::uint8_t>(r) + c0,
                 res.z_target.ptr<float>(r) + c0, res.normal_z.ptr<float>(r) + c0, GZ + c0, f + 2 + c0);
    }
  }
}

// Stage 2b: low, rough obstacle pixels back to the ground, as terrain.
void FreeSpaceDetector::SurfacePass::keepRoughGround() {
  // 2b. Rough ground kept as ground: an obstacle pixel within terrain_rough_height of its window's
  // mean ground height, rough along its ring, not flat, on a surface no steeper than
  // kLenientSlope towards its nearer neighbour and its two farther ones in the column (a wall,
  // a trunk or a car's side rises steeply from its foot) becomes terrain (lenientRow), and its
  // own point with it (projected: the pixel's; organized: the point itself); a point sharing
  // the pixel where its own height is within terrain_rough_height too.
  if (lenient) {
    std::fill(NI, NI + cols, -1.0F);  // a row of no returns beyond the image's edge
    std::fill(NN, NN + cols, 0.0F);
    for (int r = 0; r < rows; ++r) {
      const auto zrow = [&](int rr) { return rr >= 0 && rr < rows ? res.z_target.ptr<float>(rr) : NN; };
      const auto drow = [&](int rr) { return rr >= 0 && rr < rows ? dist_.ptr<float>(rr) : NI; };
      const std::size_t stride = nc + 4;
      const auto frow = [&](int rr) {
        return s_flat_mask_.data() + static_cast<std::size_t>(std::min(std::max(rr, 0), rows - 1)) * stride;
      };
      std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
      const std::size_t own = static_cast<std::size_t>(r) * static_cast<std::size_t>(groups);
      // only the columns with a mean ground height can hold a low pixel
      const int c0 = s_mean_cols_[2 * static_cast<std::size_t>(r)],
                c1 = s_mean_cols_[2 * static_cast<std::size_t>(r) + 1];
      if (c0 >= c1) continue;
      // the window's mean ground height per column; the rim of the raised flat obstacles
      expandGroups(cols, gc, sg_mz_.data() + own, GZ);
      std::uint8_t* rim = s_flat_mask_.data() + static_cast<std::size_t>(rows) * stride;
      rimRow(c1 - c0, frow(r) + c0, frow(r + 1) + c0, frow(r - 1) + c0, rim + c0);
      const LenientRow q{params_.terrain_rough_height,
                         kLenientSlope,
                         kLenientMargin,
                         kLenientRingRoughness,
                         rim,
                         GZ,
                         zrow(r),
                         drow(r),
                         zrow(r + 1),
                         drow(r + 1),
                         zrow(r - 1),
                         drow(r - 1),
                         zrow(r - 2),
                         drow(r - 2),
                         lab};
      const std::size_t changed = lenientRow(q, cols, k, c0, c1);
      if (changed == 0 || !by_pixel) continue;
      const std::size_t row0 = static_cast<std::size_t>(r) * nc;
      for (int c = 0; c < cols; ++c) {
        if (c + 8 <= cols) {  // eight labels a word: most hold no kLenient
          std::uint64_t w;
          std::memcpy(&w, lab + c, sizeof w);
          const std::uint64_t x = w ^ (0x0101010101010101ULL * kLenient);
          if (((x - 0x0101010101010101ULL) & ~x & 0x8080808080808080ULL) == 0) {
            c += 7;
            continue;
          }
        }
        if (lab[c] != kLenient) continue;
        const std::size_t i = projected ? static_cast<std::size_t>(pixel_point[row0 + c]) : row0 + c;
        if (out[i] == kObstacle) {
          out[i] = kTerrain;
          ++n_lenient;
        }
      }
    }
    const std::int32_t* P = res.image.point_pixel.data();
    std::uint8_t* all = res.labels.ptr<std::uint8_t>();
    if (projected) {
      // The points sharing such a pixel: terrain where their own height is as low.
      const Eigen::Matrix<float, 1, 4> zr = sensor_to_target.matrix().row(2);
      const detail::SharedPoint* shared = shared_points;
      for (std::size_t s = 0; s < res.image.n_shared; ++s) {
        const detail::SharedPoint& sp = shared[s];
        const std::size_t i = static_cast<std::size_t>(sp.index);
        const std::int32_t p = P[i];
        if (out[i] != kObstacle || all[p] != kLenient) continue;
        const float zt = zr(0) * sp.x + zr(1) * sp.y + zr(2) * sp.z + zr(3);
        const float mz = sg_mz_[static_cast<std::size_t>(p / cols) * static_cast<std::size_t>(groups) +
                                static_cast<std::size_t>((p % cols) / gc)];
        if (std::abs(zt - mz) < params_.terrain_rough_height) {
          out[i] = kTerrain;
          ++n_lenient;
        }
      }
    } else if (!by_pixel) {  // organized and transposed: the points through their pixels
      for (std::size_t i = 0; i < n; ++i) {
        if (out[i] == kObstacle && P[i] >= 0 && all[P[i]] == kLenient) {
          out[i] = kTerrain;
          ++n_lenient;
        }
      }
    }
    for (int r = 0; r < rows; ++r) {  // kLenient pixels are in the columns with a mean ground height
      const int c0 = s_mean_cols_[2 * static_cast<std::size_t>(r)],
                c1 = s_mean_cols_[2 * static_cast<std::size_t>(r) + 1];
      if (c0 < c1) lenientToTerrain(static_cast<std::size_t>(c1 - c0), res.labels.ptr<std::uint8_t>(r) + c0);
    }
    res.n_ground += n_lenient;
    res.n_obstacle -= n_lenient;
  }
}

// Stage 3: the pixels' and the points' labels.
void FreeSpaceDetector::SurfacePass::label() {
  // 3. Labels: the pixels, and with them the points labelled kGround on a terrain pixel. A
  // projected pixel's own point took its label; the points sharing it are visited after.
  std::size_t n_terrain = 0;
  // the members the loops read, as locals: the label stores could alias them
  std::uint8_t* const o = out;
  const std::int32_t* const pp = pixel_point;
  const bool bp = by_pixel, proj = projected;
  const int width = cols, g_cols = gc;
  for (int r = 0; r < rows; ++r) {
    if (s_row_has_ground_[static_cast<std::size_t>(r)] == 0) continue;  // no terrain group
    std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    const std::uint8_t* t = sg_terrain_.data() + static_cast<std::size_t>(r) * groups;
    const std::size_t row0 = static_cast<std::size_t>(r) * nc;
    // Eight groups' flags (bytes 0 / 1) a word: most words hold no terrain group.
    for (int j0 = 0; j0 < groups; j0 += 8) {
      std::uint64_t w = 0;
      std::memcpy(&w, t + j0, static_cast<std::size_t>(std::min(8, groups - j0)));
      while (w != 0) {
        const int byte = __builtin_ctzll(w) >> 3;
        w &= ~(std::uint64_t{0xFF} << (8 * byte));
        const int j = j0 + byte;
        for (int c = j * g_cols; c < std::min(j * g_cols + g_cols, width); ++c) {
          if (lab[c] != kGround) continue;
          lab[c] = kTerrain;
          if (!bp) continue;
          // The pixel's own point took its label (kGround); the points sharing it come below.
          const std::size_t i = proj ? static_cast<std::size_t>(pp[row0 + c]) : row0 + c;
          n_terrain += o[i] == kGround ? 1 : 0;
          o[i] = kTerrain;
        }
      }
    }
  }
  if (projected) {
    const std::uint8_t* all = res.labels.ptr<std::uint8_t>();
    const std::int32_t* P = res.image.point_pixel.data();
    const detail::SharedPoint* shared = shared_points;
    const std::size_t n_shared = res.image.n_shared;
    std::size_t count = 0;
    for (std::size_t s = 0; s < n_shared; ++s) {  // branch-free: the outcome is a coin toss
      const std::size_t i = static_cast<std::size_t>(shared[s].index);
      const bool to_terrain = (o[i] == kGround) & (all[P[i]] == kTerrain);
      o[i] = to_terrain ? static_cast<std::uint8_t>(kTerrain) : o[i];
      count += to_terrain ? 1 : 0;
    }
    n_terrain += count;
  } else if (!by_pixel) {
    n_terrain = terrainPoints(n, res.image.point_pixel.data(), res.labels.ptr<std::uint8_t>(), out);
  }
  res.n_terrain = n_terrain + n_lenient;
}

void FreeSpaceDetector::classifySurface(const CloudView& cloud, const Eigen::Isometry3f& sensor_to_target) {
  result_.n_terrain = 0;
  result_.reference_intensity = 0.0F;
  if (!params_.terrain_class || result_.image.rows() == 0 || result_.image.cols() == 0) return;
  SurfacePass pass(*this, cloud, sensor_to_target);
  pass.cues();
  pass.decide();
  pass.keepRoughGround();
  pass.label();
}

}  // namespace hfsd
