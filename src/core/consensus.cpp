// Method local, after the neighbourhood: the consensus of the ground around an obstacle
// pixel, the padded ground heights it and the shared points read, the groups of columns
// with ground.
#include "hfsd/free_space_detector.hpp"
#include "detector_workspace.hpp"
#include "simd.hpp"
#include "bands.hpp"
#include "ground_groups.hpp"
#include "local_stages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace hfsd {

using namespace detail;  // the local stages' shared constants and helpers (local_stages.hpp)

namespace {

constexpr int kConsensusChunk = 128;      // columns the consensus skips at once where none is an obstacle
                                          // or its window holds no ground (ground_groups.hpp)
constexpr int kConsensus = 3;             // ground pixels at its height that make an obstacle pixel ground
constexpr float kConsensusAbove = 0.10F;  // m above the neighbourhood's mean ground: higher is an object's
                                          // deck (a EUR pallet's is 0.144 m), never made ground by consensus
constexpr float kWallNormal = 0.5F;       // |n_z| below: a face (a curb's side), never made ground by the consensus

// Height of each ground pixel, NaN elsewhere.
HFSD_SIMD_CLONES void groundHeightsRow(int cols, const std::uint8_t* __restrict lab, const float* __restrict z,
                                       float* __restrict out) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int c = 0; c < cols; ++c) out[c] = lab[c] == kGround ? z[c] : nan;
}

// One row of the consensus: an obstacle pixel with at least kConsensus ground pixels within
// `tol` of its height in the window around it becomes ground, unless it lies under a vertical
// face (the pixel above it in its column an obstacle within kFootRun of its horizontal
// distance and kFootRise higher: a wall's or a fence's foot), faces itself (|n_z| below
// kWallNormal: a curb's side) or lies more than `up_to` (kConsensusAbove) above the neighbourhood's mean ground
// `ref`. g0..g2: the ground heights of rows r-1..r+1 from column -kWindowCols (NaN rows beyond
// the image).
HFSD_SIMD_CLONES void consensusRow(int n, float tol, float up_to, const float* __restrict ref,
                                   const float* __restrict z, const float* __restrict d, const float* __restrict nz,
                                   const float* __restrict z_up, const float* __restrict d_up,
                                   const std::uint8_t* __restrict lab_up, const float* __restrict g0,
                                   const float* __restrict g1, const float* __restrict g2,
                                   std::uint8_t* __restrict lab) {
  for (int c = 0; c < n; ++c) {
    const float h = z[c];
    std::int32_t k = 0;
    for (int j = 0; j <= 2 * kWindowCols; ++j) {
      k += std::abs(h - g0[c + j]) <= tol;
      k += std::abs(h - g1[c + j]) <= tol;
      k += std::abs(h - g2[c + j]) <= tol;
    }
    const bool face = ((lab_up[c] == kObstacle) & (std::abs(d_up[c] - d[c]) <= kFootRun) & (z_up[c] - h >= kFootRise)) |
                      (std::abs(nz[c]) < kWallNormal);  // NaN: no
    // At most kConsensusAbove over the neighbourhood's mean ground (no mean: no limit): ground
    // on top of an object (a pallet's deck) makes no consensus.
    const bool promote = (lab[c] == kObstacle) & (k >= kConsensus) & !face & !(h - ref[c] > up_to);
    lab[c] = promote ? static_cast<std::uint8_t>(kGround) : lab[c];
  }
}

}  // namespace

// ground_z_ from the current labels: rows x (cols + 2 kWindowCols), the margins holding the
// columns across the 360-degree seam (NaN when the image is too narrow to wrap once).
void FreeSpaceDetector::groundHeightsPadded() {
  Result& res = result_;
  const int rows = res.image.rows(), cols = res.image.cols(), m = kWindowCols;
  ws_->ground_z_.create(rows, cols + 2 * m, CV_32F);
  const bool wraps = seamWraps(cols);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  forBands(rows, params_.threads, [&](int r0, int r1) {
    for (int r = r0; r < r1; ++r) {
      float* g = ws_->ground_z_.ptr<float>(r) + m;
      groundHeightsRow(cols, res.labels.ptr<std::uint8_t>(r), res.z_target.ptr<float>(r), g);
      for (int j = 1; j <= m; ++j) {
        g[-j] = wraps ? g[cols - j] : nan;
        g[cols - 1 + j] = wraps ? g[j - 1] : nan;
      }
    }
  });
}

namespace {

// Whether any of n labels is kObstacle.
HFSD_SIMD_CLONES bool anyObstacle(int n, const std::uint8_t* __restrict lab) {
  std::uint32_t any = 0;
  for (int c = 0; c < n; ++c) any |= lab[c] == kObstacle ? 1U : 0U;
  return any != 0;
}

}  // namespace

// After the neighbourhood: obstacle pixels at the height of the ground pixels around them
// (at least kConsensus of the 3 x 9 window within tight_tolerance) become ground, except at
// the foot of a vertical face. Decided on the labels before the stage (rows bottom up, each
// reading the unchanged row above it), so neither the order nor `threads` matters.
void FreeSpaceDetector::consensusGround() {
  Result& res = result_;
  const int rows = res.image.rows(), cols = res.image.cols();
  groundHeightsPadded();
  // Which groups of columns hold ground (the labels before the stage, as ground_z_).
  ws_->ground_group_.resize(static_cast<std::size_t>(rows) * static_cast<std::size_t>(detail::groundGroupCount(cols)));
  detail::groundGroups(res.labels.ptr<std::uint8_t>(), res.labels.step, rows, cols, ws_->ground_group_.data());
  const bool wraps = seamWraps(cols);
  if (ws_->nan_row_.size() != static_cast<std::size_t>(cols + 2 * kWindowCols)) {
    ws_->nan_row_.assign(static_cast<std::size_t>(cols + 2 * kWindowCols), std::numeric_limits<float>::quiet_NaN());
  }
  const float tol = params_.tight_tolerance, up_to = kConsensusAbove;
  const int nb = (cols + kBlockCols - 1) / kBlockCols;
  forBands(nb, params_.threads, [&](int b0, int b1) {  // whole blocks: ref_c_ holds a band's columns
    const int c0 = b0 * kBlockCols, c1 = std::min(b1 * kBlockCols, cols), n = c1 - c0;
    float* ref_c = ws_->ref_c_.data() + c0;
    for (int r = rows - 1; r >= 0; --r) {
      expandBlocks(b1 - b0, n - (b1 - b0 - 1) * kBlockCols,
                   ws_->blk_ref_.data() + static_cast<std::size_t>(r) * nb + b0, ref_c);
      const bool up = r > 0, down = r + 1 < rows;
      std::uint8_t* const lab = res.labels.ptr<std::uint8_t>(r) + c0;
      // Every column is decided on its own: stretches of the row without an obstacle pixel
      // (most of the ground near the vehicle) are left out, the others run as they are.
      for (int k = 0; k < n; k += kConsensusChunk) {
        const int m = std::min(kConsensusChunk, n - k), o = c0 + k;
        if (!anyObstacle(m, lab + k)) continue;
        // Without a ground pixel in the window of any of the stretch's columns (columns
        // [o - kWindowCols, o + m + kWindowCols) of rows r - 1 to r + 1, across the seam)
        // nothing is promoted.
        if (!detail::windowHasGround(ws_->ground_group_.data(), rows, cols, wraps, kWindowCols, r, o, m)) continue;
        consensusRow(m, tol, up_to, ref_c + k, res.z_target.ptr<float>(r) + o, ws_->dist_.ptr<float>(r) + o,
                     res.normal_z.ptr<float>(r) + o, up ? res.z_target.ptr<float>(r - 1) + o : ws_->edge_d_.data() + o,
                     up ? ws_->dist_.ptr<float>(r - 1) + o : ws_->edge_d_.data() + o,
                     up ? res.labels.ptr<std::uint8_t>(r - 1) + o : ws_->edge_lab_.data() + o,
                     (up ? ws_->ground_z_.ptr<float>(r - 1) : ws_->nan_row_.data()) + o,
                     ws_->ground_z_.ptr<float>(r) + o,
                     (down ? ws_->ground_z_.ptr<float>(r + 1) : ws_->nan_row_.data()) + o, lab + k);
      }
    }
  });
}

namespace detail {

void groundGroups(const std::uint8_t* labels, std::size_t step, int rows, int cols, std::uint8_t* flags) {
  const int groups = groundGroupCount(cols), full = cols / kGroupCols;
  static_assert(kGroupCols == 8 && kGround == 1, "a group is one 64-bit word of labels, ground is byte value 1");
  constexpr std::uint64_t kOnes = 0x0101010101010101ULL, kHigh = 0x8080808080808080ULL;
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* lab = labels + static_cast<std::size_t>(r) * step;
    std::uint8_t* out = flags + static_cast<std::size_t>(r) * static_cast<std::size_t>(groups);
    for (int j = 0; j < full; ++j) {
      std::uint64_t w;
      std::memcpy(&w, lab + static_cast<std::size_t>(j) * kGroupCols, sizeof w);
      // A byte of x is zero where the label is kGround; (x - 1s) & ~x & 80s is non-zero
      // exactly when some byte of x is zero (the first such byte's high bit is exact).
      const std::uint64_t x = w ^ kOnes;
      out[j] = ((x - kOnes) & ~x & kHigh) != 0 ? 1 : 0;
    }
    if (full < groups) {
      std::uint8_t any = 0;
      for (int c = full * kGroupCols; c < cols; ++c) any |= lab[c] == kGround ? 1 : 0;
      out[full] = any;
    }
  }
}

bool windowHasGround(const std::uint8_t* flags, int rows, int cols, bool wraps, int half_width, int r, int o, int m) {
  const int groups = groundGroupCount(cols);
  const int a = o - half_width, b = o + m + half_width - 1;  // the window's first and last column
  std::uint32_t any = 0;
  for (int rr = std::max(r - 1, 0); rr <= std::min(r + 1, rows - 1); ++rr) {
    const std::uint8_t* f = flags + static_cast<std::size_t>(rr) * static_cast<std::size_t>(groups);
    for (int j = std::max(a, 0) / kGroupCols; j <= std::min(b, cols - 1) / kGroupCols; ++j) any |= f[j];
    if (wraps && a < 0) {  // columns cols + a .. cols - 1
      for (int j = std::max(cols + a, 0) / kGroupCols; j < groups; ++j) any |= f[j];
    }
    if (wraps && b >= cols) {  // columns 0 .. b - cols
      for (int j = 0; j <= std::min(b - cols, cols - 1) / kGroupCols; ++j) any |= f[j];
    }
  }
  return any != 0;
}

}  // namespace detail

}  // namespace hfsd
