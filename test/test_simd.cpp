// The hand-written AVX-512 paths of the core against the portable loops they stand for: the
// same outputs, bit for bit, on inputs that hit every rule's boundary, NaN and invalid
// pixels, and row lengths with partial vectors. Skipped (with the reason) on a CPU without
// AVX-512, where only the portable loops run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "hfsd/params.hpp"
#include "hfsd/range_image.hpp"
#include "height_histogram.hpp"
#include "local_walk.hpp"

namespace {

using hfsd::detail::ColumnState;
using hfsd::detail::LocalRule;
using hfsd::detail::SimdPath;

// Per-column state of the walk for n columns, as classifyLocal starts it.
struct Walk {
  std::vector<float> z, d, run, base, lo, hi;
  std::vector<std::uint8_t> has_run, open;
  explicit Walk(int n, float ground)
      : z(n, ground), d(n, 0.0F), run(n, 0.0F), base(n, ground), lo(n, 0.0F), hi(n, 0.0F), has_run(n, 0), open(n, 0) {}
  ColumnState state() {
    return {z.data(), d.data(), run.data(), base.data(), has_run.data(), open.data(), lo.data(), hi.data()};
  }
  template <class T>
  static bool same(const std::vector<T>& a, const std::vector<T>& b) {
    return std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
  }
  bool operator==(const Walk& o) const {
    return same(z, o.z) && same(d, o.d) && same(run, o.run) && same(base, o.base) && same(lo, o.lo) &&
           same(hi, o.hi) && same(has_run, o.has_run) && same(open, o.open);
  }
};

LocalRule ruleOf(const hfsd::Params& p) {
  return {p.tight_tolerance,   p.height_tolerance, p.tolerance_slope, p.local_normal_z_min,
          p.step_height,       p.step_normal_z_min, p.reflection_depth, p.reflection_depth > 0.0F ? 1.0F : 0.0F,
          p.height_noise,      p.max_gradient};
}

TEST(Avx512, WalkRowMatchesThePortableLoopBitForBit) {
  if (!hfsd::detail::walkRowHasAvx512()) {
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
  const std::vector<Case> cases = {{"defaults", ruleOf(defaults), defaults.min_step_surface},
                                   {"no step runs", ruleOf(defaults), 0.0F},
                                   {"no reflections", no_reflections, defaults.min_step_surface},
                                   {"zero tolerances", zero_tolerances, 0.5F}};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  std::size_t labels_seen[8] = {};
  for (const Case& k : cases) {
    // Heights on a 1 cm grid and normals at the thresholds themselves: comparisons that are
    // equal, not just near.
    const float normals[] = {nan, 0.0F, k.q.lnz, k.q.snz, hfsd::detail::kWallNormalZ, 1.0F, -k.q.lnz, -1.0F};
    for (const int n : {1, 7, 16, 17, 40, 255}) {
      SCOPED_TRACE(k.name + ", " + std::to_string(n) + " columns");
      Walk fast(n, defaults.ground_height), portable(n, defaults.ground_height);
      std::vector<float> dist(n), zt(n), nz(n);
      std::vector<std::uint8_t> lab_fast(n), lab_portable(n);
      std::size_t wrong_rows = 0;
      for (int row = 0; row < 120; ++row) {
        for (int c = 0; c < n; ++c) {
          const float r = u(rng);
          dist[c] = r < 0.1F ? -1.0F : 0.25F * static_cast<float>(row) + std::floor(u(rng) * 40.0F) * 0.01F;
          // Mostly near the floor, sometimes a step up (a pallet top) or far below.
          const float level = r < 0.6F ? 0.0F : r < 0.85F ? 0.15F : r < 0.95F ? 0.5F : -0.6F;
          zt[c] = defaults.ground_height + level + std::floor(u(rng) * 8.0F - 4.0F) * 0.01F;
          nz[c] = u(rng) < 0.5F ? normals[static_cast<int>(u(rng) * 8.0F) % 8] : u(rng) * 2.0F - 1.0F;
        }
        ColumnState sf = fast.state(), sp = portable.state();
        hfsd::detail::walkRow(k.q, n, dist.data(), zt.data(), nz.data(), sf, k.min_step, lab_fast.data(),
                              SimdPath::Fastest);
        hfsd::detail::walkRow(k.q, n, dist.data(), zt.data(), nz.data(), sp, k.min_step, lab_portable.data(),
                              SimdPath::Portable);
        wrong_rows += lab_fast != lab_portable || !(fast == portable);
        for (const std::uint8_t l : lab_portable) ++labels_seen[l & 7];
      }
      EXPECT_EQ(wrong_rows, 0U) << "rows whose labels or column state differ";
    }
  }
  // The inputs reached every label the walk writes: invalid, ground, obstacle, tentative and
  // both run-closing marks.
  for (const std::uint8_t l : {0, 1, 2, 3, 5, 6}) EXPECT_GT(labels_seen[l], 0U) << "label " << int(l);
}

// A spinning sensor 1 m above a floor at the configured ground height, a wall at 9-11 m
// around it, and a tenth of the returns missing: real normals, depth jumps, incomplete
// stencils and floor pixels for the ground height histogram.
hfsd::RangeImage sceneImage(int rows, int cols, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  hfsd::RangeImage img;
  for (cv::Mat* m : {&img.x, &img.y, &img.z, &img.range}) m->create(rows, cols, CV_32F);
  img.valid.create(rows, cols, CV_8U);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const float az = 6.2831853F * static_cast<float>(c) / static_cast<float>(cols);
      const float el = 0.35F - 0.8F * static_cast<float>(r) / static_cast<float>(std::max(rows - 1, 1));
      const float wall = 9.0F + 2.0F * u(rng);
      const float floor = el < -0.01F ? 1.0F / std::sin(-el) : 1e9F;
      float range = std::min(wall / std::cos(el), floor) * (1.0F + 0.002F * (u(rng) - 0.5F));
      if (u(rng) < 0.1F) range = 0.0F;  // no return
      img.range.at<float>(r, c) = range;
      img.x.at<float>(r, c) = range * std::cos(el) * std::cos(az);
      img.y.at<float>(r, c) = range * std::cos(el) * std::sin(az);
      img.z.at<float>(r, c) = range * std::sin(el);
      img.valid.at<std::uint8_t>(r, c) = range > 0.0F ? 255 : 0;
    }
  }
  return img;
}

struct NormalsOut {
  cv::Mat nz, has, zt, dist;
  std::vector<std::uint32_t> counts;
};

bool sameBits(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

TEST(Avx512, NormalsKernelMatchesThePortableKernelBitForBit) {
  if (!hfsd::detail::haveAvx512()) {
    GTEST_SKIP() << "this CPU has no AVX-512 F/BW/VL/DQ: only the portable kernel runs here";
  }
  const hfsd::Params p;
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = (Eigen::AngleAxisf(0.02F, Eigen::Vector3f::UnitX()) * Eigen::AngleAxisf(-0.01F, Eigen::Vector3f::UnitY()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3f(0.3F, -0.1F, p.ground_height + 1.0F);
  std::mt19937 rng(3);
  std::size_t counted = 0, with_normal = 0;
  // Widths with no full strip, a partial last strip, exactly one; the seam wraps in each.
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(3, 2), cv::Size(16, 3), cv::Size(17, 5), cv::Size(40, 7),
                              cv::Size(100, 16), cv::Size(1029, 64)}) {
    const hfsd::RangeImage img = sceneImage(size.height, size.width, rng);
    for (const bool local : {true, false}) {  // distances and histogram (local) or not (paper)
      for (const int threads : {1, 3}) {
        SCOPED_TRACE(std::to_string(size.width) + " x " + std::to_string(size.height) + (local ? ", local" : ", paper") +
                     ", threads " + std::to_string(threads));
        NormalsOut out[2];
        for (int k = 0; k < 2; ++k) {
          hfsd::detail::HeightHistogram hist = hfsd::detail::histogramFor(p);
          out[k].counts.assign(static_cast<std::size_t>(threads) * hfsd::detail::kHistogramCopies * hist.stride(), 0);
          hist.counts = out[k].counts.data();
          hfsd::detail::computeNormalsInTarget(img, T, out[k].nz, out[k].has, out[k].zt, nullptr,
                                               local ? p.stencil_range_ratio : 0.0F, local ? &out[k].dist : nullptr,
                                               threads, local ? &hist : nullptr,
                                               k == 0 ? SimdPath::Fastest : SimdPath::Portable);
          // Counters [0, bins) summed over bands and copies (the last one is not kept by both).
          std::vector<std::uint32_t> sum(static_cast<std::size_t>(hist.bins), 0);
          for (std::size_t i = 0; i < out[k].counts.size(); ++i) {
            const std::size_t b = i % hist.stride();
            if (b < sum.size()) sum[b] += out[k].counts[i];
          }
          out[k].counts = sum;
        }
        EXPECT_TRUE(sameBits(out[0].nz, out[1].nz)) << "normal_z";
        EXPECT_TRUE(sameBits(out[0].has, out[1].has)) << "has_normal";
        EXPECT_TRUE(sameBits(out[0].zt, out[1].zt)) << "z_target";
        if (local) {
          EXPECT_TRUE(sameBits(out[0].dist, out[1].dist)) << "horizontal distance";
        }
        EXPECT_EQ(out[0].counts, out[1].counts) << "ground height histogram";
        for (const std::uint32_t n : out[1].counts) counted += n;
        with_normal += static_cast<std::size_t>(cv::countNonZero(out[1].has));
      }
    }
  }
  EXPECT_GT(with_normal, 10000U);  // the scenes had complete stencils
  EXPECT_GT(counted, 1000U);       // and floor pixels the histogram counted
}

}  // namespace
