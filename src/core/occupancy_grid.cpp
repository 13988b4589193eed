#include "hfsd/occupancy_grid.hpp"
#include "hfsd/param_table.hpp"
#include "grid_rays.hpp"
#include "simd.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hfsd {

namespace {

constexpr int kMaxCellsPerSide = 4000;  // 16 M cells: 400 m at 0.1 m

// Continuous ground between two consecutive ground returns of a column (drop_height > 0): the
// height change within kDownNoise + kDownSlope per m of the gap down (the local walk's
// tight_tolerance and default down_slope), within drop_height + kUpSlope per m up (its
// max_gradient: a curb up is no drop), and the gap at most kGapFactor times the gap the next
// beam would leave on level ground at the first return's height, + kGapMargin. The factor
// leaves room for a ramp down (a 10 % ramp doubles the level gap where the beam falls at 20 %).
constexpr float kDownNoise = 0.05F, kDownSlope = 0.12F, kUpSlope = 0.35F;
constexpr float kGapFactor = 3.0F, kGapMargin = 0.30F;

// Rank of a cell value for fusion: unknown < free < occupied. Grids from elsewhere may hold
// probabilities: 50 and above count as occupied, 0-49 as free.
inline int rank(std::int8_t v) { return v >= 50 ? 2 : v >= 0 ? 1 : 0; }
constexpr std::int8_t kByRank[3] = {kCellUnknown, kCellFree, kCellOccupied};

struct PlaneTransform {
  float r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz, sx, sy;
  float ox, oy, inv, W, H;  // grid origin, cells per m, cells per side
  std::int32_t gw;
};

// The step from ground return P to the point C of the same column, both grid frame, the
// sensor over (sx, sy). `cross`: the nearest horizontal distance from the sensor at which a
// beam of the column after P (any valid return, C's included) passed P's height, infinite
// when none went down. `gap`: the horizontal length |PC|; `band`: how far beyond P (along PC)
// that beam passed P's height, at most `gap` (the ground of P ended before it when C lies
// below it).
struct Step {
  bool continuous = true;
  float gap = 0.0F, band = 0.0F;
};
inline Step judgeStep(float px, float py, float pz, float cx, float cy, float cz, float cross, float sx, float sy,
                      float drop_height) {
  Step st;
  const float dx = cx - px, dy = cy - py;
  st.gap = std::sqrt(dx * dx + dy * dy);
  if (!(st.gap > kGapMargin)) return st;  // short steps are continuous (and NaN-safe)
  const float dz = cz - pz;
  const bool slope_ok = dz <= drop_height + kUpSlope * st.gap && dz >= -(kDownNoise + kDownSlope * st.gap);
  const float pd = std::sqrt((px - sx) * (px - sx) + (py - sy) * (py - sy));
  const float level = std::max(cross - pd, 0.0F);                   // the level-ground gap of the next beam
  const bool gap_ok = !(st.gap > kGapFactor * level + kGapMargin);  // infinite level: no bound
  st.band = std::min(level, st.gap);
  st.continuous = slope_ok && gap_ok;
  return st;
}

}  // namespace

std::string checkGridParams(const GridParams& p) {
  // Each row's range is the parameter table's; here what one row's range cannot say.
  const std::string range = checkGridRanges(p);
  if (!range.empty()) return range;
  if (p.size / p.resolution > static_cast<float>(kMaxCellsPerSide)) {
    return "grid_size / grid_resolution = " + std::to_string(p.size / p.resolution) + " cells per side > " +
           std::to_string(kMaxCellsPerSide);
  }
  if (!(p.min_height < p.max_height)) {
    return "grid_min_height " + std::to_string(p.min_height) + " must be < grid_max_height " +
           std::to_string(p.max_height);
  }
  return "";
}

const char* toString(GridParams::Terrain t) {
  switch (t) {
    case GridParams::Terrain::Free: return "free";
    case GridParams::Terrain::Cost: return "cost";
    case GridParams::Terrain::NotFree: return "not_free";
  }
  return "?";
}

GridParams::Terrain parseGridTerrain(const std::string& s) {
  if (s == "free") return GridParams::Terrain::Free;
  if (s == "cost") return GridParams::Terrain::Cost;
  if (s == "not_free") return GridParams::Terrain::NotFree;
  throw InvalidInput("unknown grid_terrain '" + s + "' (known: free, cost, not_free)");
}

bool FreeSpaceGrid::cellOf(float x, float y, int& ix, int& iy) const {
  if (resolution <= 0.0F) return false;
  const float u = (x - origin.x()) / resolution, v = (y - origin.y()) / resolution;
  if (!(u >= 0.0F && v >= 0.0F && u < static_cast<float>(width) && v < static_cast<float>(height))) return false;
  ix = std::min(static_cast<int>(u), width - 1);
  iy = std::min(static_cast<int>(v), height - 1);
  return true;
}

std::int8_t FreeSpaceGrid::at(float x, float y) const {
  int ix = 0, iy = 0;
  if (!cellOf(x, y, ix, iy)) return kCellUnknown;
  return data[static_cast<std::size_t>(iy) * static_cast<std::size_t>(width) + static_cast<std::size_t>(ix)];
}

void resetGrid(const GridParams& params, const Eigen::Vector2f& centre, FreeSpaceGrid& grid) {
  const std::string problem = checkGridParams(params);
  if (!problem.empty()) throw InvalidInput(problem);
  const float res = params.resolution;
  const int n = std::max(1, static_cast<int>(std::ceil(params.size / res - 1e-3F)));
  const float half = 0.5F * static_cast<float>(n) * res;
  // Cell borders on multiples of the resolution: a world-fixed grid keeps its cells.
  grid.origin =
      Eigen::Vector2f(std::round((centre.x() - half) / res) * res, std::round((centre.y() - half) / res) * res);
  grid.width = grid.height = n;
  grid.resolution = res;
  grid.data.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), kCellUnknown);
}

OccupancyGridBuilder::OccupancyGridBuilder(const GridParams& params) { setParams(params); }

void OccupancyGridBuilder::setParams(const GridParams& params) {
  const std::string problem = checkGridParams(params);
  if (!problem.empty()) throw InvalidInput(problem);
  params_ = params;
}

OccupancyGridBuilder::RayScratch::RayScratch()
    : caster(std::make_unique<detail::RayCaster>()), terrain(std::make_unique<detail::RayCaster>()) {}
OccupancyGridBuilder::RayScratch::~RayScratch() = default;
OccupancyGridBuilder::RayScratch::RayScratch(const RayScratch&)
    : caster(std::make_unique<detail::RayCaster>()), terrain(std::make_unique<detail::RayCaster>()) {}
OccupancyGridBuilder::RayScratch& OccupancyGridBuilder::RayScratch::operator=(const RayScratch&) { return *this; }

namespace {

// Bits of row_flags_ (bandRow) and row_special_ (decideRow).
constexpr std::int32_t kInBand = 1, kLowObstacle = 2;
constexpr std::int32_t kGroundDrop = 1, kObstacleDrop = 2;

// judgeStep's verdict alone, branch-free (the same operations), `pd` the horizontal distance
// of P from the sensor (judgeStep's own square root, kept per column): for the row kernels.
inline bool continuousStep(float px, float py, float pz, float cx, float cy, float cz, float cross, float pd,
                           float drop_height) {
  const float dx = cx - px, dy = cy - py;
  const float gap = std::sqrt(dx * dx + dy * dy);
  const float dz = cz - pz;
  const bool slope_ok = (dz <= drop_height + kUpSlope * gap) & (dz >= -(kDownNoise + kDownSlope * gap));
  const float a = cross - pd;
  const float level = a < 0.0F ? 0.0F : a;  // std::max(a, 0.0F)
  const bool gap_ok = !(gap > kGapFactor * level + kGapMargin);
  return (!(gap > kGapMargin)) | (slope_ok & gap_ok);
}

inline bool finite(float x) { return std::abs(x) <= std::numeric_limits<float>::max(); }

// A row's pixels on their own (no column's neighbour): grid-frame x/y/z, squared horizontal
// distance from the sensor and its root, cell (-1 outside) and cell row (the cell units are
// not kept: the ray casting takes the segments in metres and converts them alike). With
// drops, every valid return after a column's last ground return: the column's last ground
// height before its first ground return, how far the next beam went before it passed that
// height, the first return after it. Obstacle pixels in the height band (their blocking
// distance, else infinity), those far below the last ground return (drop candidates); the
// columns' last ground height. Returns whether any pixel is ground or such a candidate.
struct PixelConst {
  float ground_height, lo, hi, drop;
  bool drops;
};
HFSD_SIMD_CLONES void transformRow(const PlaneTransform& q, int n, const float* __restrict X, const float* __restrict Y,
                                   const float* __restrict Z, float* __restrict gx, float* __restrict gy,
                                   float* __restrict gz, float* __restrict d2, float* __restrict sq,
                                   std::int32_t* __restrict IV, std::int32_t* __restrict cell) {
  const float r00 = q.r00, r01 = q.r01, r02 = q.r02, r10 = q.r10, r11 = q.r11, r12 = q.r12;
  const float r20 = q.r20, r21 = q.r21, r22 = q.r22, tx = q.tx, ty = q.ty, tz = q.tz, sx = q.sx, sy = q.sy;
  const float ox = q.ox, oy = q.oy, inv = q.inv, W = q.W, H = q.H;
  const std::int32_t gw = q.gw;
  for (int c = 0; c < n; ++c) {
    const float x = r00 * X[c] + r01 * Y[c] + r02 * Z[c] + tx;
    const float y = r10 * X[c] + r11 * Y[c] + r12 * Z[c] + ty;
    gx[c] = x;
    gy[c] = y;
    gz[c] = r20 * X[c] + r21 * Y[c] + r22 * Z[c] + tz;
    const float dd = (x - sx) * (x - sx) + (y - sy) * (y - sy);
    d2[c] = dd;
    sq[c] = std::sqrt(dd);
    const float u = (x - ox) * inv, v = (y - oy) * inv;
    const bool in = (u >= 0.0F) & (v >= 0.0F) & (u < W) & (v < H);
    const std::int32_t iu = static_cast<std::int32_t>(in ? u : 0.0F), iv = static_cast<std::int32_t>(in ? v : 0.0F);
    IV[c] = iv;
    cell[c] = in ? iv * gw + iu : -1;
  }
}

HFSD_SIMD_CLONES int stateRow(const PixelConst& k, float sz, int n, const float* __restrict zt,
                              const std::uint8_t* __restrict valid, const std::uint8_t* __restrict lab,
                              const float* __restrict gx, const float* __restrict gy, const float* __restrict gz,
                              const float* __restrict d2, const float* __restrict sq, float* __restrict m,
                              std::int32_t* __restrict flags, float* __restrict pz, float* __restrict cross,
                              float* __restrict fx, float* __restrict fy, float* __restrict fz,
                              float* __restrict ground_z) {
  const float gh = k.ground_height, lo = k.lo, hi = k.hi, drop = k.drop;
  const int drops = k.drops ? 1 : 0;
  const float inf = std::numeric_limits<float>::infinity();
  int any = 0;
  for (int c = 0; c < n; ++c) {
    const float z = gz[c];
    // the drop state
    const bool ok = (valid[c] != 0) & (drops != 0);
    const float p0 = pz[c];
    const float p = (ok & !(p0 == p0)) ? gh + (z - zt[c]) : p0;
    pz[c] = p;
    const float hc = sz - z;
    const float cand = sq[c] * (sz - p) / hc;
    const float cr = cross[c];
    cross[c] = (ok & (hc > 1e-3F) & (cand < cr)) ? cand : cr;  // std::min(cross, cand)
    const bool first = ok & !(fz[c] == fz[c]);
    fx[c] = first ? gx[c] : fx[c];
    fy[c] = first ? gy[c] : fy[c];
    fz[c] = first ? z : fz[c];
    // the band
    const bool iso = lab[c] == kObstacle, isg = lab[c] == kGround;
    const float g = ground_z[c];
    const float h = zt[c] - g;
    const bool inb = (h >= lo) & (h <= hi);
    m[c] = (iso & inb) ? d2[c] : inf;
    const bool low = (drops != 0) & iso & !inb & (h < -drop) & (p - z > drop);
    flags[c] = ((iso & inb) ? kInBand : 0) | (low ? kLowObstacle : 0);
    ground_z[c] = isg ? zt[c] : g;
    any |= (isg | low) ? 1 : 0;
  }
  return any;
}

// The block each pixel of the row sees, walked in column order as the columns' obstacles
// (each blocks its column and both neighbours, the seam wraps) come: the columns' block from
// the rows below and the row's obstacles in earlier columns (c - 1; for the last column
// column 0 too). Then the block the next row starts from: all of the row's obstacles, except
// that a ground pixel beyond the block seen over (see_over) starts its column afresh, with
// only the later columns' obstacles. Columns 0 .. n - 1 of pointers into the row's inner
// columns (m[-1] and m[n] are read).
HFSD_SIMD_CLONES void blockInner(int n, const float* __restrict m, const std::uint8_t* __restrict lab,
                                 const float* __restrict d2, float* __restrict block, float* __restrict seen,
                                 std::int32_t* __restrict behind, bool see_over) {
  const float inf = std::numeric_limits<float>::infinity();
  for (int c = 0; c < n; ++c) {
    const float b = block[c];
    const float e = m[c - 1] < b ? m[c - 1] : b;
    const bool beh = (lab[c] == kGround) & !(d2[c] < e);
    float nb = e;
    nb = m[c] < nb ? m[c] : nb;
    nb = m[c + 1] < nb ? m[c + 1] : nb;
    const float rb = m[c + 1] < inf ? m[c + 1] : inf;
    block[c] = (beh & see_over) ? rb : nb;
    seen[c] = e;
    behind[c] = beh ? 1 : 0;
  }
}

// The same for one column by the rule itself (the first and last column, any row length):
// what it sees (blockSeen), then the block of the next row (blockNext, from the same block).
void blockSeen(int c, int n, const float* m, const std::uint8_t* lab, const float* d2, const float* block, float* seen,
               std::int32_t* behind) {
  const int a1 = (c + n - 1) % n, a2 = (c + 1) % n;
  float e = block[c];
  for (const int a : {a1, a2}) {
    if (a < c) e = m[a] < e ? m[a] : e;
  }
  seen[c] = e;
  behind[c] = (lab[c] == kGround && !(d2[c] < e)) ? 1 : 0;
}
void blockNext(int c, int n, const float* m, const std::int32_t* behind, float* block, bool see_over) {
  const int a1 = (c + n - 1) % n, a2 = (c + 1) % n;
  float nb = block[c];
  for (const int a : {a1, c, a2}) nb = m[a] < nb ? m[a] : nb;
  float rb = std::numeric_limits<float>::infinity();
  for (const int a : {a1, a2}) {
    if (a > c) rb = m[a] < rb ? m[a] : rb;
  }
  block[c] = (behind[c] && see_over) ? rb : nb;
}

// The float tests of the walk for each pixel of the row (bits of `tests`): the step from the
// column's last ground return to it continuous (kStepOk; kStepFirstOk: with the first return
// after that ground return too, as a ground pixel's), the column has a last ground height
// (kJudged, with drops), the segment to it is finite (kFinite), it lies more than drop below
// that height (kBelow), nearer than the block it sees (kNearer).
constexpr std::int32_t kStepOk = 1, kStepFirstOk = 2, kJudged = 4, kFinite = 8, kBelow = 16, kNearer = 32;
constexpr std::int32_t kNeedFirst = 64;  // kStepFirstOk waits for the first return's own step (scalar)
HFSD_SIMD_CLONES int testRow(int n, const float* __restrict px, const float* __restrict py, const float* __restrict pz,
                             const float* __restrict pd, const float* __restrict gx, const float* __restrict gy,
                             const float* __restrict gz, const float* __restrict cross, const float* __restrict fz,
                             const float* __restrict d2, const float* __restrict seen, std::int32_t* __restrict tests,
                             float drop, bool drops) {
  int any = 0;
  for (int c = 0; c < n; ++c) {
    const float p = pz[c];
    const bool c1 = continuousStep(px[c], py[c], p, gx[c], gy[c], gz[c], cross[c], pd[c], drop);
    const bool need_first = c1 & (p - gz[c] > drop) & (fz[c] < p - drop);
    const bool c2 = c1 & !need_first;
    const bool judged = drops & (p == p);
    const bool fin = finite(px[c]) & finite(py[c]) & finite(gx[c]) & finite(gy[c]);
    tests[c] = (c1 ? kStepOk : 0) | (c2 ? kStepFirstOk : 0) | (judged ? kJudged : 0) | (fin ? kFinite : 0) |
               ((p - gz[c] > drop) ? kBelow : 0) | ((d2[c] < seen[c]) ? kNearer : 0) | (need_first ? kNeedFirst : 0);
    any |= need_first ? 1 : 0;
  }
  return any;
}

// Cells marked by a row's in-band obstacles alone (a chunk without ground pixels or drop
// candidates: decideRow's marks there).
HFSD_SIMD_CLONES void occupiedRow(int n, std::int32_t n_cells, const std::int32_t* __restrict flags,
                                  const std::int32_t* __restrict cell, std::int32_t* __restrict mark) {
  for (int c = 0; c < n; ++c) mark[c] = ((flags[c] & kInBand) != 0 && cell[c] >= 0) ? n_cells + 1 + cell[c] : n_cells;
}

struct DecideConst {
  std::int32_t gw, n_cells;
  float drop;
  bool drops, see_over;
};

// What the walk does with each pixel of the row: the segment to free (seg), the one cell to
// mark (mark: a free cell, n_cells + 1 + an occupied one, n_cells nothing), the drop checks
// left to the scalar code (special). Returns whether any pixel has one.
HFSD_SIMD_CLONES int decideRow(int n, const DecideConst& k, const std::uint8_t* __restrict lab,
                               const std::int32_t* __restrict behind, const std::int32_t* __restrict flags,
                               const std::int32_t* __restrict tests, const std::int32_t* __restrict cell,
                               const std::int32_t* __restrict iv, const std::int32_t* __restrict last_cell,
                               const std::int32_t* __restrict last_iv, const std::int32_t* __restrict last_row,
                               const std::int32_t* __restrict edge_done, std::int32_t* __restrict seg,
                               std::int32_t* __restrict mark, std::int32_t* __restrict special) {
  const std::int32_t gw = k.gw, n_cells = k.n_cells;
  const int see_over = k.see_over ? 1 : 0;
  int any = 0;
  // (0/1 ints throughout, comparisons as selects: one lane width, so the loop vectorises)
  for (int c = 0; c < n; ++c) {
    const int isg = lab[c] == kGround ? 1 : 0;
    const int beh = behind[c] != 0 ? 1 : 0;
    const int gproc = isg & ((beh & (see_over ^ 1)) ^ 1);
    const std::int32_t ce = cell[c], la = last_cell[c];
    const int inside = ce >= 0 ? 1 : 0;
    const int d = ce - la;
    const int same_row = iv[c] == last_iv[c] ? 1 : 0;
    const int step = d == 0 || d == gw || d == -gw ? 1 : (d == 1 || d == -1) ? same_row : 0;
    const int nbr = inside & (la >= 0 ? 1 : 0) & step;
    const int t = tests[c];
    const int c1 = t & kStepOk, cf = (t >> 1) & 1, judged = (t >> 2) & 1, fin = (t >> 3) & 1;
    const int below = (t >> 4) & 1, nearer = (t >> 5) & 1;
    const int fresh = gproc & (beh ^ 1) & (nbr ^ 1);
    const int s = fresh & ((judged ^ 1) | cf) & fin;
    const int own = gproc & inside & (beh | nbr | (fresh & judged & (cf ^ 1)));
    const int open = (edge_done[c] == 0 ? 1 : 0) & (last_row[c] >= 0 ? 1 : 0);
    const int spg = fresh & judged & (cf ^ 1) & open & below;
    const int spo = ((flags[c] >> 1) & 1) & open & nearer & (c1 ^ 1);
    const int occ = (flags[c] & kInBand) & inside;
    seg[c] = (s);
    mark[c] = own ? ce : occ ? n_cells + 1 + ce : n_cells;
    const int sp = spg * kGroundDrop | spo * kObstacleDrop;
    special[c] = (sp);
    any |= sp;
  }
  return any;
}

// The columns whose ground pixel the walk took: it is their last ground return now.
HFSD_SIMD_CLONES void updateRow(int n, std::int32_t r, const std::uint8_t* __restrict lab,
                                const std::int32_t* __restrict behind, bool see_over, const float* __restrict gx,
                                const float* __restrict gy, const float* __restrict gz,
                                const std::int32_t* __restrict cell, const std::int32_t* __restrict iv,
                                float* __restrict px, float* __restrict py, float* __restrict pz,
                                std::int32_t* __restrict last_cell, std::int32_t* __restrict last_iv,
                                std::int32_t* __restrict last_row, std::int32_t* __restrict edge_done,
                                float* __restrict cross, float* __restrict fz, const float* __restrict sq,
                                float* __restrict pd) {
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int c = 0; c < n; ++c) {
    const bool t = (lab[c] == kGround) & !((behind[c] != 0) & !see_over);
    px[c] = t ? gx[c] : px[c];
    py[c] = t ? gy[c] : py[c];
    pz[c] = t ? gz[c] : pz[c];
    last_cell[c] = t ? cell[c] : last_cell[c];
    last_iv[c] = t ? iv[c] : last_iv[c];
    last_row[c] = t ? r : last_row[c];
    edge_done[c] = t ? 0 : edge_done[c];
    cross[c] = t ? inf : cross[c];
    fz[c] = t ? nan : fz[c];
    pd[c] = t ? sq[c] : pd[c];
  }
}

// Cell values from the marks: occupied wins over free, free over unknown.
HFSD_SIMD_CLONES void cellsFromMarks(std::size_t n, const std::uint8_t* __restrict free_mark,
                                     const std::uint8_t* __restrict occ_mark, std::int8_t* __restrict out) {
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = occ_mark[i] ? kCellOccupied : free_mark[i] ? kCellFree : kCellUnknown;
  }
}

}  // namespace

const FreeSpaceGrid& OccupancyGridBuilder::build(const Result& res, const Eigen::Isometry3f& sensor_to_grid,
                                                 const Eigen::Vector2f& centre) {
  if (!sensor_to_grid.matrix().allFinite()) throw InvalidInput("sensor-to-grid transform is not finite");
  if (!centre.allFinite()) throw InvalidInput("grid centre is not finite");
  StageTimer timer(stage_ms_);
  resetGrid(params_, centre, grid_);

  const RangeImage& img = res.image;
  const int rows = img.rows(), cols = img.cols();
  if (rows == 0 || cols == 0) return grid_;
  if (res.labels.rows != rows || res.labels.cols != cols || res.z_target.rows != rows || res.z_target.cols != cols) {
    throw InvalidInput("result images do not match the range image");
  }
  const bool split = clearStage(res, sensor_to_grid);
  timer.lap("clear");
  walkStage(res, sensor_to_grid, split);
  const double rays_ms = rays_.caster->ms();
  timer.lap("walk", rays_ms);
  stage_ms_.add("rays", rays_ms);
  cellStage(split);
  timer.lap("cells");
  return grid_;
}

// build()'s stages, in order. Clear: the walk's labels (kTerrain as kGround), the marks,
// the column and row state; returns whether freed cells are split by their surface.
bool OccupancyGridBuilder::clearStage(const Result& res, const Eigen::Isometry3f& sensor_to_grid) {
  const int rows = res.image.rows(), cols = res.image.cols();
  // The walk sees both ground labels as kGround; the surface only decides what a freed cell
  // becomes (GridParams::terrain).
  bool any_terrain = false;
  ground_labels_.create(rows, cols, CV_8U);
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* l = res.labels.ptr<std::uint8_t>(r);
    std::uint8_t* g = ground_labels_.ptr<std::uint8_t>(r);
    std::uint8_t t = 0;
    for (int c = 0; c < cols; ++c) {
      t |= l[c] == kTerrain;
      g[c] = l[c] == kTerrain ? static_cast<std::uint8_t>(kGround) : l[c];
    }
    any_terrain |= t != 0;
  }
  const bool split = any_terrain && params_.terrain != GridParams::Terrain::Free;
  const std::size_t n_cells = grid_.data.size();
  marks_.assign(2 * n_cells + 2, 0);
  if (split) terr_mark_.assign(n_cells + 1, 0);
  std::uint8_t* const free_mark = marks_.data();
  const Eigen::Vector3f& t = sensor_to_grid.translation();
  const float sx = t.x(), sy = t.y();  // the sensor's cell: where every column's beams start
  const bool drops = params_.drop_height > 0.0F;
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::size_t nc = static_cast<std::size_t>(cols);
  col_ground_z_.assign(nc, res.ground_height);
  col_block_.assign(nc, inf);
  col_px_.assign(nc, sx);
  col_py_.assign(nc, sy);
  col_pz_.assign(nc, nan);   // no ground return yet
  col_cell_.assign(nc, -2);  // no cell freed yet (-1: outside)
  col_iv_.assign(nc, -1);
  col_row_.assign(nc, -1);
  col_edge_.assign(nc, 0);
  col_cross_.assign(nc, inf);
  col_pd_.assign(nc, 0.0F);  // the sensor's own distance
  col_first_x_.resize(nc);
  col_first_y_.resize(nc);
  col_first_z_.assign(nc, nan);
  for (std::vector<float>* v : {&row_gx_, &row_gy_, &row_gz_, &row_d2_, &row_sq_, &row_m_, &row_blk_}) {
    v->resize(nc);
  }
  for (std::vector<std::int32_t>* v : {&row_cell_, &row_iv_, &row_mark_}) v->resize(nc);
  for (std::vector<std::int32_t>* v : {&row_flags_, &row_cont_, &row_seg_, &row_special_, &row_behind_}) {
    v->resize(nc);
  }
  edges_.clear();
  if (drops && edges_.capacity() < 2 * nc) edges_.reserve(2 * nc);
  rays_.caster->reset(grid_.width, grid_.height, free_mark);
  if (split) {
    rays_.terrain->reset(grid_.width, grid_.height, terr_mark_.data());
    row_terr_seg_.resize(nc);
  }
  return split;
}

// The ground of column c ended in a drop before the point (x, y, z): the cells from the
// column's last ground return to where the point's beam passed its height are occupied.
// (sx, sy): the sensor's cell.
void OccupancyGridBuilder::markDrop(int c, float x, float y, float z, float sx, float sy) {
  float* const px = col_px_.data();
  float* const py = col_py_.data();
  float* const pz = col_pz_.data();
  const float ox = grid_.origin.x(), oy = grid_.origin.y(), inv = 1.0F / grid_.resolution;
  std::uint8_t* const occ_mark = marks_.data() + grid_.data.size() + 1;
  const Step st = judgeStep(px[c], py[c], pz[c], x, y, z, col_cross_[c], sx, sy, params_.drop_height);
  col_edge_[c] = 1;
  const float f = st.gap > 0.0F ? st.band / st.gap : 0.0F;
  const float x0 = px[c], y0 = py[c], x1 = px[c] + f * (x - px[c]), y1 = py[c] + f * (y - py[c]);
  if (std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1)) {
    detail::traceSegment((x0 - ox) * inv, (y0 - oy) * inv, (x1 - ox) * inv, (y1 - oy) * inv, grid_.width, grid_.height,
                         occ_mark);
  }
  DropEdge e;
  e.row = col_row_[c];
  e.col = c;
  e.point = Eigen::Vector3f(px[c], py[c], pz[c]);
  e.depth = pz[c] - z;
  edges_.push_back(e);
}

// The column walk, row by row, with the ray casting.
void OccupancyGridBuilder::walkStage(const Result& res, const Eigen::Isometry3f& sensor_to_grid, bool split) {
  const RangeImage& img = res.image;
  const int rows = img.rows(), cols = img.cols();
  const std::size_t n_cells = grid_.data.size();
  const Eigen::Matrix3f& R = sensor_to_grid.linear();
  const Eigen::Vector3f& t = sensor_to_grid.translation();
  const float sx = t.x(), sy = t.y();  // the sensor's cell: where every column's beams start
  const float ox = grid_.origin.x(), oy = grid_.origin.y(), inv = 1.0F / grid_.resolution;
  const float lo = params_.min_height, hi = params_.max_height;
  const bool see_over = params_.see_over_obstacles;
  const float drop = params_.drop_height;
  const bool drops = drop > 0.0F;
  const float W = static_cast<float>(grid_.width), H = static_cast<float>(grid_.height);
  float* const ground_z = col_ground_z_.data();
  float* const block = col_block_.data();
  float* const px = col_px_.data();
  float* const py = col_py_.data();
  float* const pz = col_pz_.data();
  std::int32_t* const last_cell = col_cell_.data();
  std::int32_t* const last_iv = col_iv_.data();
  std::int32_t* const last_row = col_row_.data();
  std::int32_t* const edge_done = col_edge_.data();
  float* const cross = col_cross_.data();
  float* const pd = col_pd_.data();
  float* const first_x = col_first_x_.data();
  float* const first_y = col_first_y_.data();
  float* const first_z = col_first_z_.data();
  float* const GX = row_gx_.data();
  float* const GY = row_gy_.data();
  float* const GZ = row_gz_.data();
  float* const D2 = row_d2_.data();
  float* const SQ = row_sq_.data();
  float* const M = row_m_.data();
  float* const seen = row_blk_.data();
  std::int32_t* const CELL = row_cell_.data();
  std::int32_t* const IV = row_iv_.data();
  std::int32_t* const mark = row_mark_.data();
  std::int32_t* const flags = row_flags_.data();
  std::int32_t* const cont = row_cont_.data();
  std::int32_t* const seg = row_seg_.data();
  std::int32_t* const special = row_special_.data();
  std::int32_t* const behind = row_behind_.data();
  const PlaneTransform q{R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2), t.x(),
                         t.y(),   t.z(),   sx,      sy,      ox,      oy,      inv,     W,       H,       grid_.width};
  const DecideConst k{grid_.width, static_cast<std::int32_t>(n_cells), drop, drops, see_over};
  const PixelConst pk{res.ground_height, lo, hi, drop, drops};
  detail::RayCaster& rays = *rays_.caster;
  detail::RayCaster& terrain_rays = *rays_.terrain;

  // Row by row from the bottom (nearest the vehicle) up, every column at once: the walk's
  // rules per pixel (see the header) as vector loops over the row, in the order the columns'
  // pixels met them, the drop edges (rare) by the scalar code, in column order. A row goes in
  // chunks of kChunk columns: first the pixels' own values (A), then, one chunk behind (the
  // block needs the next column's obstacle), the walk (B). A chunk is a whole row of the
  // 2048-column sensors: fewer, longer loops beat keeping a chunk's arrays in L1 (OS0-128
  // hall, by turns: 512 columns 1.16 ms, 256 1.21 ms, 1024 1.14 ms, 2048 1.12 ms).
  constexpr int kChunk = 2048;
  std::uint8_t* const marks = marks_.data();
  for (int r = rows - 1; r >= 0; --r) {
    const float* zt = res.z_target.ptr<float>(r);
    const std::uint8_t* lab = ground_labels_.ptr<std::uint8_t>(r);  // read as they are (no widened copy)
    const std::uint8_t* surface = res.labels.ptr<std::uint8_t>(r);
    const std::uint8_t* valid = img.valid.ptr<std::uint8_t>(r);
    const float* X = img.x.ptr<float>(r);
    const float* Y = img.y.ptr<float>(r);
    const float* Z = img.z.ptr<float>(r);
    const auto pixels = [&](int a, int b) {  // A: columns [a, b); whether the walk has work there
      const int m = b - a;
      transformRow(q, m, X + a, Y + a, Z + a, GX + a, GY + a, GZ + a, D2 + a, SQ + a, IV + a, CELL + a);
      return stateRow(pk, q.tz, m, zt + a, valid + a, lab + a, GX + a, GY + a, GZ + a, D2 + a, SQ + a, M + a, flags + a,
                      pz + a, cross + a, first_x + a, first_y + a, first_z + a, ground_z + a) != 0;
    };
    const auto walk = [&](int a, int b, bool work) {  // B: columns [a, b)
      const int m = b - a;
      const int ia = std::max(a, 1), ib = std::min(b, cols - 1);
      if (ib > ia) blockInner(ib - ia, M + ia, lab + ia, D2 + ia, block + ia, seen + ia, behind + ia, see_over);
      if (a == 0) blockSeen(0, cols, M, lab, D2, block, seen, behind);  // its next block: after the row
      if (b == cols && cols > 1) {
        blockSeen(cols - 1, cols, M, lab, D2, block, seen, behind);
        blockNext(cols - 1, cols, M, behind, block, see_over);
      }
      if (!work) {  // no ground pixel, no drop candidate: only the in-band obstacles' cells
        occupiedRow(m, k.n_cells, flags + a, CELL + a, mark + a);
        for (int c = a; c < b; ++c) marks[mark[c]] = 1;
        return;
      }
      if (testRow(m, px + a, py + a, pz + a, pd + a, GX + a, GY + a, GZ + a, cross + a, first_z + a, D2 + a, seen + a,
                  cont + a, drop, drops)) {
        for (int c = a; c < b; ++c) {  // the first return after the last ground one decides (rare)
          if ((cont[c] & kNeedFirst) &&
              continuousStep(px[c], py[c], pz[c], first_x[c], first_y[c], first_z[c], cross[c], pd[c], drop)) {
            cont[c] |= kStepFirstOk;
          }
        }
      }
      const int any = decideRow(m, k, lab + a, behind + a, flags + a, cont + a, CELL + a, IV + a, last_cell + a,
                                last_iv + a, last_row + a, edge_done + a, seg + a, mark + a, special + a);
      if (any) {
        for (int c = a; c < b; ++c) {
          if (special[c]) markDrop(c, GX[c], GY[c], GZ[c], sx, sy);
        }
      }
      if (split) {  // segments ending on terrain go to the terrain marks, with the pixel's own cell
        std::int32_t* tseg = row_terr_seg_.data();
        for (int c = a; c < b; ++c) {
          const bool t = surface[c] == kTerrain;
          tseg[c] = t ? seg[c] : 0;
          seg[c] = t ? 0 : seg[c];
        }
        terrain_rays.addRowMetric(m, tseg + a, px + a, py + a, GX + a, GY + a, ox, oy, inv);
        for (int c = a; c < b; ++c) {
          if (surface[c] == kTerrain && mark[c] >= 0 && static_cast<std::size_t>(mark[c]) < n_cells) {
            terr_mark_[static_cast<std::size_t>(mark[c])] = 1;
          }
        }
      }
      rays.addRowMetric(m, seg + a, px + a, py + a, GX + a, GY + a, ox, oy, inv);  // from the last free point
      for (int c = a; c < b; ++c) marks[mark[c]] = 1;
      updateRow(m, r, lab + a, behind + a, see_over, GX + a, GY + a, GZ + a, CELL + a, IV + a, px + a, py + a, pz + a,
                last_cell + a, last_iv + a, last_row + a, edge_done + a, cross + a, first_z + a, SQ + a, pd + a);
    };
    bool work = pixels(0, std::min(kChunk, cols));
    for (int a = 0; a < cols; a += kChunk) {
      const int b = std::min(a + kChunk, cols);
      const bool next = b < cols && pixels(b, std::min(b + kChunk, cols));
      walk(a, b, work);
      work = next;
    }
    blockNext(0, cols, M, behind, block, see_over);
  }
  rays.finish();
  if (split) terrain_rays.finish();
}

// Cell values from the marks (freed cells on terrain as GridParams::terrain says).
void OccupancyGridBuilder::cellStage(bool split) {
  const std::size_t n_cells = grid_.data.size();
  const std::uint8_t* const free_mark = marks_.data();
  const std::uint8_t* const occ_mark = marks_.data() + n_cells + 1;
  cellsFromMarks(n_cells, free_mark, occ_mark, grid_.data.data());
  if (split) {
    const std::int8_t value = params_.terrain == GridParams::Terrain::Cost
                                  ? static_cast<std::int8_t>(params_.terrain_cost)
                                  : static_cast<std::int8_t>(kCellOccupied);
    std::int8_t* d = grid_.data.data();
    const std::uint8_t* t = terr_mark_.data();
    for (std::size_t i = 0; i < n_cells; ++i) d[i] = (t[i] != 0) & (d[i] != kCellOccupied) ? value : d[i];
  }
}

void fuseGrid(const FreeSpaceGrid& src, const Eigen::Isometry3f& src_to_dst, FreeSpaceGrid& dst) {
  if (src.width <= 0 || src.height <= 0 || src.resolution <= 0.0F) return;
  if (src.data.size() != static_cast<std::size_t>(src.width) * static_cast<std::size_t>(src.height) ||
      dst.data.size() != static_cast<std::size_t>(dst.width) * static_cast<std::size_t>(dst.height)) {
    throw InvalidInput("grid data size does not match width x height");
  }
  if (!src_to_dst.matrix().allFinite()) throw InvalidInput("grid transform is not finite");
  const Eigen::Isometry3f dst_to_src = src_to_dst.inverse();
  // Planar part: a dst cell centre (x, y, 0) -> src (x', y').
  const float a = dst_to_src(0, 0), b = dst_to_src(0, 1), tx = dst_to_src(0, 3);
  const float c = dst_to_src(1, 0), d = dst_to_src(1, 1), ty = dst_to_src(1, 3);
  const float sinv = 1.0F / src.resolution;
  for (int iy = 0; iy < dst.height; ++iy) {
    const float y = dst.origin.y() + (static_cast<float>(iy) + 0.5F) * dst.resolution;
    std::int8_t* row = dst.data.data() + static_cast<std::size_t>(iy) * static_cast<std::size_t>(dst.width);
    for (int ix = 0; ix < dst.width; ++ix) {
      if (row[ix] == kCellOccupied) continue;
      const float x = dst.origin.x() + (static_cast<float>(ix) + 0.5F) * dst.resolution;
      const float u = (a * x + b * y + tx - src.origin.x()) * sinv;
      const float v = (c * x + d * y + ty - src.origin.y()) * sinv;
      if (!(u >= 0.0F && v >= 0.0F && u < static_cast<float>(src.width) && v < static_cast<float>(src.height)))
        continue;
      const std::int8_t s =
          src.data[static_cast<std::size_t>(v) * static_cast<std::size_t>(src.width) + static_cast<std::size_t>(u)];
      const int rs = rank(s);
      if (rs > rank(row[ix])) row[ix] = kByRank[rs];
    }
  }
}

}  // namespace hfsd
