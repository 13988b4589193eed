#include "hfsd/occupancy_grid.hpp"
#include "simd.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hfsd {

namespace {

constexpr std::uint8_t kFreeFlag = 1, kOccupiedFlag = 2;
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
};

// Grid-frame x/y/z and squared horizontal distance from the sensor of one image row.
HFSD_SIMD_CLONES void rowToGrid(const PlaneTransform& q, int cols, const float* __restrict X,
                                const float* __restrict Y, const float* __restrict Z, float* __restrict gx,
                                float* __restrict gy, float* __restrict gz, float* __restrict d2) {
  for (int c = 0; c < cols; ++c) {
    const float x = q.r00 * X[c] + q.r01 * Y[c] + q.r02 * Z[c] + q.tx;
    const float y = q.r10 * X[c] + q.r11 * Y[c] + q.r12 * Z[c] + q.ty;
    gx[c] = x;
    gy[c] = y;
    gz[c] = q.r20 * X[c] + q.r21 * Y[c] + q.r22 * Z[c] + q.tz;
    d2[c] = (x - q.sx) * (x - q.sx) + (y - q.sy) * (y - q.sy);
  }
}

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
  const float level = std::max(cross - pd, 0.0F);  // the level-ground gap of the next beam
  const bool gap_ok = !(st.gap > kGapFactor * level + kGapMargin);  // infinite level: no bound
  st.band = std::min(level, st.gap);
  st.continuous = slope_ok && gap_ok;
  return st;
}

}  // namespace

std::string checkGridParams(const GridParams& p) {
  if (!(p.resolution > 0.0F) || !std::isfinite(p.resolution)) {
    return "grid_resolution " + std::to_string(p.resolution) + " must be > 0";
  }
  if (!(p.size > 0.0F) || !std::isfinite(p.size)) return "grid_size " + std::to_string(p.size) + " must be > 0";
  if (p.size / p.resolution > static_cast<float>(kMaxCellsPerSide)) {
    return "grid_size / grid_resolution = " + std::to_string(p.size / p.resolution) + " cells per side > " +
           std::to_string(kMaxCellsPerSide);
  }
  if (!std::isfinite(p.min_height) || !std::isfinite(p.max_height) || !(p.min_height < p.max_height)) {
    return "grid_min_height " + std::to_string(p.min_height) + " must be < grid_max_height " +
           std::to_string(p.max_height);
  }
  if (!(p.drop_height >= 0.0F) || !std::isfinite(p.drop_height)) {
    return "grid_drop_height " + std::to_string(p.drop_height) + " must be >= 0 (0 = off)";
  }
  return "";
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
  grid.origin = Eigen::Vector2f(std::round((centre.x() - half) / res) * res, std::round((centre.y() - half) / res) * res);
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

// Marks the cells a segment crosses (grid-frame metres) with `flag` (free by default): clipped
// to the grid, then a cell-by-cell walk (each crossed cell once, in the order the ray meets them).
void OccupancyGridBuilder::traceFree(float x0, float y0, float x1, float y1, std::uint8_t flag) {
  if (!(std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1))) return;
  const FreeSpaceGrid& g = grid_;
  const float inv = 1.0F / g.resolution;
  float u0 = (x0 - g.origin.x()) * inv, v0 = (y0 - g.origin.y()) * inv;
  float u1 = (x1 - g.origin.x()) * inv, v1 = (y1 - g.origin.y()) * inv;
  const float W = static_cast<float>(g.width), H = static_cast<float>(g.height);
  // Liang-Barsky clip to [0, W) x [0, H) (a hair inside, so the last cell index stays valid).
  const float du = u1 - u0, dv = v1 - v0;
  float t0 = 0.0F, t1 = 1.0F;
  const float eps = 1e-4F;
  const auto clip = [&](float p, float q) {  // p t <= q
    if (p == 0.0F) return q >= 0.0F;
    const float t = q / p;
    if (p < 0.0F) {
      if (t > t1) return false;
      t0 = std::max(t0, t);
    } else {
      if (t < t0) return false;
      t1 = std::min(t1, t);
    }
    return true;
  };
  const bool inside = u0 >= 0.0F && v0 >= 0.0F && u0 < W && v0 < H && u1 >= 0.0F && v1 >= 0.0F && u1 < W && v1 < H;
  if (!inside) {
    if (!clip(-du, u0) || !clip(du, W - eps - u0) || !clip(-dv, v0) || !clip(dv, H - eps - v0)) return;
    if (t0 > t1) return;
  }
  const float su = u0 + t0 * du, sv = v0 + t0 * dv, eu = u0 + t1 * du, ev = v0 + t1 * dv;
  int iu = std::clamp(static_cast<int>(su), 0, g.width - 1), iv = std::clamp(static_cast<int>(sv), 0, g.height - 1);
  const int ju = std::clamp(static_cast<int>(eu), 0, g.width - 1), jv = std::clamp(static_cast<int>(ev), 0, g.height - 1);
  // Grid traversal: one step per crossed cell border, |ju - iu| + |jv - iv| steps in all; a
  // step never goes past the end cell's column or row, so the walk stays inside the grid.
  const std::ptrdiff_t w = g.width;
  std::uint8_t* p = flags_.data() + static_cast<std::ptrdiff_t>(iv) * w + iu;
  *p |= flag;
  const int step_u = ju > iu ? 1 : -1, step_v = jv > iv ? 1 : -1;
  const float inf = std::numeric_limits<float>::infinity();
  const float adu = std::abs(du), adv = std::abs(dv);
  const float delta_u = adu > 0.0F ? 1.0F / adu : inf, delta_v = adv > 0.0F ? 1.0F / adv : inf;
  float next_u = adu > 0.0F ? (step_u > 0 ? (static_cast<float>(iu) + 1.0F - su) : (su - static_cast<float>(iu))) / adu : inf;
  float next_v = adv > 0.0F ? (step_v > 0 ? (static_cast<float>(iv) + 1.0F - sv) : (sv - static_cast<float>(iv))) / adv : inf;
  int left_u = std::abs(ju - iu), left_v = std::abs(jv - iv);
  while (left_u + left_v > 0) {
    if (left_v == 0 || (left_u > 0 && next_u < next_v)) {
      p += step_u;
      next_u += delta_u;
      --left_u;
    } else {
      p += step_v * w;
      next_v += delta_v;
      --left_v;
    }
    *p |= flag;
  }
}

const FreeSpaceGrid& OccupancyGridBuilder::build(const Result& res, const Eigen::Isometry3f& sensor_to_grid,
                                                 const Eigen::Vector2f& centre) {
  if (!sensor_to_grid.matrix().allFinite()) throw InvalidInput("sensor-to-grid transform is not finite");
  if (!centre.allFinite()) throw InvalidInput("grid centre is not finite");
  resetGrid(params_, centre, grid_);
  flags_.assign(grid_.data.size(), 0);

  const RangeImage& img = res.image;
  const int rows = img.rows(), cols = img.cols();
  if (rows == 0 || cols == 0) return grid_;
  if (res.labels.rows != rows || res.labels.cols != cols || res.z_target.rows != rows || res.z_target.cols != cols) {
    throw InvalidInput("result images do not match the range image");
  }

  const Eigen::Matrix3f& R = sensor_to_grid.linear();
  const Eigen::Vector3f& t = sensor_to_grid.translation();
  const float sx = t.x(), sy = t.y(), sz = t.z();  // the sensor's cell: where every column's beams start
  const float ox = grid_.origin.x(), oy = grid_.origin.y(), inv = 1.0F / grid_.resolution;
  const std::size_t w = static_cast<std::size_t>(grid_.width);
  const float lo = params_.min_height, hi = params_.max_height;
  const bool see_over = params_.see_over_obstacles;
  const float drop = params_.drop_height;
  const bool drops = drop > 0.0F;
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float W = static_cast<float>(grid_.width), H = static_cast<float>(grid_.height);

  // Per-column state of the walk outward (bottom row first). Raw pointers: the flags are bytes,
  // which may alias anything, so members would be reloaded after every write.
  col_ground_z_.assign(static_cast<std::size_t>(cols), res.ground_height);
  col_block_.assign(static_cast<std::size_t>(cols), inf);
  col_px_.assign(static_cast<std::size_t>(cols), sx);
  col_py_.assign(static_cast<std::size_t>(cols), sy);
  col_pz_.assign(static_cast<std::size_t>(cols), nan);  // no ground return yet
  col_cell_.assign(static_cast<std::size_t>(cols), -2);  // no cell freed yet (-1: outside)
  col_row_.assign(static_cast<std::size_t>(cols), -1);
  col_edge_.assign(static_cast<std::size_t>(cols), 0);
  col_cross_.assign(static_cast<std::size_t>(cols), inf);
  col_first_x_.resize(static_cast<std::size_t>(cols));
  col_first_y_.resize(static_cast<std::size_t>(cols));
  col_first_z_.assign(static_cast<std::size_t>(cols), nan);
  row_gx_.resize(static_cast<std::size_t>(cols));
  row_gy_.resize(static_cast<std::size_t>(cols));
  row_gz_.resize(static_cast<std::size_t>(cols));
  row_d2_.resize(static_cast<std::size_t>(cols));
  edges_.clear();
  if (drops && edges_.capacity() < 2 * static_cast<std::size_t>(cols)) edges_.reserve(2 * static_cast<std::size_t>(cols));
  float* const ground_z = col_ground_z_.data();
  float* const block = col_block_.data();
  float* const px = col_px_.data();
  float* const py = col_py_.data();
  float* const pz = col_pz_.data();
  std::int32_t* const last_cell = col_cell_.data();
  std::int32_t* const last_row = col_row_.data();
  std::uint8_t* const edge_done = col_edge_.data();
  float* const cross = col_cross_.data();
  float* const first_x = col_first_x_.data();
  float* const first_y = col_first_y_.data();
  float* const first_z = col_first_z_.data();
  float* const GX = row_gx_.data();
  float* const GY = row_gy_.data();
  float* const GZ = row_gz_.data();
  float* const D2 = row_d2_.data();
  std::uint8_t* const flags = flags_.data();
  const int gw = grid_.width;
  const PlaneTransform q{R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                         R(2, 1), R(2, 2), t.x(), t.y(), t.z(), sx, sy};

  // The ground of column c ended in a drop before the point (x, y, z) of row r: the cells from
  // the column's last ground return to where the point's beam passed its height are occupied.
  const auto markDrop = [&](int c, const Step& st, float x, float y, float z) {
    edge_done[c] = 1;
    const float f = st.gap > 0.0F ? st.band / st.gap : 0.0F;
    traceFree(px[c], py[c], px[c] + f * (x - px[c]), py[c] + f * (y - py[c]), kOccupiedFlag);
    DropEdge e;
    e.row = last_row[c];
    e.col = c;
    e.point = Eigen::Vector3f(px[c], py[c], pz[c]);
    e.depth = pz[c] - z;
    edges_.push_back(e);
  };

  for (int r = rows - 1; r >= 0; --r) {
    const float* X = img.x.ptr<float>(r);
    const float* Y = img.y.ptr<float>(r);
    const float* Z = img.z.ptr<float>(r);
    const float* zt = res.z_target.ptr<float>(r);
    const std::uint8_t* lab = res.labels.ptr<std::uint8_t>(r);
    const std::uint8_t* valid = img.valid.ptr<std::uint8_t>(r);
    rowToGrid(q, cols, X, Y, Z, GX, GY, GZ, D2);  // the whole row at once (vectorises)
    for (int c = 0; c < cols; ++c) {
      const std::uint8_t l = lab[c];
      if (drops && valid[c]) {
        // Before the column's first ground return, its last ground is the vehicle's (the
        // detector's ground height, in the grid frame by this pixel's two heights).
        if (!(pz[c] == pz[c])) pz[c] = res.ground_height + (GZ[c] - zt[c]);
        // Every return after the column's last ground return (a point the detector took for a
        // reflection too) tells how far the next beam went before it passed that height.
        const float hc = sz - GZ[c];
        if (hc > 1e-3F) cross[c] = std::min(cross[c], std::sqrt(D2[c]) * (sz - pz[c]) / hc);
        if (!(first_z[c] == first_z[c])) {  // the first return after it
          first_x[c] = GX[c];
          first_y[c] = GY[c];
          first_z[c] = GZ[c];
        }
      }
      if (l != kGround && l != kObstacle) continue;
      const float gx = GX[c], gy = GY[c], d2 = D2[c];
      if (l == kGround) {
        ground_z[c] = zt[c];
        const bool behind = !(d2 < block[c]);
        if (behind && !see_over) continue;  // the column frees nothing beyond its first obstacle
        const float u = (gx - ox) * inv, v = (gy - oy) * inv;
        const std::int32_t cell =
            u >= 0.0F && v >= 0.0F && u < W && v < H ? static_cast<std::int32_t>(v) * gw + static_cast<std::int32_t>(u) : -1;
        const std::int32_t last = last_cell[c];
        if (behind) {
          // Floor seen over an obstacle: its own cell is free, the shadow before it is not;
          // the column walks on from here.
          if (cell >= 0) flags[cell] |= kFreeFlag;
          block[c] = inf;
        } else if (cell >= 0 && last >= 0 &&
                   (cell == last || cell == last + gw || cell == last - gw ||
                    ((cell == last + 1 || cell == last - 1) && cell / gw == last / gw))) {
          // Most steps near the vehicle stay in the cell already freed or go on to a cell
          // sharing a side with it: nothing to walk.
          flags[cell] |= kFreeFlag;
        } else if (drops && pz[c] == pz[c]) {
          // A step from the column's last ground return: freed only when it fits ground.
          Step st = judgeStep(px[c], py[c], pz[c], gx, gy, GZ[c], cross[c], sx, sy, drop);
          // Down beyond a drop, the first return after the last ground one may tell it when
          // this one does not (far returns allow more slope): a beam that went on below
          // where the ground should have been. Only then: alone it may be a reflection.
          if (st.continuous && pz[c] - GZ[c] > drop && first_z[c] < pz[c] - drop) {
            const Step first = judgeStep(px[c], py[c], pz[c], first_x[c], first_y[c], first_z[c], cross[c], sx, sy, drop);
            if (!first.continuous) st.continuous = false;
          }
          if (st.continuous) {
            traceFree(px[c], py[c], gx, gy);
          } else {
            // (from the vehicle, where the edge lies is not known: the gap just stays unknown)
            if (!edge_done[c] && last_row[c] >= 0 && pz[c] - GZ[c] > drop) markDrop(c, st, gx, gy, GZ[c]);
            if (cell >= 0) flags[cell] |= kFreeFlag;
          }
        } else {
          traceFree(px[c], py[c], gx, gy);
        }
        px[c] = gx;
        py[c] = gy;
        pz[c] = GZ[c];
        last_cell[c] = cell;
        last_row[c] = r;
        edge_done[c] = 0;
        cross[c] = inf;
        first_z[c] = nan;
        continue;
      }
      const float h = zt[c] - ground_z[c];
      if (!(h >= lo && h <= hi)) {
        // Outside the band: neither occupies nor blocks. Far below the column's last ground
        // return, beyond a gap no ground bridges: the ground ended in a drop.
        if (drops && h < -drop && !edge_done[c] && last_row[c] >= 0 && d2 < block[c] && pz[c] - GZ[c] > drop) {
          const Step st = judgeStep(px[c], py[c], pz[c], gx, gy, GZ[c], cross[c], sx, sy, drop);
          if (!st.continuous) markDrop(c, st, gx, gy, GZ[c]);
        }
        continue;
      }
      // The obstacle blocks its column and both neighbours (the seam wraps): a single column
      // the detector saw as ground through an object (a pixel of a pallet top) frees nothing
      // behind it.
      const int left = c > 0 ? c - 1 : cols - 1;
      const int right = c + 1 < cols ? c + 1 : 0;
      block[left] = std::min(block[left], d2);
      block[c] = std::min(block[c], d2);
      block[right] = std::min(block[right], d2);
      const float u = (gx - ox) * inv, v = (gy - oy) * inv;
      if (u >= 0.0F && v >= 0.0F && u < W && v < H) {
        flags[static_cast<std::size_t>(v) * w + static_cast<std::size_t>(u)] |= kOccupiedFlag;
      }
    }
  }

  std::int8_t* const out = grid_.data.data();
  for (std::size_t i = 0; i < flags_.size(); ++i) {
    out[i] = (flags[i] & kOccupiedFlag) ? kCellOccupied : (flags[i] & kFreeFlag) ? kCellFree : kCellUnknown;
  }
  return grid_;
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
      if (!(u >= 0.0F && v >= 0.0F && u < static_cast<float>(src.width) && v < static_cast<float>(src.height))) continue;
      const std::int8_t s = src.data[static_cast<std::size_t>(v) * static_cast<std::size_t>(src.width) +
                                     static_cast<std::size_t>(u)];
      const int rs = rank(s);
      if (rs > rank(row[ix])) row[ix] = kByRank[rs];
    }
  }
}

}  // namespace hfsd
