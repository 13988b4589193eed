// Method local, after the surface class: steep ground kept as terrain
// (Params::terrain_slope). The column walk follows slopes of up to 15 % and accepts a rise from
// its last ground pixel that its tolerances allow: a grass bank of 20-25 degrees is an
// obstacle a few rings up. Such ground is ground, but not paved. Row by row from the bottom,
// each column carries its last ground or terrain pixel; an obstacle pixel on a sloped surface
// facing up (|n_z| from kSteepNormalMin to kSteepNormalMax), within kSteepReach of that pixel,
// that rises from it no more than its own tilt explains (tan of the normal's angle, plus
// kTiltMargin, at most terrain_slope per m, plus height_noise: sparse rings otherwise climb a
// wall's or a box's side seen through a tilted stencil), has a return above it and is not the
// foot of a vertical face, becomes kTerrain, and the column goes on from it. An obstacle pixel
// without such a normal (a bump's stencil) leaves the column as it was; any other obstacle ends it until the next
// ground pixel. Nothing becomes paved (kGround): the paved free space does not change.
#include "hfsd/free_space_detector.hpp"
#include "detector_workspace.hpp"
#include "simd.hpp"
#include "local_stages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

namespace hfsd {

namespace {

constexpr std::uint8_t kSteep = 201;      // a pixel about to become kTerrain from kObstacle
constexpr float kSteepNormalMin = 0.8F;   // |n_z|: the surface faces up (37 degrees at most)
constexpr float kSteepNormalMax = 0.98F;  // and is sloped (11 degrees at least): a flat top (a box,
                                          // a pallet's deck) is the walk's to decide
constexpr float kTiltMargin = 0.15F;      // m per m of rise beyond what the normal's tilt explains
constexpr float kSteepReach = 3.0F;       // m; farthest the column's last ground pixel may be

struct SteepRule {
  float slope, noise, tight, down;
};

// One row, bottom-up: per column the last ground or terrain pixel (z, d) and whether the
// column goes on from it (ok, 0/1). d_up, z_up, lab_up: the row above (farther up the column).
HFSD_SIMD_CLONES std::uint32_t steepRow(const SteepRule& q, int n, const float* __restrict dist,
                                        const float* __restrict zt, const float* __restrict nz,
                                        const float* __restrict d_up, const float* __restrict z_up,
                                        const std::uint8_t* __restrict lab_up, float* __restrict cz,
                                        float* __restrict cd, float* __restrict ok, std::uint8_t* __restrict lab) {
  std::uint32_t count = 0;
  for (int c = 0; c < n; ++c) {
    const float d = dist[c];
    const std::uint8_t l = lab[c];
    const bool valid = d >= 0.0F;
    const bool ground = (l == kGround) | (l == kTerrain);
    const float dd = d - cd[c], rise = zt[c] - cz[c];
    const float an = std::abs(nz[c]);
    const bool up = (an >= kSteepNormalMin) & (an <= kSteepNormalMax);  // NaN: no
    // the rise the surface's own tilt explains, plus a margin, at most terrain_slope
    const float tilt = std::min(std::sqrt(std::max(1.0F - an * an, 0.0F)) / std::max(an, 0.1F) + kTiltMargin, q.slope);
    // the foot of a vertical face: the pixel above an obstacle as near and higher than the
    // slope allows (a wall, a box's side)
    const float run_up = std::abs(d_up[c] - d);
    const bool foot = (lab_up[c] == kObstacle) & (d_up[c] >= 0.0F) & (run_up <= detail::kFootRun) &
                      (z_up[c] - zt[c] >= std::max(detail::kFootRise, q.noise + q.slope * run_up));
    // with no return above it nothing tells a slope from a face's foot (the image's top row,
    // the sky): it stays as it is
    const bool seen_above = d_up[c] >= 0.0F;
    const bool steep = valid & (l == kObstacle) & (ok[c] != 0.0F) & up & !foot & seen_above & (dd >= 0.0F) &
                       (dd <= kSteepReach) & (rise <= q.noise + tilt * dd) & (rise >= -(q.tight + q.down * dd));
    const bool take = ground | steep;
    // an obstacle pixel without a sloped upward normal (a stencil across a bump) passes the
    // column on; no return leaves it as it was
    const bool pass = (l == kObstacle) & !up & !foot;
    cz[c] = take ? zt[c] : cz[c];
    cd[c] = take ? d : cd[c];
    ok[c] = valid ? (take ? 1.0F : pass ? ok[c] : 0.0F) : ok[c];
    lab[c] = steep ? kSteep : l;
    count += steep ? 1U : 0U;
  }
  return count;
}

}  // namespace

void FreeSpaceDetector::keepSteepTerrain(const Eigen::Isometry3f& sensor_to_target) {
  Result& res = result_;
  if (params_.terrain_slope <= 0.0F || !params_.terrain_class) return;
  const int rows = res.labels.rows, cols = res.labels.cols;
  if (rows == 0 || cols == 0) return;
  const SteepRule q{params_.terrain_slope, params_.height_noise, params_.tight_tolerance, params_.down_slope};
  // The walk's column state is free again: reused, starting at the vehicle's ground.
  const std::size_t nc = static_cast<std::size_t>(cols);
  ws_->col_z_.assign(nc, res.ground_height);
  ws_->col_d_.assign(nc, 0.0F);
  ws_->col_flat_.assign(nc, 1.0F);
  if (ws_->edge_d_.size() != nc) {  // a row of no returns above the image's top
    ws_->edge_d_.assign(nc, -1.0F);
    ws_->edge_lab_.assign(nc, static_cast<std::uint8_t>(kInvalid));
  }
  std::size_t changed = 0;
  std::vector<int>& row_changed = ws_->row_has_ref_;  // the neighbourhood's, free again: pixels kept per row
  row_changed.resize(static_cast<std::size_t>(rows));
  for (int r = rows - 1; r >= 0; --r) {
    const float* d_up = r > 0 ? ws_->dist_.ptr<float>(r - 1) : ws_->edge_d_.data();
    const float* z_up = r > 0 ? res.z_target.ptr<float>(r - 1) : ws_->edge_d_.data();
    const std::uint8_t* lab_up = r > 0 ? res.labels.ptr<std::uint8_t>(r - 1) : ws_->edge_lab_.data();
    const std::uint32_t k = steepRow(q, cols, ws_->dist_.ptr<float>(r), res.z_target.ptr<float>(r),
                                     res.normal_z.ptr<float>(r), d_up, z_up, lab_up, ws_->col_z_.data(),
                                     ws_->col_d_.data(), ws_->col_flat_.data(), res.labels.ptr<std::uint8_t>(r));
    row_changed[static_cast<std::size_t>(r)] = static_cast<int>(k);
    changed += k;
  }
  if (changed == 0) return;
  // The points: a pixel's own point (organized: the point itself) with it; a point sharing a
  // projected pixel where its own height is within tight_tolerance of the pixel's.
  std::uint8_t* out = res.point_labels.data();
  std::uint8_t* lab = res.labels.ptr<std::uint8_t>();
  const std::int32_t* P = res.image.point_pixel.data();
  std::size_t n_points = 0;
  const bool by_pixel = res.image.projected || res.image.identity;  // a pixel's own point is known
  if (res.image.projected) {
    const Eigen::Matrix<float, 1, 4> zr = sensor_to_target.matrix().row(2);
    const float* zt = res.z_target.ptr<float>();
    for (std::size_t s = 0; s < res.image.n_shared; ++s) {
      const detail::SharedPoint& sp = ws_->shared_[s];
      const std::size_t i = static_cast<std::size_t>(sp.index);
      const std::int32_t p = P[i];
      if (out[i] != kObstacle || lab[p] != kSteep) continue;
      const float h = zr(0) * sp.x + zr(1) * sp.y + zr(2) * sp.z + zr(3);
      if (std::abs(h - zt[p]) <= params_.tight_tolerance) {
        out[i] = kTerrain;
        ++n_points;
      }
    }
  } else if (!by_pixel) {  // organized and transposed: the points through their pixels
    for (std::size_t i = 0; i < res.point_labels.size(); ++i) {
      if (out[i] == kObstacle && P[i] >= 0 && lab[P[i]] == kSteep) {
        out[i] = kTerrain;
        ++n_points;
      }
    }
  }
  // The kept pixels become kTerrain, and (projected, or the cloud is the image) their own
  // points with them; eight labels a word, most of which hold none.
  const std::int32_t* own = res.image.projected ? res.image.pixel_point.ptr<std::int32_t>() : nullptr;
  for (int r = 0; r < rows; ++r) {
    if (row_changed[static_cast<std::size_t>(r)] == 0) continue;
    std::uint8_t* row = res.labels.ptr<std::uint8_t>(r);
    const std::size_t row0 = static_cast<std::size_t>(r) * nc;
    for (int c = 0; c < cols; ++c) {
      if (c + 8 <= cols) {
        std::uint64_t w;
        std::memcpy(&w, row + c, sizeof w);
        const std::uint64_t x = w ^ (0x0101010101010101ULL * kSteep);
        if (((x - 0x0101010101010101ULL) & ~x & 0x8080808080808080ULL) == 0) {
          c += 7;
          continue;
        }
      }
      if (row[c] != kSteep) continue;
      row[c] = kTerrain;
      if (!by_pixel) continue;
      const std::size_t i =
          own != nullptr ? static_cast<std::size_t>(own[row0 + c]) : row0 + static_cast<std::size_t>(c);
      if (out[i] == kObstacle) {
        out[i] = kTerrain;
        ++n_points;
      }
    }
  }
  res.n_ground += n_points;
  res.n_obstacle -= n_points;
  res.n_terrain += n_points;
}

}  // namespace hfsd
