// The ground's surface class (method local, the last stage): ground pixels become kTerrain
// where the ground is rough or brighter than the surface under the vehicle (Params, "the
// ground's surface"). Runs on the final labels and changes nothing but kGround -> kTerrain,
// so the ground / obstacle split is the same with or without it.
#include "hfsd/free_space_detector.hpp"
#include "detector_workspace.hpp"
#include "simd.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace hfsd {

namespace {

constexpr int kWindowRows = 1;    // rows either side of a group's row
constexpr int kWindowGroups = 2;  // groups either side
constexpr float kRoughCap = 5.0F;  // one sample counts at most this many terrain_roughness
constexpr float kMinSamples = 3.0F;  // roughness samples a window needs; fewer: no roughness

// Columns per group: about 0.7 degrees of azimuth (4 of a 2048-column image).
int groupCols(int cols) { return std::max(1, cols / 512); }

// One row's roughness samples: v = min(|z(c-k) - 2 z(c) + z(c+k)| / 2, cap) and w = 1 where
// the pixel and both ring neighbours are kGround, else 0 (columns [k, cols - k)); g = 1 on
// every kGround pixel.
HFSD_SIMD_CLONES void roughnessRow(int cols, int k, float cap, const std::uint8_t* __restrict lab,
                                   const float* __restrict z, float* __restrict v, float* __restrict w,
                                   float* __restrict g) {
  for (int c = 0; c < cols; ++c) g[c] = lab[c] == kGround ? 1.0F : 0.0F;
  for (int c = 0; c < std::min(k, cols); ++c) v[c] = w[c] = 0.0F;
  for (int c = std::max(cols - k, k); c < cols; ++c) v[c] = w[c] = 0.0F;
  for (int c = k; c < cols - k; ++c) {
    const bool ok = (lab[c - k] == kGround) & (lab[c] == kGround) & (lab[c + k] == kGround);
    const float d = std::min(std::abs(z[c - k] - 2.0F * z[c] + z[c + k]) * 0.5F, cap);
    v[c] = ok ? d : 0.0F;
    w[c] = ok ? 1.0F : 0.0F;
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
// roughness * relative intensity^power > thr (inv_ref 0: no intensity).
HFSD_SIMD_CLONES void decideRow(int groups, float thr, float inv_ref, int power, const float* __restrict pv,
                                const float* __restrict pw, const float* __restrict pi, const float* __restrict pg,
                                const float* __restrict own_int, const float* __restrict own_ground,
                                std::uint8_t* __restrict terrain) {
  (void)own_int;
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
    for (int e = 0; e < power; ++e) f *= rel;
    terrain[j] = (own_ground[j] > 0.0F) & (rough * f > thr) ? 1 : 0;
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

// Per group of `gc` columns: the sums of v, w, g, i and the kGround pixels.
HFSD_SIMD_CLONES void groupSums(int cols, int gc, const std::uint8_t* __restrict lab, const float* __restrict v,
                                const float* __restrict w, const float* __restrict g, const float* __restrict in,
                                float* __restrict sv, float* __restrict sw, float* __restrict sg,
                                float* __restrict si, float* __restrict sn) {
  const int groups = (cols + gc - 1) / gc;
  for (int j = 0; j < groups; ++j) {
    const int a = j * gc, b = std::min(a + gc, cols);
    float x0 = 0.0F, x1 = 0.0F, x2 = 0.0F, x3 = 0.0F, x4 = 0.0F;
    for (int c = a; c < b; ++c) {
      x0 += v[c];
      x1 += w[c];
      x2 += g[c];
      x3 += in[c];
      x4 += lab[c] == kGround ? 1.0F : 0.0F;
    }
    sv[j] = x0;
    sw[j] = x1;
    sg[j] = x2;
    si[j] = x3;
    sn[j] = x4;
  }
}

// Pixel (r, c)'s point, for an image that is not projected.
const std::uint8_t* organizedPoint(const CloudView& cloud, bool transposed, int r, int c) {
  return transposed ? cloud.point(static_cast<std::uint32_t>(c), static_cast<std::uint32_t>(r))
                    : cloud.point(static_cast<std::uint32_t>(r), static_cast<std::uint32_t>(c));
}

}  // namespace

void FreeSpaceDetector::classifySurface(const CloudView& cloud) {
  // The workspace's buffers of this stage, by their names.
  auto &sg_rough_ = ws_->sg_rough_, &sg_nrough_ = ws_->sg_nrough_, &sg_int_ = ws_->sg_int_, &sg_nint_ = ws_->sg_nint_;
  auto &sg_ground_ = ws_->sg_ground_, &s_row_v_ = ws_->s_row_v_, &s_row_w_ = ws_->s_row_w_, &s_row_i_ = ws_->s_row_i_;
  auto &s_row_g_ = ws_->s_row_g_;
  auto& sg_terrain_ = ws_->sg_terrain_;
  const cv::Mat& dist_ = ws_->dist_;
  Result& res = result_;
  res.n_terrain = 0;
  res.reference_intensity = 0.0F;
  const int rows = res.image.rows(), cols = res.image.cols();
  if (!params_.terrain_class || rows == 0 || cols == 0) return;
  const int gc = groupCols(cols), k = std::max(1, gc / 2);
  const int groups = (cols + gc - 1) / gc;
  const std::size_t n_cells = static_cast<std::size_t>(rows) * static_cast<std::size_t>(groups);
  const float thr = params_.terrain_roughness, cap = kRoughCap * thr;
  const bool use_intensity = cloud.intensity.present && params_.terrain_intensity_power > 0;
  const float ref_range = params_.terrain_reference_range;
  const bool projected = res.image.projected;
  const bool transposed = !projected && !res.image.identity;
  const std::int32_t* pixel_point = projected ? res.image.pixel_point.ptr<std::int32_t>() : nullptr;
  const bool single_row = cloud.height == 1;

  for (std::vector<float>* s : {&sg_rough_, &sg_nrough_, &sg_int_, &sg_nint_, &sg_ground_}) s->assign(n_cells, 0.0F);
  sg_terrain_.assign(n_cells, 0);
  const std::size_t nc = static_cast<std::size_t>(cols);
  for (std::vector<float>* s : {&s_row_v_, &s_row_w_, &s_row_i_, &s_row_g_}) s->resize(nc);
  float* const V = s_row_v_.data();
  float* const W = s_row_w_.data();
  float* const I = s_row_i_.data();
  float* const G = s_row_g_.data();

  // 1. Per row: roughness samples, ground intensity, summed per group; the reference.
  double ref_sum = 0.0;
  std::size_t ref_n = 0;
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    roughnessRow(cols, k, cap, lab, res.z_target.ptr<float>(r), V, W, G);
    if (use_intensity) {
      const float* d = dist_.ptr<float>(r);
      float row_sum = 0.0F;  // in registers (a double through memory stalled the loop)
      std::uint32_t row_n = 0;
      for (int c = 0; c < cols; ++c) {
        if (lab[c] != kGround) {
          I[c] = 0.0F;
          continue;
        }
        const std::uint8_t* pt;
        if (projected) {
          const std::size_t idx = static_cast<std::size_t>(pixel_point[static_cast<std::size_t>(r) * nc + c]);
          pt = single_row ? cloud.data + idx * cloud.point_step
                          : cloud.point(static_cast<std::uint32_t>(idx / cloud.width),
                                        static_cast<std::uint32_t>(idx % cloud.width));
        } else {
          pt = organizedPoint(cloud, transposed, r, c);
        }
        const float v = readField(pt, cloud.intensity);
        const bool ok = std::isfinite(v) && v >= 0.0F;
        I[c] = ok ? v : 0.0F;
        G[c] = ok ? 1.0F : 0.0F;  // the intensity's samples: ground with a usable value
        const bool near = ok && d[c] < ref_range;
        row_sum += near ? v : 0.0F;
        row_n += near ? 1U : 0U;
      }
      ref_sum += row_sum;
      ref_n += row_n;
    }
    float* rough = sg_rough_.data() + static_cast<std::size_t>(r) * groups;
    float* nrough = sg_nrough_.data() + static_cast<std::size_t>(r) * groups;
    float* isum = sg_int_.data() + static_cast<std::size_t>(r) * groups;
    float* nint = sg_nint_.data() + static_cast<std::size_t>(r) * groups;
    float* nground = sg_ground_.data() + static_cast<std::size_t>(r) * groups;
    if (!use_intensity) std::fill(I, I + cols, 0.0F);
    groupSums(cols, gc, lab, V, W, G, I, rough, nrough, nint, isum, nground);
  }
  const bool relative = use_intensity && ref_n > 0 && ref_sum > 0.0;
  const float ref = relative ? static_cast<float>(ref_sum / static_cast<double>(ref_n)) : 0.0F;
  res.reference_intensity = ref;
  const float inv_ref = relative ? 1.0F / ref : 0.0F;
  const int power = relative ? params_.terrain_intensity_power : 0;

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
  for (int r = 0; r < rows; ++r) {
    const int r0 = std::max(r - kWindowRows, 0), r1 = std::min(r + kWindowRows, rows - 1);
    const std::size_t own = static_cast<std::size_t>(r) * groups;
    verticalSums(groups, r0, r1, sg_rough_.data(), PV + kWindowGroups);
    verticalSums(groups, r0, r1, sg_nrough_.data(), PW + kWindowGroups);
    verticalSums(groups, r0, r1, sg_int_.data(), PI + kWindowGroups);
    verticalSums(groups, r0, r1, sg_nint_.data(), PG + kWindowGroups);
    for (float* P : {PV, PW, PI, PG}) {
      for (int e = 0; e < kWindowGroups; ++e) {  // the margins: the other end of the row, or nothing
        P[e] = wraps ? P[groups + e] : 0.0F;
        P[kWindowGroups + groups + e] = wraps ? P[kWindowGroups + e] : 0.0F;
      }
    }
    decideRow(groups, thr, relative ? inv_ref : 0.0F, power, PV, PW, PI, PG, sg_nint_.data() + own,
              sg_ground_.data() + own, sg_terrain_.data() + own);
  }

  // 3. Labels: the pixels, then the points (a point labelled kGround on a terrain pixel).
  for (int r = 0; r < rows; ++r) {
    std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    const std::uint8_t* t = sg_terrain_.data() + static_cast<std::size_t>(r) * groups;
    for (int j = 0; j < groups; ++j) {
      if (!t[j]) continue;
      for (int c = j * gc; c < std::min(j * gc + gc, cols); ++c) {
        lab[c] = lab[c] == kGround ? static_cast<std::uint8_t>(kTerrain) : lab[c];
      }
    }
  }
  const std::uint8_t* lab = res.labels.ptr<std::uint8_t>();
  const std::int32_t* P = res.image.point_pixel.data();
  std::uint8_t* out = res.point_labels.data();
  const std::size_t n = res.point_labels.size();
  res.n_terrain = terrainPoints(n, P, lab, out);
}

}  // namespace hfsd
