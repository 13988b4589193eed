// The hand-written AVX-512 paths of the core (the local method's column walk, the grid's ray
// casting, the shared points' window) against the
// portable loop it stands for: the same outputs, bit for bit, on inputs that hit every rule's
// boundary, NaN and invalid pixels, and row lengths with partial vectors. Skipped (with the
// reason) on a CPU without AVX-512, where only the portable loop runs. Also the word-at-a-time
// ground groups that let the consensus leave stretches out, against every window.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/params.hpp"
#include "core/grid_rays.hpp"
#include "core/ground_groups.hpp"
#include "core/local_walk.hpp"
#include "core/shared_points.hpp"
#include "core/simd.hpp"

namespace {

using hfsd::detail::ColumnState;
using hfsd::detail::LocalRule;
using hfsd::detail::SimdPath;

// Per-column state of the walk for n columns, as classifyLocal starts it.
struct Walk {
  std::vector<float> z, d, run, base, lo, hi, g, flat;
  std::vector<std::uint8_t> has_run, open;
  explicit Walk(int n, float ground)
      : z(n, ground),
        d(n, 0.0F),
        run(n, 0.0F),
        base(n, ground),
        lo(n, 0.0F),
        hi(n, 0.0F),
        g(n, 0.0F),
        flat(n, 0.0F),
        has_run(n, 0),
        open(n, 0) {}
  ColumnState state() {
    return {z.data(),    d.data(),  run.data(), base.data(), has_run.data(),
            open.data(), lo.data(), hi.data(),  g.data(),    flat.data()};
  }
  template <class T>
  static bool same(const std::vector<T>& a, const std::vector<T>& b) {
    return std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
  }
  bool operator==(const Walk& o) const {
    return same(z, o.z) && same(d, o.d) && same(run, o.run) && same(base, o.base) && same(lo, o.lo) && same(hi, o.hi) &&
           same(g, o.g) && same(has_run, o.has_run) && same(open, o.open);
  }
};

LocalRule ruleOf(const hfsd::Params& p) {
  return {p.tight_tolerance, p.height_tolerance,  p.tolerance_slope,  p.local_normal_z_min,
          p.step_height,     p.step_normal_z_min, p.reflection_depth, p.reflection_depth > 0.0F ? 1.0F : 0.0F,
          p.height_noise,    p.max_gradient,      p.down_slope};
}

TEST(Avx512, WalkRowMatchesThePortableLoopBitForBit) {
  if (!hfsd::detail::fastestIsAvx512()) {
    GTEST_SKIP() << "this CPU has no AVX-512 F/BW/VL/DQ: only the portable walk runs here";
  }
  const hfsd::Params defaults;
  struct Case {
    std::string name;
    LocalRule q;
    float min_step;
  };
  LocalRule no_reflections = ruleOf(defaults);
  no_reflections.refl = 0.0F;
  no_reflections.refl_on = 0.0F;
  LocalRule zero_tolerances = ruleOf(defaults);
  zero_tolerances.tight = zero_tolerances.tol = zero_tolerances.noise = 0.0F;
  LocalRule symmetric = ruleOf(defaults);  // down_slope = tolerance_slope: the rule before down_slope
  symmetric.down = symmetric.slope;
  LocalRule steep_down = ruleOf(defaults);  // the lower bound of rule (b) past the reflection depth
  steep_down.down = 2.0F;
  const std::vector<Case> cases = {{"defaults", ruleOf(defaults), defaults.min_step_surface},
                                   {"no step runs", ruleOf(defaults), 0.0F},
                                   {"no reflections", no_reflections, defaults.min_step_surface},
                                   {"zero tolerances", zero_tolerances, 0.5F},
                                   {"symmetric rule (b)", symmetric, defaults.min_step_surface},
                                   {"steep down_slope", steep_down, defaults.min_step_surface}};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  std::size_t labels_seen[8] = {};
  std::size_t sloped_columns = 0;  // columns whose ground slope the walk changed
  std::size_t lower_ground = 0;    // pixels of a lower level made ground
  for (const Case& k : cases) {
    // Heights on a 1 cm grid and normals at the thresholds themselves: comparisons that are
    // equal, not just near.
    const float normals[] = {nan, 0.0F, k.q.lnz, k.q.snz, hfsd::detail::kWallNormalZ, 1.0F, -k.q.lnz, -1.0F};
    for (const int n : {1, 7, 16, 17, 40, 255}) {
      SCOPED_TRACE(k.name + ", " + std::to_string(n) + " columns");
      Walk fast(n, defaults.ground_height), portable(n, defaults.ground_height);
      // One pixel of padding either side: the row's neighbours when the walk is told it has
      // them (a band inside the row), as in classifyLocal.
      std::vector<float> dist_p(n + 2), zt_p(n + 2), nz(n);
      float* const dist = dist_p.data() + 1;
      float* const zt = zt_p.data() + 1;
      std::vector<std::uint8_t> lab_fast(n), lab_portable(n);
      std::size_t wrong_rows = 0;
      for (int row = 0; row < 120; ++row) {
        const bool has_left = row % 2 == 1, has_right = row % 3 == 1;
        // Every 11th row holds a lower level: a stretch 1 m down, level, facing up.
        const bool lower_row = row % 11 == 5;
        for (int c = -1; c <= n; ++c) {
          if (c < 0 || c == n) {  // the padding: a neighbour beyond the n columns
            dist[c] = u(rng) < 0.2F ? -1.0F : 0.25F * static_cast<float>(row);
            zt[c] = defaults.ground_height + (lower_row ? -1.0F : 0.0F) + std::floor(u(rng) * 4.0F - 2.0F) * 0.01F;
            continue;
          }
          if (lower_row) {
            dist[c] = 0.25F * static_cast<float>(row) + 0.5F;
            zt[c] = defaults.ground_height - 1.0F + std::floor(u(rng) * 4.0F - 2.0F) * 0.01F;
            nz[c] = u(rng) < 0.8F ? 1.0F : 0.3F;
            continue;
          }
          const float r = u(rng);
          // Every 7th row has no return in its first 20 columns (whole vectors of invalid
          // pixels), the others a tenth missing.
          const bool gap = row % 7 == 3 && c < 20;
          dist[c] = gap || r < 0.1F ? -1.0F : 0.25F * static_cast<float>(row) + std::floor(u(rng) * 40.0F) * 0.01F;
          // Mostly near the floor, sometimes a step up (a pallet top) or far below.
          const float level = r < 0.6F ? 0.0F : r < 0.85F ? 0.15F : r < 0.95F ? 0.5F : -0.6F;
          zt[c] = defaults.ground_height + level + std::floor(u(rng) * 8.0F - 4.0F) * 0.01F;
          nz[c] = u(rng) < 0.5F ? normals[static_cast<int>(u(rng) * 8.0F) % 8] : u(rng) * 2.0F - 1.0F;
        }
        ColumnState sf = fast.state(), sp = portable.state();
        hfsd::detail::walkRow(k.q, n, dist, zt, nz.data(), has_left, has_right, sf, k.min_step, lab_fast.data(),
                              SimdPath::Fastest);
        hfsd::detail::walkRow(k.q, n, dist, zt, nz.data(), has_left, has_right, sp, k.min_step, lab_portable.data(),
                              SimdPath::Portable);
        wrong_rows += lab_fast != lab_portable || !(fast == portable);
        for (const std::uint8_t l : lab_portable) ++labels_seen[l & 7];
        if (lower_row && k.q.refl_on != 0.0F) {
          for (int c = 0; c < n; ++c) lower_ground += lab_portable[c] == hfsd::kGround && zt[c] < -0.9F;
        }
        for (const float g : portable.g) sloped_columns += g != 0.0F;
      }
      EXPECT_EQ(wrong_rows, 0U) << "rows whose labels or column state differ";
    }
  }
  // The inputs reached every label the walk writes: invalid, ground, obstacle, tentative and
  // both run-closing marks.
  for (const std::uint8_t l : {0, 1, 2, 3, 5, 6}) EXPECT_GT(labels_seen[l], 0U) << "label " << int(l);
  EXPECT_GT(sloped_columns, 0U) << "the inputs never moved a column's ground slope";
  EXPECT_GT(lower_ground, 0U) << "the inputs never reached the lower-level test";
}

// The grid's ray casting: sixteen cell walks side by side (lanes refilled from a queue, the
// clip and step lengths set up sixteen at a time) against one segment at a time, on segments
// inside, across and outside a grid, zero-length, axis-parallel, through cell corners (45
// degrees from a corner: ties between the two next borders), rows of any length and more
// than one queue block.
TEST(Avx512, RayCastingMarksTheCellsOfTheSegmentWalk) {
  if (!hfsd::detail::RayCaster::hasAvx512()) {
    GTEST_SKIP() << "this CPU has no AVX-512 F/BW/VL/DQ: only the portable ray casting runs here";
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  std::size_t segments = 0, trials_partly_marked = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const int sizes[4][2] = {{53, 37}, {400, 400}, {1, 9}, {16, 1}};
    const int w = sizes[trial % 4][0], h = sizes[trial % 4][1];
    const std::size_t cells = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    std::vector<std::uint8_t> fast(cells + 1, 0), portable(cells + 1, 0), single(cells + 1, 0);
    hfsd::detail::RayCaster vec, one;
    vec.reset(w, h, fast.data(), SimdPath::Fastest);
    one.reset(w, h, portable.data(), SimdPath::Portable);
    const float W = static_cast<float>(w), H = static_cast<float>(h);
    for (int row = 0; row <= trial % 3; ++row) {  // up to 900 segments: more than one queue block;
                                                  // odd rows through addRowMetric
      const int n = 1 + static_cast<int>(u(rng) * 300.0F);
      std::vector<float> u0(n), v0(n), u1(n), v1(n);
      std::vector<std::int32_t> take(n);
      for (int c = 0; c < n; ++c) {
        const float r = u(rng);
        // mostly from near the centre outwards, as the grid's; some far outside, some short
        const float sx = r < 0.7F ? 0.5F * W + u(rng) : (u(rng) * 3.0F - 1.0F) * W;
        const float sy = r < 0.7F ? 0.5F * H + u(rng) : (u(rng) * 3.0F - 1.0F) * H;
        float ex = r < 0.5F ? sx + (u(rng) - 0.5F) * 4.0F : (u(rng) * 1.6F - 0.3F) * W;
        float ey = r < 0.5F ? sy + (u(rng) - 0.5F) * 4.0F : (u(rng) * 1.6F - 0.3F) * H;
        const float kind = u(rng);
        if (kind < 0.05F) {
          ex = sx;  // a point
          ey = sy;
        } else if (kind < 0.1F) {
          ey = sy;  // along u
        } else if (kind < 0.15F) {
          ex = sx;                  // along v
        } else if (kind < 0.25F) {  // from a cell corner at 45 degrees
          const float x0 = std::floor(sx), y0 = std::floor(sy), d = std::floor(u(rng) * 20.0F) - 10.0F;
          u0[c] = x0;
          v0[c] = y0;
          u1[c] = x0 + d;
          v1[c] = y0 + (u(rng) < 0.5F ? d : -d);
          take[c] = u(rng) < 0.9F;
          continue;
        }
        u0[c] = sx;
        v0[c] = sy;
        u1[c] = ex;
        v1[c] = ey;
        take[c] = u(rng) < 0.9F;
      }
      if (row % 2 == 1) {
        // The grid's own call: ends in metres, to cells as (x - ox) * inv inside the caster;
        // the reference traces the ends converted the same way.
        const float ox = -20.05F, oy = -19.95F, inv = 10.0F;
        std::vector<float> x0(n), y0(n), x1(n), y1(n);
        for (int c = 0; c < n; ++c) {
          x0[c] = u0[c] / inv + ox;
          y0[c] = v0[c] / inv + oy;
          x1[c] = u1[c] / inv + ox;
          y1[c] = v1[c] / inv + oy;
          u0[c] = (x0[c] - ox) * inv;
          v0[c] = (y0[c] - oy) * inv;
          u1[c] = (x1[c] - ox) * inv;
          v1[c] = (y1[c] - oy) * inv;
        }
        vec.addRowMetric(n, take.data(), x0.data(), y0.data(), x1.data(), y1.data(), ox, oy, inv);
        one.addRowMetric(n, take.data(), x0.data(), y0.data(), x1.data(), y1.data(), ox, oy, inv);
      } else {
        vec.addRow(n, take.data(), u0.data(), v0.data(), u1.data(), v1.data());
        one.addRow(n, take.data(), u0.data(), v0.data(), u1.data(), v1.data());
      }
      for (int c = 0; c < n; ++c) {
        if (!take[c]) continue;
        hfsd::detail::traceSegment(u0[c], v0[c], u1[c], v1[c], w, h, single.data());
        ++segments;
      }
    }
    vec.finish();
    one.finish();
    SCOPED_TRACE("trial " + std::to_string(trial) + ", " + std::to_string(w) + " x " + std::to_string(h));
    std::size_t marked = 0, differ = 0;
    for (std::size_t i = 0; i < cells; ++i) {
      marked += single[i];
      differ += fast[i] != single[i] || portable[i] != single[i];
    }
    EXPECT_EQ(differ, 0U) << "cells marked differently";
    trials_partly_marked += marked > 0 && marked < cells;
  }
  EXPECT_GT(segments, 30000U);
  EXPECT_GT(trials_partly_marked, 50U);  // the comparisons mean something
}

// The shared points' window (FreeSpaceDetector's labels of a projected cloud): both paths
// against a plain reference (row and column by / and %, the 3 x 9 window by index) on
// images with and without the seam's wrap, pixels on every edge, heights exactly tol away
// from ground, NaN off the ground and labels of every kind. On a CPU without AVX-512 the
// fastest path is the portable one, still checked against the reference.
TEST(Avx512, SharedPointsWindowMatchesAPlainReference) {
  std::mt19937 rng(20261222);
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  struct Shape {
    int rows, cols;
  };
  const Shape shapes[] = {{64, 2048}, {1, 9}, {2, 8}, {3, 5}, {7, 33}, {16, 100}, {128, 1024}};
  std::size_t promoted_total = 0, kept_obstacle = 0, points_total = 0;
  for (const Shape& s : shapes) {
    // 0: heights on a 1/64 m grid and tol 1/32 m, so |h - g| == tol exactly (<= against <);
    // 1: a tilted sensor, a row pitch beyond cols + 8, tol 0.03 m.
    for (int variant = 0; variant < 2; ++variant) {
      const float tol = variant == 0 ? 0.03125F : 0.03F, grid = variant == 0 ? 0.015625F : 0.01F;
      SCOPED_TRACE(std::to_string(s.rows) + " x " + std::to_string(s.cols) + " variant " + std::to_string(variant));
      const int m = 4, rows = s.rows, cols = s.cols;
      const std::size_t step = static_cast<std::size_t>(cols + 2 * m + (variant == 1 ? 5 : 0));
      std::vector<float> ground(static_cast<std::size_t>(rows) * step, nan);
      for (int r = 0; r < rows; ++r) {
        float* g = ground.data() + static_cast<std::size_t>(r) * step + m;
        for (int c = 0; c < cols; ++c) g[c] = u(rng) < 0.3F ? -1.75F + std::floor(u(rng) * 20.0F) * grid : nan;
        for (int j = 1; j <= m; ++j) {  // the margins as groundHeightsPadded fills them
          g[-j] = cols >= 2 * m + 1 ? g[cols - j] : nan;
          g[cols - 1 + j] = cols >= 2 * m + 1 ? g[j - 1] : nan;
        }
      }
      const float zrow[4] = {variant == 1 ? 0.05F : 0.0F, variant == 1 ? -0.02F : 0.0F, 1.0F,
                             variant == 1 ? 0.01F : 0.0F};
      const std::size_t n_points = 4000;
      std::vector<hfsd::detail::SharedPoint> shared(n_points);
      std::vector<std::int32_t> pixel(n_points);
      std::vector<std::uint8_t> labels(n_points);
      const std::int32_t n_pixels = rows * cols;
      for (std::size_t i = 0; i < n_points; ++i) {
        // Every 4th point on an edge pixel: first or last row or column, either side of a row's end.
        std::int32_t p = static_cast<std::int32_t>(u(rng) * static_cast<float>(n_pixels)) % n_pixels;
        if (i % 4 == 0) {
          const int r = static_cast<int>(u(rng) * static_cast<float>(rows)) % rows;
          const int pick = static_cast<int>(i / 4) % 4;
          p = pick == 0   ? r * cols
              : pick == 1 ? r * cols + cols - 1
              : pick == 2 ? static_cast<int>(u(rng) * cols) % cols
                          : (rows - 1) * cols + static_cast<int>(u(rng) * cols) % cols;
        }
        pixel[i] = p;
        const float l = u(rng);
        labels[i] = l < 0.1F ? hfsd::kInvalid : l < 0.25F ? hfsd::kGround : hfsd::kObstacle;
        // Heights: often exactly a ground height of the window +- tol (the compare's boundary),
        // else anywhere around the ground.
        const int r = p / cols, c = p % cols;
        const int rr = std::min(std::max(r + static_cast<int>(u(rng) * 3.0F) - 1, 0), rows - 1);
        const float g = ground[static_cast<std::size_t>(rr) * step + static_cast<std::size_t>(c) +
                               static_cast<std::size_t>(static_cast<int>(u(rng) * 9.0F) % 9)];
        const float kind = u(rng);
        float z = -1.7F + (u(rng) - 0.5F) * 0.4F;
        if (!std::isnan(g) && kind < 0.3F) z = g + tol;
        if (!std::isnan(g) && kind >= 0.3F && kind < 0.6F) z = g - tol;
        if (!std::isnan(g) && kind >= 0.6F && kind < 0.7F) z = g + tol * 1.001F;
        const float x = variant == 1 ? (u(rng) - 0.5F) * 20.0F : 0.0F,
                    y = variant == 1 ? (u(rng) - 0.5F) * 20.0F : 0.0F;
        shared[i] = {static_cast<std::int32_t>(i), x, y, z - (variant == 1 ? 0.05F * x - 0.02F * y + 0.01F : 0.0F)};
      }
      // The reference.
      std::vector<std::uint8_t> expect = labels;
      std::size_t expect_promoted = 0;
      for (std::size_t i = 0; i < n_points; ++i) {
        if (expect[i] != hfsd::kObstacle) continue;
        const hfsd::detail::SharedPoint& sp = shared[i];
        const float h = zrow[0] * sp.x + zrow[1] * sp.y + zrow[2] * sp.z + zrow[3];
        const int r = pixel[i] / cols, c = pixel[i] % cols;
        bool near = false;
        for (int rr = r - 1; rr <= r + 1; ++rr) {
          if (rr < 0 || rr >= rows) continue;
          for (int j = 0; j < 9; ++j) {
            near = near ||
                   std::abs(h - ground[static_cast<std::size_t>(rr) * step + static_cast<std::size_t>(c + j)]) <= tol;
          }
        }
        if (near) {
          expect[i] = hfsd::kGround;
          ++expect_promoted;
        } else {
          ++kept_obstacle;
        }
      }
      for (const SimdPath path : {SimdPath::Fastest, SimdPath::Portable}) {
        std::vector<std::uint8_t> got = labels;
        // In two pieces, as bands of points are run.
        const hfsd::detail::SharedWindow w{
            shared.data(), pixel.data(), ground.data(), step, rows, cols, {zrow[0], zrow[1], zrow[2], zrow[3]},
            tol,           got.data()};
        const std::size_t promoted = hfsd::detail::promoteShared(w, 0, n_points / 3, path) +
                                     hfsd::detail::promoteShared(w, n_points / 3, n_points, path);
        EXPECT_EQ(promoted, expect_promoted) << (path == SimdPath::Fastest ? "fastest" : "portable");
        EXPECT_TRUE(got == expect) << (path == SimdPath::Fastest ? "fastest" : "portable") << ": labels differ";
      }
      promoted_total += expect_promoted;
      points_total += n_points;
    }
  }
  // The comparisons mean something: many points promoted, many obstacle points kept.
  EXPECT_GT(promoted_total, points_total / 10);
  EXPECT_GT(kept_obstacle, points_total / 10);
  if (!hfsd::detail::fastestIsAvx512()) std::printf("[ note ] no AVX-512 here: the fastest path is the portable one\n");
}

// The consensus leaves out a stretch when windowHasGround says its windows hold no ground
// pixel: that must never be said of a window that holds one (it would change labels), and
// should be said of a window whose groups hold none. On random label images with sparse
// ground, widths around the group size and the seam test (9 columns), every row and stretch.
TEST(ConsensusWindow, GroundGroupsFindEveryWindowWithGround) {
  std::mt19937 rng(11);
  constexpr int kHalf = 4;
  long checked = 0, empty = 0;
  for (const int cols : {1, 5, 8, 9, 15, 16, 17, 63, 130, 2048}) {
    for (const int rows : {1, 2, 3, 7}) {
      for (const double density : {0.0, 0.002, 0.02, 0.3}) {
        std::uniform_real_distribution<double> u(0.0, 1.0);
        const std::size_t step = static_cast<std::size_t>(cols) + 3;  // rows padded, as cv::Mat may be
        std::vector<std::uint8_t> lab(step * static_cast<std::size_t>(rows), hfsd::kObstacle);
        for (int r = 0; r < rows; ++r) {
          for (int c = 0; c < cols; ++c) {
            const double x = u(rng);
            lab[static_cast<std::size_t>(r) * step + static_cast<std::size_t>(c)] = x < density ? hfsd::kGround
                                                                                    : x < 0.5   ? hfsd::kObstacle
                                                                                    : x < 0.75  ? hfsd::kInvalid
                                                                                                : 5;
          }
          for (std::size_t c = static_cast<std::size_t>(cols); c < step; ++c)
            lab[static_cast<std::size_t>(r) * step + c] = hfsd::kGround;  // padding: never read
        }
        const int groups = hfsd::detail::groundGroupCount(cols);
        std::vector<std::uint8_t> flags(static_cast<std::size_t>(rows) * static_cast<std::size_t>(groups), 7);
        hfsd::detail::groundGroups(lab.data(), step, rows, cols, flags.data());
        const bool wraps = cols >= 2 * kHalf + 1;
        const auto ground = [&](int r, int c) {  // column c of row r, across the seam when it wraps
          if (c < 0 || c >= cols) {
            if (!wraps) return false;
            c = (c + cols) % cols;
          }
          return lab[static_cast<std::size_t>(r) * step + static_cast<std::size_t>(c)] == hfsd::kGround;
        };
        for (const int chunk : {8, 64, 128}) {
          for (int r = 0; r < rows; ++r) {
            for (int o = 0; o < cols; o += chunk) {
              const int m = std::min(chunk, cols - o);
              bool in_window = false, in_groups = false;
              for (int rr = std::max(r - 1, 0); rr <= std::min(r + 1, rows - 1); ++rr) {
                for (int c = o - kHalf; c < o + m + kHalf; ++c) in_window |= ground(rr, c);
                // The groups the window touches, whole.
                for (int c = o - kHalf; c < o + m + kHalf; ++c) {
                  if (!wraps && (c < 0 || c >= cols)) continue;
                  const int cc = (c + cols) % cols, g0 = cc / hfsd::detail::kGroupCols * hfsd::detail::kGroupCols;
                  for (int k = g0; k < std::min(g0 + hfsd::detail::kGroupCols, cols); ++k) in_groups |= ground(rr, k);
                }
              }
              const bool said = hfsd::detail::windowHasGround(flags.data(), rows, cols, wraps, kHalf, r, o, m);
              ASSERT_TRUE(!in_window || said) << "cols " << cols << " rows " << rows << " row " << r << " stretch " << o
                                              << "+" << m << ": a window with ground was left out";
              ASSERT_EQ(said, in_groups) << "cols " << cols << " rows " << rows << " row " << r << " stretch " << o
                                         << "+" << m;
              ++checked;
              empty += !said;
            }
          }
        }
      }
    }
  }
  EXPECT_GT(empty, checked / 10) << "the windows without ground should be many in these images";
}

}  // namespace
