// Method local: the column walk with its step runs (local_walk.cpp), the ground height at
// the vehicle, the neighbourhood's ground; then consensus.cpp and shared_points.cpp.
#include "hfsd/free_space_detector.hpp"
#include "detector_workspace.hpp"
#include "simd.hpp"
#include "bands.hpp"
#include "height_histogram.hpp"
#include "local_walk.hpp"
#include "local_stages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

namespace hfsd {

namespace detail {

// The blocks' heights per column: n_blocks blocks, the last one `tail` columns wide.
HFSD_SIMD_CLONES void expandBlocks(int n_blocks, int tail, const float* __restrict ref, float* __restrict out) {
  for (int b = 0; b + 1 < n_blocks; ++b) {
    for (int j = 0; j < kBlockCols; ++j) out[b * kBlockCols + j] = ref[b];
  }
  for (int j = 0; j < tail; ++j) out[(n_blocks - 1) * kBlockCols + j] = ref[n_blocks - 1];
}

}  // namespace detail

using detail::expandBlocks;
using detail::kBlockCols;
using detail::kFootRise;
using detail::kFootRun;

// Tentative runs (ground on a surface reached by a step up) become ground when they extend
// at least `min_length` m horizontally, else obstacles (a pallet, a box, a fork tine).
// Two row-major sweeps over all columns at once (branch-free, so they vectorise, and
// contiguous, where a walk down each column would touch a new cache line per pixel):
// upwards, with the column walk, each column's open run collects its extent and is decided
// where it ends, the pixel ending it marked with the decision; downwards (closeStepRuns),
// every tentative pixel takes the decision of the nearest mark above it (or of the run still
// open at the top).
namespace {

HFSD_SIMD_CLONES void runsDownRow(int n, std::uint8_t obstacle, std::uint8_t* __restrict lab,
                                  std::uint8_t* __restrict to) {
  for (int c = 0; c < n; ++c) {
    const std::uint8_t l = lab[c];
    const bool mark_ground = l == detail::kCloseToGround, mark_obstacle = l == detail::kCloseToObstacle;
    const std::uint8_t t = mark_ground ? static_cast<std::uint8_t>(kGround) : mark_obstacle ? obstacle : to[c];
    to[c] = t;
    lab[c] = (mark_ground | mark_obstacle) ? static_cast<std::uint8_t>(kGround) : l == detail::kTentative ? t : l;
  }
}

}  // namespace

namespace {

constexpr std::int32_t kBlockMinGround = 8;  // ground pixels the 3 x 3 blocks need for a mean
constexpr float kHeightScale = 1000.0F;      // block sums in integer mm: exact, in any order
constexpr float kHeightClamp = 1000.0F;      // m; |z| beyond (an absurd transform) is clamped first, so
                                             // 3 x 3 blocks of 16 sum within int32
constexpr float kFootAbove = 0.01F;          // m; a wall foot is at least this far above the neighbourhood's
                                             // ground (a floor pixel in front of a box is not)
constexpr float kUpFraction = 0.5F;          // a pixel is made ground up to this fraction of neighbour_band
                                             // above the neighbourhood's ground (and the whole band below)

// One row's ground heights in integer mm (0 where not ground) and ground flags (0/1): the
// block sums below then add int32 lanes only (exact in any order, and vectorised).
HFSD_SIMD_CLONES void groundMmRow(int n, const std::uint8_t* __restrict lab, const float* __restrict z,
                                  std::int32_t* __restrict mm, std::int32_t* __restrict flag) {
  for (int c = 0; c < n; ++c) {
    const bool g = lab[c] == kGround;
    const float zc = std::min(std::max(z[c], -kHeightClamp), kHeightClamp);
    mm[c] = g ? static_cast<std::int32_t>(zc * kHeightScale) : 0;
    flag[c] = g ? 1 : 0;
  }
}

// Sums per block of 16 columns: n_blocks blocks, the last one `tail` wide.
HFSD_SIMD_CLONES void blockSumsRow(int n_blocks, int tail, const std::int32_t* __restrict mm,
                                   const std::int32_t* __restrict flag, std::int32_t* __restrict sum,
                                   std::int32_t* __restrict cnt) {
  for (int b = 0; b + 1 < n_blocks; ++b) {
    std::int32_t s = 0, k = 0;
    for (int j = 0; j < kBlockCols; ++j) {
      s += mm[b * kBlockCols + j];
      k += flag[b * kBlockCols + j];
    }
    sum[b] = s;
    cnt[b] = k;
  }
  std::int32_t s = 0, k = 0;
  for (int j = 0; j < tail; ++j) {
    s += mm[(n_blocks - 1) * kBlockCols + j];
    k += flag[(n_blocks - 1) * kBlockCols + j];
  }
  sum[n_blocks - 1] = s;
  cnt[n_blocks - 1] = k;
}

HFSD_SIMD_CLONES void threeBlocksInner(int nb, const std::int32_t* __restrict v, std::int32_t* __restrict out) {
  for (int b = 1; b + 1 < nb; ++b) out[b] = v[b - 1] + v[b] + v[b + 1];
}

// Sums of three neighbouring blocks (the 360-degree seam wraps); with fewer than three
// blocks, the sum of all (no block counted twice).
void threeBlocks(int nb, const std::int32_t* __restrict v, std::int32_t* __restrict out) {
  if (nb < 3) {
    const std::int32_t t = std::accumulate(v, v + nb, 0);
    std::fill_n(out, nb, t);
    return;
  }
  out[0] = v[nb - 1] + v[0] + v[1];
  threeBlocksInner(nb, v, out);
  out[nb - 1] = v[nb - 2] + v[nb - 1] + v[0];
}

// The mean ground height (m) of three rows of block sums, NaN with fewer than
// kBlockMinGround ground pixels; returns how many blocks have a mean.
HFSD_SIMD_CLONES int blockMeans(int nb, const std::int32_t* __restrict sa, const std::int32_t* __restrict s,
                                const std::int32_t* __restrict sb, const std::int32_t* __restrict ka,
                                const std::int32_t* __restrict k, const std::int32_t* __restrict kb,
                                float* __restrict ref) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  int with_mean = 0;
  for (int b = 0; b < nb; ++b) {
    const std::int32_t st = sa[b] + s[b] + sb[b], kt = ka[b] + k[b] + kb[b];
    const double mean = static_cast<double>(st) / (static_cast<double>(std::max(kt, 1)) * kHeightScale);
    ref[b] = kt >= kBlockMinGround ? static_cast<float>(mean) : nan;
    with_mean += kt >= kBlockMinGround ? 1 : 0;
  }
  return with_mean;
}

// A row the neighbourhood leaves alone: step-run obstacles become plain obstacles.
HFSD_SIMD_CLONES void runObstaclesRow(int n, std::uint8_t* __restrict lab) {
  for (int c = 0; c < n; ++c) lab[c] = lab[c] == detail::kRunObstacle ? static_cast<std::uint8_t>(kObstacle) : lab[c];
}

struct NeighbourhoodRow {
  float band, noise, gradient;
  const float *z, *d, *zb, *db, *za, *da;
  const std::uint8_t* lab_a;
  std::uint8_t* lab;
};

// One row's relabelling against the neighbourhood's ground height `ref` (per column; NaN:
// too few ground pixels). The rows below (nearer) and above (farther) are an edge row
// (distance -1, labels kInvalid) at the image's edge; `lab_a` holds the final labels of the
// row above. Conditions are 0/1 floats combined with * (and) and max (or), as in the walk:
// the loop stays vectorised.
HFSD_SIMD_CLONES void neighbourhoodRow(const NeighbourhoodRow& q, int n, const float* __restrict ref) {
  const float* __restrict z = q.z;
  const float* __restrict d = q.d;
  const float* __restrict zb = q.zb;
  const float* __restrict db = q.db;
  const float* __restrict za = q.za;
  const float* __restrict da = q.da;
  const std::uint8_t* __restrict lab_a = q.lab_a;
  std::uint8_t* __restrict lab = q.lab;
  const float band = q.band, noise = q.noise, gradient = q.gradient;
  for (int j = 0; j < n; ++j) {
    const std::uint8_t l = lab[j];
    const float zc = z[j], dc = d[j], zbc = zb[j], dbc = db[j], zac = za[j], dac = da[j];
    // The column continues through this pixel: the pixel below is nearer, the one above
    // farther, at a plausible gradient (a wall or a car side makes no horizontal progress).
    const float flat_b = (dbc >= 0.0F ? 1.0F : 0.0F) * (dc > dbc ? 1.0F : 0.0F) *
                         (std::abs(zc - zbc) <= noise + gradient * (dc - dbc) ? 1.0F : 0.0F);
    const float flat_a = (dac >= 0.0F ? 1.0F : 0.0F) * (dac > dc ? 1.0F : 0.0F) *
                         (std::abs(zc - zac) <= noise + gradient * (dac - dc) ? 1.0F : 0.0F);
    const float promote = (l == kObstacle ? 1.0F : 0.0F) * (zc - ref[j] >= -band ? 1.0F : 0.0F) *
                          (zc - ref[j] <= kUpFraction * band ? 1.0F : 0.0F) * std::max(flat_b, flat_a);
    const float ground = std::max(l == kGround ? 1.0F : 0.0F, promote);
    // The foot of a vertical face: the pixel above is an obstacle at the same distance, higher,
    // and the pixel itself is not below the neighbourhood's ground (NaN: no mean, no foot).
    const float foot = ground * (zc - ref[j] >= kFootAbove ? 1.0F : 0.0F) * (lab_a[j] == kObstacle ? 1.0F : 0.0F) *
                       (dac >= 0.0F ? 1.0F : 0.0F) * (std::abs(dac - dc) <= kFootRun ? 1.0F : 0.0F) *
                       (zac - zc >= kFootRise ? 1.0F : 0.0F);
    // kObstacle (2) - promote = kGround (1); kGround + foot = kObstacle; a step run's
    // obstacle (kRunObstacle) becomes a plain kObstacle.
    const std::int32_t run_mark = l == detail::kRunObstacle ? detail::kRunObstacle - kObstacle : 0;
    lab[j] = static_cast<std::uint8_t>(static_cast<std::int32_t>(l) - static_cast<std::int32_t>(promote) +
                                       static_cast<std::int32_t>(foot) - run_mark);
  }
}

}  // namespace

// Local ground: sweep the rows from the bottom (nearest ground for a spinning LiDAR) to the
// top, keeping per column the last ground pixel's height and horizontal distance. Ground is
// connected and continuous in the range image, so a pixel is ground when its height
// continues that column's ground (rules in Params). Points far below it are reflections:
// invalid, not ground.
void FreeSpaceDetector::classifyLocal() {
  Result& res = result_;
  const Params& p = params_;
  const int rows = res.image.rows(), cols = res.image.cols();
  res.ground_height = p.ground_search > 0.0F ? estimateGroundHeight() : p.ground_height;
  ws_->col_z_.assign(cols, res.ground_height);
  ws_->col_d_.assign(cols, 0.0F);
  ws_->col_g_.assign(cols, 0.0F);
  ws_->col_run_.assign(cols, 0.0F);
  ws_->col_has_run_.assign(cols, 0);
  ws_->col_base_.assign(cols, res.ground_height);
  ws_->col_open_.resize(cols);
  ws_->col_lo_.resize(cols);
  ws_->col_hi_.resize(cols);
  ws_->col_flat_.resize(cols);
  const detail::LocalRule q{
      p.tight_tolerance, p.height_tolerance,  p.tolerance_slope,  p.local_normal_z_min,
      p.step_height,     p.step_normal_z_min, p.reflection_depth, p.reflection_depth > 0.0F ? 1.0F : 0.0F,
      p.height_noise,    p.max_gradient,      p.down_slope};
  const bool runs = p.min_step_surface > 0.0F;
  // Every column walks on its own: bands of columns are independent.
  // Bands of whole blocks of 16 columns: with neighbour_band, each band then sums its blocks
  // of the walk's ground heights.
  const bool neighbourhood = p.neighbour_band > 0.0F;
  const int nb = (cols + kBlockCols - 1) / kBlockCols;
  if (neighbourhood) {
    const std::size_t cells = static_cast<std::size_t>(rows) * static_cast<std::size_t>(nb);
    ws_->blk_sum_.resize(cells);
    ws_->blk_cnt_.resize(cells);
    ws_->blk_mm_.resize(static_cast<std::size_t>(cols));
    ws_->blk_flag_.resize(static_cast<std::size_t>(cols));
  }
  forBands(nb, p.threads, [&](int b0, int b1) {
    const int c0 = b0 * kBlockCols, c1 = std::min(b1 * kBlockCols, cols), n = c1 - c0;
    const int tail = n - (b1 - b0 - 1) * kBlockCols;
    if (runs) std::fill(ws_->col_open_.begin() + c0, ws_->col_open_.begin() + c1, 0);
    const detail::ColumnState state{ws_->col_z_.data() + c0,       ws_->col_d_.data() + c0,
                                    ws_->col_run_.data() + c0,     ws_->col_base_.data() + c0,
                                    ws_->col_has_run_.data() + c0, ws_->col_open_.data() + c0,
                                    ws_->col_lo_.data() + c0,      ws_->col_hi_.data() + c0,
                                    ws_->col_g_.data() + c0,       ws_->col_flat_.data() + c0};
    for (int r = rows - 1; r >= 0; --r) {
      // The row's labels, and (with runs) the upward sweep of the step runs on them.
      detail::walkRow(q, n, ws_->dist_.ptr<float>(r) + c0, res.z_target.ptr<float>(r) + c0,
                      res.normal_z.ptr<float>(r) + c0, c0 > 0, c1 < cols, state, p.min_step_surface,
                      res.labels.ptr<std::uint8_t>(r) + c0);
    }
    // With the neighbourhood, obstacles decided by a step run (a pallet top) keep a mark of
    // their own until it has run: it never makes them ground.
    if (runs)
      closeStepRuns(p.min_step_surface, c0, c1,
                    neighbourhood ? detail::kRunObstacle : static_cast<std::uint8_t>(kObstacle));
    if (neighbourhood) {  // the band's block sums of the final labels (step runs decided)
      for (int r = 0; r < rows; ++r) {
        const std::size_t o = static_cast<std::size_t>(r) * nb + static_cast<std::size_t>(b0);
        groundMmRow(n, res.labels.ptr<std::uint8_t>(r) + c0, res.z_target.ptr<float>(r) + c0, ws_->blk_mm_.data() + c0,
                    ws_->blk_flag_.data() + c0);
        blockSumsRow(b1 - b0, tail, ws_->blk_mm_.data() + c0, ws_->blk_flag_.data() + c0, ws_->blk_sum_.data() + o,
                     ws_->blk_cnt_.data() + o);
      }
    }
  });
  if (p.neighbour_band > 0.0F) {
    neighbourhoodGround();
    consensusGround();
  }
  res.n_vertical = 0;
}

// The neighbourhood's ground (Params::neighbour_band): block sums of the walk's ground
// heights, their 3 x 3 means (the 360-degree seam wraps), then every row relabelled from
// the top down (a wall foot is judged against the final label of the pixel above).
void FreeSpaceDetector::neighbourhoodGround() {
  Result& res = result_;
  const Params& p = params_;
  const int rows = res.image.rows(), cols = res.image.cols();
  const int nb = (cols + kBlockCols - 1) / kBlockCols;
  const std::size_t cells = static_cast<std::size_t>(rows) * static_cast<std::size_t>(nb);
  ws_->blk_ref_.resize(cells);
  ws_->ref_c_.resize(static_cast<std::size_t>(cols));
  if (ws_->edge_d_.size() != static_cast<std::size_t>(cols)) {   // an edge row: no return, labels kInvalid
    ws_->edge_d_.assign(static_cast<std::size_t>(cols), -1.0F);  // (never written: set when the size changes)
    ws_->edge_lab_.assign(static_cast<std::size_t>(cols), static_cast<std::uint8_t>(kInvalid));
  }
  // 3 x 3 means (rows x blocks cells): horizontal sums of three blocks (the seam wraps; with
  // fewer than three blocks every block of the row once), then three rows (where they exist).
  ws_->blk_hsum_.resize(cells);
  ws_->blk_hcnt_.resize(cells);
  ws_->blk_zero_.assign(static_cast<std::size_t>(nb), 0);
  ws_->row_has_ref_.resize(static_cast<std::size_t>(rows));
  for (int r = 0; r < rows; ++r) {
    const std::size_t o = static_cast<std::size_t>(r) * nb;
    threeBlocks(nb, ws_->blk_sum_.data() + o, ws_->blk_hsum_.data() + o);
    threeBlocks(nb, ws_->blk_cnt_.data() + o, ws_->blk_hcnt_.data() + o);
  }
  for (int r = 0; r < rows; ++r) {
    const std::size_t o = static_cast<std::size_t>(r) * nb;
    const std::int32_t* zero = ws_->blk_zero_.data();
    const bool above = r > 0, below = r + 1 < rows;
    ws_->row_has_ref_[static_cast<std::size_t>(r)] =
        blockMeans(nb, above ? ws_->blk_hsum_.data() + o - nb : zero, ws_->blk_hsum_.data() + o,
                   below ? ws_->blk_hsum_.data() + o + nb : zero, above ? ws_->blk_hcnt_.data() + o - nb : zero,
                   ws_->blk_hcnt_.data() + o, below ? ws_->blk_hcnt_.data() + o + nb : zero, ws_->blk_ref_.data() + o);
  }
  // Relabel, bands of columns (whole blocks), each from the top row down.
  forBands(nb, p.threads, [&](int b0, int b1) {
    const int c0 = b0 * kBlockCols, c1 = std::min(b1 * kBlockCols, cols), n = c1 - c0;
    const float* edge_d = ws_->edge_d_.data() + c0;
    float* ref_c = ws_->ref_c_.data() + c0;  // this band's columns
    for (int r = 0; r < rows; ++r) {
      if (ws_->row_has_ref_[static_cast<std::size_t>(r)] == 0) {  // no block of the row has a mean: nothing changes
        runObstaclesRow(n, res.labels.ptr<std::uint8_t>(r) + c0);
        continue;
      }
      const bool below = r + 1 < rows, above = r > 0;
      const NeighbourhoodRow q{p.neighbour_band,
                               p.height_noise,
                               p.max_gradient,
                               res.z_target.ptr<float>(r) + c0,
                               ws_->dist_.ptr<float>(r) + c0,
                               below ? res.z_target.ptr<float>(r + 1) + c0 : edge_d,
                               below ? ws_->dist_.ptr<float>(r + 1) + c0 : edge_d,
                               above ? res.z_target.ptr<float>(r - 1) + c0 : edge_d,
                               above ? ws_->dist_.ptr<float>(r - 1) + c0 : edge_d,
                               above ? res.labels.ptr<std::uint8_t>(r - 1) + c0 : ws_->edge_lab_.data() + c0,
                               res.labels.ptr<std::uint8_t>(r) + c0};
      expandBlocks(b1 - b0, n - (b1 - b0 - 1) * kBlockCols,
                   ws_->blk_ref_.data() + static_cast<std::size_t>(r) * nb + b0, ref_c);
      neighbourhoodRow(q, n, ref_c);
    }
  });
}

// The ground height near the vehicle: the most common height (2 cm bins) of upward-facing
// pixels within 15 m, searched within ground_search of the configured ground_height.
// A pallet or a ceiling covers fewer pixels than the floor around the vehicle; a wrong
// mount height in tf no longer starts every column walk off the floor. The normals kernel
// counted the histogram (detail::HeightHistogram); here its bands and copies are summed.
float FreeSpaceDetector::estimateGroundHeight() {
  const Params& p = params_;
  const detail::HeightHistogram shape = detail::histogramFor(p);  // as detect() counted it
  const int bins = shape.bins;
  const std::size_t stride = shape.stride();
  std::uint32_t* hist = ws_->hist_.data();
  const std::size_t copies = ws_->hist_.size() / stride;  // bands x kHistogramCopies
  for (std::size_t k = 1; k < copies; ++k) {
    for (int b = 0; b < bins; ++b) hist[b] += hist[stride * k + static_cast<std::size_t>(b)];
  }
  const std::size_t n = std::accumulate(hist, hist + bins, std::size_t{0});  // pixels that counted
  if (n < 20) return p.ground_height;  // too little upward-facing surface near the vehicle
  const auto best = std::max_element(hist, hist + bins) - hist;
  return shape.lo + (static_cast<float>(best) + 0.5F) * detail::kHistogramBin;
}

void FreeSpaceDetector::closeStepRuns(float min_length, int c_begin, int c_end, std::uint8_t obstacle) {
  Result& res = result_;
  const int rows = res.labels.rows, n = c_end - c_begin;
  if (std::none_of(ws_->col_has_run_.begin() + c_begin, ws_->col_has_run_.begin() + c_end,
                   [](std::uint8_t h) { return h; })) {
    return;  // no column of this band stepped up: nothing tentative, nothing closing a run
  }
  std::uint8_t* open = ws_->col_open_.data() + c_begin;
  const float* lo = ws_->col_lo_.data() + c_begin;
  const float* hi = ws_->col_hi_.data() + c_begin;
  // Runs still open at the top end there (no step back down: never an object by that rule).
  std::uint8_t* to = open;  // reused: the decision each column starts the downward sweep with
  for (int c = 0; c < n; ++c) {
    const float extent = hi[c] - lo[c];
    to[c] = open[c] ? (extent >= min_length ? static_cast<std::uint8_t>(kGround) : obstacle)
                    : static_cast<std::uint8_t>(detail::kTentative);  // no open run: no tentative pixel is met
  }
  for (int r = 0; r < rows; ++r) runsDownRow(n, obstacle, res.labels.ptr<std::uint8_t>(r) + c_begin, to);
}

}  // namespace hfsd
