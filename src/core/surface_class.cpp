// The ground's surface class (method local, the last stage): ground pixels become kTerrain
// where the ground is rough or brighter than the surface under the vehicle (Params, "the
// ground's surface"). Runs on the final labels and changes nothing but kGround -> kTerrain,
// so the ground / obstacle split is the same with or without it.
#include "hfsd/free_space_detector.hpp"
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

// Pixel (r, c)'s point, for an image that is not projected.
const std::uint8_t* organizedPoint(const CloudView& cloud, bool transposed, int r, int c) {
  return transposed ? cloud.point(static_cast<std::uint32_t>(c), static_cast<std::uint32_t>(r))
                    : cloud.point(static_cast<std::uint32_t>(r), static_cast<std::uint32_t>(c));
}

}  // namespace

void FreeSpaceDetector::classifySurface(const CloudView& cloud) {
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

  for (std::vector<float>* s : {&sg_rough_, &sg_nrough_, &sg_int_, &sg_nint_}) s->assign(n_cells, 0.0F);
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
      for (int c = 0; c < cols; ++c) {
        if (lab[c] != kGround) {
          I[c] = 0.0F;
          continue;
        }
        const std::uint8_t* pt;
        if (projected) {
          const std::uint32_t idx = static_cast<std::uint32_t>(pixel_point[static_cast<std::size_t>(r) * nc + c]);
          pt = cloud.point(idx / cloud.width, idx % cloud.width);
        } else {
          pt = organizedPoint(cloud, transposed, r, c);
        }
        const float v = readField(pt, cloud.intensity);
        const bool ok = std::isfinite(v) && v >= 0.0F;
        I[c] = ok ? v : 0.0F;
        G[c] = ok ? 1.0F : 0.0F;  // the intensity's samples: ground with a usable value
        if (ok && d[c] < ref_range) {
          ref_sum += v;
          ++ref_n;
        }
      }
    }
    float* rough = sg_rough_.data() + static_cast<std::size_t>(r) * groups;
    float* nrough = sg_nrough_.data() + static_cast<std::size_t>(r) * groups;
    float* isum = sg_int_.data() + static_cast<std::size_t>(r) * groups;
    float* nint = sg_nint_.data() + static_cast<std::size_t>(r) * groups;
    for (int j = 0; j < groups; ++j) {
      const int a = j * gc, b = std::min(a + gc, cols);
      float sv = 0.0F, sw = 0.0F, si = 0.0F, sg = 0.0F;
      for (int c = a; c < b; ++c) {
        sv += V[c];
        sw += W[c];
        sg += G[c];
        if (use_intensity) si += I[c];
      }
      rough[j] = sv;
      nrough[j] = sw;
      isum[j] = si;
      nint[j] = sg;
    }
  }
  const bool relative = use_intensity && ref_n > 0 && ref_sum > 0.0;
  const float ref = relative ? static_cast<float>(ref_sum / static_cast<double>(ref_n)) : 0.0F;
  res.reference_intensity = ref;
  const float inv_ref = relative ? 1.0F / ref : 0.0F;
  const int power = params_.terrain_intensity_power;

  // 2. Per group: the window's cues and the decision.
  const bool wraps = groups >= 2 * kWindowGroups + 1;
  for (int r = 0; r < rows; ++r) {
    const int r0 = std::max(r - kWindowRows, 0), r1 = std::min(r + kWindowRows, rows - 1);
    for (int j = 0; j < groups; ++j) {
      bool any = false;  // only the group's own kGround pixels can change
      const std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
      for (int c = j * gc; c < std::min(j * gc + gc, cols); ++c) any |= lab[c] == kGround;
      if (!any) continue;
      float sv = 0.0F, sw = 0.0F, si = 0.0F, sg = 0.0F;
      for (int rr = r0; rr <= r1; ++rr) {
        const std::size_t o = static_cast<std::size_t>(rr) * groups;
        for (int dj = -kWindowGroups; dj <= kWindowGroups; ++dj) {
          int jj = j + dj;
          if (jj < 0 || jj >= groups) {
            if (!wraps) continue;
            jj = jj < 0 ? jj + groups : jj - groups;
          }
          sv += sg_rough_[o + jj];
          sw += sg_nrough_[o + jj];
          si += sg_int_[o + jj];
          sg += sg_nint_[o + jj];
        }
      }
      float score = sw >= kMinSamples ? sv / sw : 0.0F;
      if (relative && sg > 0.0F) {
        const float rel = si / sg * inv_ref;
        float f = 1.0F;
        for (int e = 0; e < power; ++e) f *= rel;
        score *= f;
      }
      sg_terrain_[static_cast<std::size_t>(r) * groups + j] = score > thr ? 1 : 0;
    }
  }

  // 3. Labels: the pixels, then the points (a point labelled kGround on a terrain pixel).
  for (int r = 0; r < rows; ++r) {
    std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    const std::uint8_t* t = sg_terrain_.data() + static_cast<std::size_t>(r) * groups;
    for (int c = 0; c < cols; ++c) {
      lab[c] = (lab[c] == kGround) & (t[c / gc] != 0) ? static_cast<std::uint8_t>(kTerrain) : lab[c];
    }
  }
  const std::uint8_t* lab = res.labels.ptr<std::uint8_t>();
  const std::int32_t* P = res.image.point_pixel.data();
  std::uint8_t* out = res.point_labels.data();
  const std::size_t n = res.point_labels.size();
  std::size_t terrain = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t p = P[i];
    const bool t = out[i] == kGround && p >= 0 && lab[p] == kTerrain;
    out[i] = t ? static_cast<std::uint8_t>(kTerrain) : out[i];
    terrain += t;
  }
  res.n_terrain = terrain;
}

}  // namespace hfsd
