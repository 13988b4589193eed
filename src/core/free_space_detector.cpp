#include "hfsd/free_space_detector.hpp"
#include "simd.hpp"
#include "bands.hpp"
#include "height_histogram.hpp"
#include "normals_in_target.hpp"
#include "local_walk.hpp"
#include "ground_groups.hpp"
#include "shared_points.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

namespace hfsd {

FreeSpaceDetector::FreeSpaceDetector(const Params& params) { setParams(params); }

void FreeSpaceDetector::setParams(const Params& params) {
  validateParams(params);
  params_ = params;
}

const Result& FreeSpaceDetector::detect(const CloudView& cloud, const Eigen::Isometry3f& sensor_to_target) {
  if (!sensor_to_target.matrix().allFinite()) throw InvalidInput("sensor-to-target transform is not finite");
  Result& res = result_;
  StageTimer timer(res.stage_ms);
  buildRangeImage(cloud, params_, res.image);
  timer.lap("range_image");
  // Eq. 2-6: normals and heights in the target frame, one fused sweep (for the local method
  // with the distances and the ground height histogram too).
  const bool local = params_.method == Method::Local;
  const bool histogram = local && params_.ground_search > 0.0F;
  detail::HeightHistogram hist = detail::histogramFor(params_);
  if (histogram) {
    const std::size_t bands = static_cast<std::size_t>(params_.threads);
    hist_.assign(bands * detail::kHistogramCopies * hist.stride(), 0);
    hist.counts = hist_.data();
  }
  detail::computeNormalsInTarget(res.image, sensor_to_target, res.normal_z, res.has_normal, res.z_target,
                                 params_.keep_normals ? &res.normals : nullptr,
                                 local ? params_.stencil_range_ratio : 0.0F, local ? &dist_ : nullptr,
                                 params_.threads, histogram ? &hist : nullptr);
  if (!params_.keep_normals) res.normals.release();
  timer.lap("normals");
  res.labels.create(res.image.rows(), res.image.cols(), CV_8U);
  res.n_vertical = 0;
  res.mu_v = res.sigma_v = 0.0;
  switch (params_.method) {
    case Method::Paper: classifyPaper(); break;
    case Method::Local: classifyLocal(); break;
  }
  timer.lap("classify");
  labelPoints(sensor_to_target);
  timer.lap("point_labels");
  if (local) {
    classifySurface(cloud);
  } else {
    res.n_terrain = 0;
    res.reference_intensity = 0.0F;
  }
  timer.lap("surface");
  return res;
}

namespace {

// Eq. 7 for one row: kGround (a candidate: in V) where the pixel has a normal with
// |n_z| >= thr, kObstacle for the other valid pixels, kInvalid elsewhere. NaN (no normal)
// fails the test.
HFSD_SIMD_CLONES void paperVRow(const std::uint8_t* __restrict ok, const std::uint8_t* __restrict hn,
                                const float* __restrict nz, float thr, int cols, std::uint8_t* __restrict lab) {
  for (int c = 0; c < cols; ++c) {
    const bool in_v = (hn[c] != 0) & (std::abs(nz[c]) >= thr);
    lab[c] = !ok[c] ? static_cast<std::uint8_t>(kInvalid)
                    : in_v ? static_cast<std::uint8_t>(kGround) : static_cast<std::uint8_t>(kObstacle);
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
  for (int r = 0; r < rows; ++r) paperGRow(res.z_target.ptr<float>(r), res.mu_v, band, cols, res.labels.ptr<std::uint8_t>(r));
}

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
    const std::uint8_t t = mark_ground ? static_cast<std::uint8_t>(kGround)
                           : mark_obstacle ? obstacle
                                           : to[c];
    to[c] = t;
    lab[c] = (mark_ground | mark_obstacle) ? static_cast<std::uint8_t>(kGround) : l == detail::kTentative ? t : l;
  }
}

}  // namespace

namespace {

constexpr int kBlockShift = 4;             // blocks of 16 columns
constexpr int kBlockCols = 1 << kBlockShift;
constexpr int kWindowRows = 1;  // the consensus' and the shared points' window: rows either side
constexpr int kWindowCols = 4;  // and columns (the 360-degree seam wraps)
// Whether ground_z_'s margins wrap across the seam: the image is wide enough to wrap once.
constexpr bool seamWraps(int cols) { return cols >= 2 * kWindowCols + 1; }
constexpr int kConsensusChunk = 128;  // columns the consensus skips at once where none is an obstacle
                                      // or its window holds no ground (ground_groups.hpp)
constexpr int kConsensus = 3;   // ground pixels at its height that make an obstacle pixel ground
constexpr float kConsensusAbove = 0.10F;  // m above the neighbourhood's mean ground: higher is an object's
                                          // deck (a EUR pallet's is 0.144 m), never made ground by consensus
constexpr float kWallNormal = 0.5F;  // |n_z| below: a face (a curb's side), never made ground by the consensus
constexpr std::int32_t kBlockMinGround = 8;  // ground pixels the 3 x 3 blocks need for a mean
constexpr float kHeightScale = 1000.0F;    // block sums in integer mm: exact, in any order
constexpr float kHeightClamp = 1000.0F;    // m; |z| beyond (an absurd transform) is clamped first, so
                                           // 3 x 3 blocks of 16 sum within int32
constexpr float kFootRun = 0.13F;          // m; the pixel above a wall foot is this close in distance
constexpr float kFootRise = 0.03F;         // m; and at least this much higher
constexpr float kFootAbove = 0.01F;        // m; a wall foot is at least this far above the neighbourhood's
                                           // ground (a floor pixel in front of a box is not)
constexpr float kUpFraction = 0.5F;        // a pixel is made ground up to this fraction of neighbour_band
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

// The blocks' heights per column: n_blocks blocks, the last one `tail` columns wide.
HFSD_SIMD_CLONES void expandBlocks(int n_blocks, int tail, const float* __restrict ref, float* __restrict out) {
  for (int b = 0; b + 1 < n_blocks; ++b) {
    for (int j = 0; j < kBlockCols; ++j) out[b * kBlockCols + j] = ref[b];
  }
  for (int j = 0; j < tail; ++j) out[(n_blocks - 1) * kBlockCols + j] = ref[n_blocks - 1];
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
                          (zc - ref[j] <= kUpFraction * band ? 1.0F : 0.0F) *
                          std::max(flat_b, flat_a);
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
  col_z_.assign(cols, res.ground_height);
  col_d_.assign(cols, 0.0F);
  col_g_.assign(cols, 0.0F);
  col_run_.assign(cols, 0.0F);
  col_has_run_.assign(cols, 0);
  col_base_.assign(cols, res.ground_height);
  col_open_.resize(cols);
  col_lo_.resize(cols);
  col_hi_.resize(cols);
  col_flat_.resize(cols);
  const detail::LocalRule q{p.tight_tolerance, p.height_tolerance, p.tolerance_slope, p.local_normal_z_min,
                            p.step_height,     p.step_normal_z_min, p.reflection_depth,
                            p.reflection_depth > 0.0F ? 1.0F : 0.0F, p.height_noise,    p.max_gradient,
                            p.down_slope};
  const bool runs = p.min_step_surface > 0.0F;
  // Every column walks on its own: bands of columns are independent.
  // Bands of whole blocks of 16 columns: with neighbour_band, each band then sums its blocks
  // of the walk's ground heights.
  const bool neighbourhood = p.neighbour_band > 0.0F;
  const int nb = (cols + kBlockCols - 1) / kBlockCols;
  if (neighbourhood) {
    const std::size_t cells = static_cast<std::size_t>(rows) * static_cast<std::size_t>(nb);
    blk_sum_.resize(cells);
    blk_cnt_.resize(cells);
    blk_mm_.resize(static_cast<std::size_t>(cols));
    blk_flag_.resize(static_cast<std::size_t>(cols));
  }
  forBands(nb, p.threads, [&](int b0, int b1) {
    const int c0 = b0 * kBlockCols, c1 = std::min(b1 * kBlockCols, cols), n = c1 - c0;
    const int tail = n - (b1 - b0 - 1) * kBlockCols;
    if (runs) std::fill(col_open_.begin() + c0, col_open_.begin() + c1, 0);
    const detail::ColumnState state{col_z_.data() + c0,       col_d_.data() + c0,    col_run_.data() + c0,
                                    col_base_.data() + c0,    col_has_run_.data() + c0, col_open_.data() + c0,
                                    col_lo_.data() + c0,      col_hi_.data() + c0,      col_g_.data() + c0,
                                    col_flat_.data() + c0};
    for (int r = rows - 1; r >= 0; --r) {
      // The row's labels, and (with runs) the upward sweep of the step runs on them.
      detail::walkRow(q, n, dist_.ptr<float>(r) + c0, res.z_target.ptr<float>(r) + c0, res.normal_z.ptr<float>(r) + c0,
                      c0 > 0, c1 < cols, state, p.min_step_surface, res.labels.ptr<std::uint8_t>(r) + c0);
    }
    // With the neighbourhood, obstacles decided by a step run (a pallet top) keep a mark of
    // their own until it has run: it never makes them ground.
    if (runs) closeStepRuns(p.min_step_surface, c0, c1, neighbourhood ? detail::kRunObstacle : static_cast<std::uint8_t>(kObstacle));
    if (neighbourhood) {  // the band's block sums of the final labels (step runs decided)
      for (int r = 0; r < rows; ++r) {
        const std::size_t o = static_cast<std::size_t>(r) * nb + static_cast<std::size_t>(b0);
        groundMmRow(n, res.labels.ptr<std::uint8_t>(r) + c0, res.z_target.ptr<float>(r) + c0, blk_mm_.data() + c0,
                    blk_flag_.data() + c0);
        blockSumsRow(b1 - b0, tail, blk_mm_.data() + c0, blk_flag_.data() + c0, blk_sum_.data() + o,
                     blk_cnt_.data() + o);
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
  blk_ref_.resize(cells);
  ref_c_.resize(static_cast<std::size_t>(cols));
  if (edge_d_.size() != static_cast<std::size_t>(cols)) {  // an edge row: no return, labels kInvalid
    edge_d_.assign(static_cast<std::size_t>(cols), -1.0F);  // (never written: set when the size changes)
    edge_lab_.assign(static_cast<std::size_t>(cols), static_cast<std::uint8_t>(kInvalid));
  }
  // 3 x 3 means (rows x blocks cells): horizontal sums of three blocks (the seam wraps; with
  // fewer than three blocks every block of the row once), then three rows (where they exist).
  blk_hsum_.resize(cells);
  blk_hcnt_.resize(cells);
  blk_zero_.assign(static_cast<std::size_t>(nb), 0);
  row_has_ref_.resize(static_cast<std::size_t>(rows));
  for (int r = 0; r < rows; ++r) {
    const std::size_t o = static_cast<std::size_t>(r) * nb;
    threeBlocks(nb, blk_sum_.data() + o, blk_hsum_.data() + o);
    threeBlocks(nb, blk_cnt_.data() + o, blk_hcnt_.data() + o);
  }
  for (int r = 0; r < rows; ++r) {
    const std::size_t o = static_cast<std::size_t>(r) * nb;
    const std::int32_t* zero = blk_zero_.data();
    const bool above = r > 0, below = r + 1 < rows;
    row_has_ref_[static_cast<std::size_t>(r)] = blockMeans(nb, above ? blk_hsum_.data() + o - nb : zero, blk_hsum_.data() + o,
               below ? blk_hsum_.data() + o + nb : zero, above ? blk_hcnt_.data() + o - nb : zero,
               blk_hcnt_.data() + o, below ? blk_hcnt_.data() + o + nb : zero, blk_ref_.data() + o);
  }
  // Relabel, bands of columns (whole blocks), each from the top row down.
  forBands(nb, p.threads, [&](int b0, int b1) {
    const int c0 = b0 * kBlockCols, c1 = std::min(b1 * kBlockCols, cols), n = c1 - c0;
    const float* edge_d = edge_d_.data() + c0;
    float* ref_c = ref_c_.data() + c0;  // this band's columns
    for (int r = 0; r < rows; ++r) {
      if (row_has_ref_[static_cast<std::size_t>(r)] == 0) {  // no block of the row has a mean: nothing changes
        runObstaclesRow(n, res.labels.ptr<std::uint8_t>(r) + c0);
        continue;
      }
      const bool below = r + 1 < rows, above = r > 0;
      const NeighbourhoodRow q{p.neighbour_band,
                               p.height_noise,
                               p.max_gradient,
                               res.z_target.ptr<float>(r) + c0,
                               dist_.ptr<float>(r) + c0,
                               below ? res.z_target.ptr<float>(r + 1) + c0 : edge_d,
                               below ? dist_.ptr<float>(r + 1) + c0 : edge_d,
                               above ? res.z_target.ptr<float>(r - 1) + c0 : edge_d,
                               above ? dist_.ptr<float>(r - 1) + c0 : edge_d,
                               above ? res.labels.ptr<std::uint8_t>(r - 1) + c0 : edge_lab_.data() + c0,
                               res.labels.ptr<std::uint8_t>(r) + c0};
      expandBlocks(b1 - b0, n - (b1 - b0 - 1) * kBlockCols, blk_ref_.data() + static_cast<std::size_t>(r) * nb + b0,
                   ref_c);
      neighbourhoodRow(q, n, ref_c);
    }
  });
}

namespace {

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
                                   const float* __restrict g1, const float* __restrict g2, std::uint8_t* __restrict lab) {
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
  ground_z_.create(rows, cols + 2 * m, CV_32F);
  const bool wraps = seamWraps(cols);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  forBands(rows, params_.threads, [&](int r0, int r1) {
    for (int r = r0; r < r1; ++r) {
      float* g = ground_z_.ptr<float>(r) + m;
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
  ground_group_.resize(static_cast<std::size_t>(rows) * static_cast<std::size_t>(detail::groundGroupCount(cols)));
  detail::groundGroups(res.labels.ptr<std::uint8_t>(), res.labels.step, rows, cols, ground_group_.data());
  const bool wraps = seamWraps(cols);
  if (nan_row_.size() != static_cast<std::size_t>(cols + 2 * kWindowCols)) {
    nan_row_.assign(static_cast<std::size_t>(cols + 2 * kWindowCols), std::numeric_limits<float>::quiet_NaN());
  }
  const float tol = params_.tight_tolerance, up_to = kConsensusAbove;
  const int nb = (cols + kBlockCols - 1) / kBlockCols;
  forBands(nb, params_.threads, [&](int b0, int b1) {  // whole blocks: ref_c_ holds a band's columns
    const int c0 = b0 * kBlockCols, c1 = std::min(b1 * kBlockCols, cols), n = c1 - c0;
    float* ref_c = ref_c_.data() + c0;
    for (int r = rows - 1; r >= 0; --r) {
      expandBlocks(b1 - b0, n - (b1 - b0 - 1) * kBlockCols, blk_ref_.data() + static_cast<std::size_t>(r) * nb + b0,
                   ref_c);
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
        if (!detail::windowHasGround(ground_group_.data(), rows, cols, wraps, kWindowCols, r, o, m)) continue;
        consensusRow(m, tol, up_to, ref_c + k, res.z_target.ptr<float>(r) + o, dist_.ptr<float>(r) + o,
                     res.normal_z.ptr<float>(r) + o, up ? res.z_target.ptr<float>(r - 1) + o : edge_d_.data() + o,
                     up ? dist_.ptr<float>(r - 1) + o : edge_d_.data() + o,
                     up ? res.labels.ptr<std::uint8_t>(r - 1) + o : edge_lab_.data() + o,
                     (up ? ground_z_.ptr<float>(r - 1) : nan_row_.data()) + o, ground_z_.ptr<float>(r) + o,
                     (down ? ground_z_.ptr<float>(r + 1) : nan_row_.data()) + o, lab + k);
      }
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
  std::uint32_t* hist = hist_.data();
  const std::size_t copies = hist_.size() / stride;  // bands x kHistogramCopies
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
  if (std::none_of(col_has_run_.begin() + c_begin, col_has_run_.begin() + c_end, [](std::uint8_t h) { return h; })) {
    return;  // no column of this band stepped up: nothing tentative, nothing closing a run
  }
  std::uint8_t* open = col_open_.data() + c_begin;
  const float* lo = col_lo_.data() + c_begin;
  const float* hi = col_hi_.data() + c_begin;
  // Runs still open at the top end there (no step back down: never an object by that rule).
  std::uint8_t* to = open;  // reused: the decision each column starts the downward sweep with
  for (int c = 0; c < n; ++c) {
    const float extent = hi[c] - lo[c];
    to[c] = open[c] ? (extent >= min_length ? static_cast<std::uint8_t>(kGround) : obstacle)
                    : static_cast<std::uint8_t>(detail::kTentative);  // no open run: no tentative pixel is met
  }
  for (int r = 0; r < rows; ++r) runsDownRow(n, obstacle, res.labels.ptr<std::uint8_t>(r) + c_begin, to);
}

namespace {

HFSD_SIMD_CLONES void pointLabels(const std::int32_t* __restrict pix, const std::uint8_t* __restrict lab,
                                  std::uint8_t* __restrict out, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = pix[i] < 0 ? static_cast<std::uint8_t>(kInvalid) : lab[pix[i]];
}

HFSD_SIMD_CLONES void countLabels(const std::uint8_t* __restrict labels, std::size_t n, std::size_t& ground,
                                  std::size_t& obstacle) {
  std::uint32_t g = 0, o = 0;  // 32-bit lanes: n < 2^31 (a validated cloud)
  for (std::size_t i = 0; i < n; ++i) {
    g += labels[i] == kGround;
    o += labels[i] == kObstacle;
  }
  ground = g;
  obstacle = o;
}

}  // namespace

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
      near |= (std::abs(h - w3.up[j]) <= q.tol) | (std::abs(h - w3.mid[j]) <= q.tol) | (std::abs(h - w3.down[j]) <= q.tol);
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
  const detail::SharedWindow w{res.image.shared.data(),
                               res.image.point_pixel.data(),
                               ground_z_.ptr<float>(0),
                               ground_z_.step1(),
                               res.image.rows(),
                               res.image.cols(),
                               {zrow(0), zrow(1), zrow(2), zrow(3)},
                               params_.tight_tolerance,
                               res.point_labels.data()};
  return detail::promoteShared(w, begin, end, detail::SimdPath::Fastest);
}

void FreeSpaceDetector::labelPoints(const Eigen::Isometry3f& sensor_to_target) {
  Result& res = result_;
  const auto& pix = res.image.point_pixel;
  res.point_labels.resize(pix.size());
  res.n_points = pix.size();
  res.n_ground = res.n_obstacle = 0;
  const std::uint8_t* lab = res.labels.ptr<std::uint8_t>();
  std::uint8_t* out = res.point_labels.data();
  const bool identity = res.image.identity;
  const bool shared = res.image.projected && params_.method == Method::Local;
  if (shared) groundHeightsPadded();  // of the final labels
  const std::int32_t* P = pix.data();
  std::atomic<std::size_t> n_ground{0}, n_obstacle{0};
  // Bands of points (at most 2^31 points: CloudView's width * height of a validated cloud).
  forBands(static_cast<int>(pix.size()), params_.threads, [&](int i0, int i1) {
    const std::size_t a = static_cast<std::size_t>(i0), b = static_cast<std::size_t>(i1);
    if (identity) {
      // The cloud is the image and invalid pixels are labelled kInvalid: a plain copy.
      std::memcpy(out + a, lab + a, b - a);
    } else {
      pointLabels(P + a, lab, out + a, b - a);
    }
    std::size_t g = 0, o = 0;
    countLabels(out + a, b - a, g, o);
    n_ground += g;
    n_obstacle += o;
  });
  if (shared) {
    std::atomic<std::size_t> promoted{0};
    forBands(static_cast<int>(res.image.n_shared), params_.threads,
             [&](int k0, int k1) { promoted += promoteSharedPoints(sensor_to_target, k0, k1); });
    n_ground += promoted;
    n_obstacle -= promoted;
  }
  res.n_ground = n_ground;
  res.n_obstacle = n_obstacle;
  res.n_invalid = res.n_points - n_ground - n_obstacle;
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
