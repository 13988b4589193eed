// Bad input the core must survive (issue 7): clouds with no valid return, huge clouds,
// degenerate parameters and transforms. The regressions here were found by the fuzz
// harnesses in test/fuzz (each test names the input the fuzzer found).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "label_counts.hpp"

namespace {

// A packed float32 x y z cloud.
hfsd::CloudView packed(const std::vector<float>& xyz, std::uint32_t height = 1) {
  return hfsd::packedFloatView(xyz.data(), xyz.size() / 3, 3, height);
}

TEST(Robustness, CloudsWithNoValidReturnAreAllInvalid) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (const float v : {nan, 0.0F, inf, -inf}) {
    for (const hfsd::Method m : {hfsd::Method::Paper, hfsd::Method::Local}) {
      for (const std::uint32_t height : {1U, 16U}) {  // spherical and organized
        SCOPED_TRACE(std::to_string(v) + (m == hfsd::Method::Paper ? " paper " : " local ") + std::to_string(height));
        std::vector<float> xyz(16 * 64 * 3, v);
        hfsd::Params p;
        p.method = m;
        hfsd::FreeSpaceDetector d(p);
        const hfsd::Result& r = d.detect(packed(xyz, height));
        EXPECT_EQ(r.n_points, 16U * 64U);
        EXPECT_EQ(r.n_invalid, r.n_points);
        // The per-point labels on their own (the counts above are a sum over them).
        EXPECT_EQ(static_cast<std::size_t>(std::count(r.point_labels.begin(), r.point_labels.end(), hfsd::kInvalid)),
                  r.n_points);
        EXPECT_EQ(cv::countNonZero(r.labels), 0);
      }
    }
  }
}

// Found by fuzz_detector: a point with coordinates ~1e-20 has denormal squares, so its
// rounded range can be smaller than |z| and asin(z / r) was NaN, converted to int (UB; on
// x86 the point went to row 0, the top, although it lies straight below the sensor).
TEST(Robustness, TinyPointStraightDownLandsInTheLastRow) {
  hfsd::Params p;
  p.sensor = {8, 16, 15.0F, -15.0F, {}};
  p.row_source = hfsd::RowSource::Inclination;
  p.projection = hfsd::ProjectionMode::Spherical;
  std::vector<float> xyz;
  for (int k = 1; k <= 200; ++k) {
    xyz.insert(xyz.end(), {1e-24F, 0.0F, -static_cast<float>(k) * 1e-21F});
  }
  hfsd::RangeImage img;
  hfsd::buildRangeImage(packed(xyz), p, img);
  ASSERT_EQ(img.point_pixel.size(), 200U);
  for (std::size_t i = 0; i < img.point_pixel.size(); ++i) {
    ASSERT_GE(img.point_pixel[i], 0) << i;
    EXPECT_EQ(img.point_pixel[i] / p.sensor.cols, p.sensor.rows - 1) << "point " << i << " z " << xyz[3 * i + 2];
  }
  int row = -1, col = -1;
  const hfsd::SphericalProjection proj(p.sensor);
  ASSERT_TRUE(proj.project(1e-24F, 0.0F, -3e-21F, row, col));
  EXPECT_EQ(row, p.sensor.rows - 1);
  EXPECT_FALSE(proj.project(std::numeric_limits<float>::infinity(), 0.0F, 1.0F, row, col));
}

// A valid but absurdly narrow field of view (fov_up 1e-8 degrees above fov_down) puts a
// point 30 degrees below at v ~ 1e10, beyond int: it must clamp to the last row (it went to
// row 0, or, on the fast path with an odd column count, to a negative pixel index).
TEST(Robustness, NarrowFieldOfViewClampsRowsWithoutOverflow) {
  hfsd::Params p;
  p.sensor = {3, 5, 1e-8F, 0.0F, {}};
  p.row_source = hfsd::RowSource::Inclination;
  ASSERT_EQ(hfsd::checkParams(p), "");
  const float c30 = std::cos(0.5236F), s30 = std::sin(0.5236F);
  const std::vector<float> xyz = {10 * c30, 0, -10 * s30, 10 * c30, 1, 10 * s30, 5, 5, -3};
  hfsd::RangeImage img;
  hfsd::buildRangeImage(packed(xyz), p, img);
  ASSERT_EQ(img.point_pixel.size(), 3U);
  EXPECT_EQ(img.point_pixel[0] / 5, 2);
  EXPECT_EQ(img.point_pixel[1] / 5, 0);
  EXPECT_EQ(img.point_pixel[2] / 5, 2);
  hfsd::FreeSpaceDetector d(p);
  EXPECT_EQ(d.detect(packed(xyz)).n_points, 3U);
}

// The ground height search converted (z - lo) / 2 cm to int before testing its range: a
// finite but absurd transform (z + 1e30) made that undefined behaviour (UBSan:
// float-cast-overflow, which HFSD_SANITIZE enables).
TEST(Robustness, AbsurdTransformIsHandled) {
  std::vector<float> xyz;
  for (int r = 0; r < 16; ++r) {
    for (int c = 0; c < 64; ++c) {
      const float a = 6.2831853F * static_cast<float>(c) / 64.0F, d = 3.0F + 0.5F * static_cast<float>(r);
      xyz.insert(xyz.end(), {d * std::cos(a), d * std::sin(a), -1.8F});
    }
  }
  hfsd::Params p;
  p.method = hfsd::Method::Local;
  hfsd::FreeSpaceDetector d(p);
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.translation().z() = 1.8F;  // the floor at z = 0 in the target frame
  const std::size_t ground_on_floor = d.detect(packed(xyz, 16), t).n_ground;
  EXPECT_GT(ground_on_floor, 500U);
  t.translation().z() = 1e30F;
  const hfsd::Result& r = d.detect(packed(xyz, 16), t);
  EXPECT_EQ(r.n_points, xyz.size() / 3);
  EXPECT_TRUE(hfsd_test::countsMatchLabels(r, xyz.size() / 3));
  t.translation().z() = std::numeric_limits<float>::infinity();
  EXPECT_THROW(d.detect(packed(xyz, 16), t), hfsd::InvalidInput);
}

// rows x cols is bounded: dynamic_reconfigure allows rows 4096 and cols 65536, which would
// ask for ~8 GB of image buffers on the next cloud (OOM-killing the whole manager).
TEST(Robustness, HugeImageIsRefused) {
  hfsd::Params p;
  p.sensor.rows = 4096;
  p.sensor.cols = 65536;
  EXPECT_NE(hfsd::checkParams(p).find("pixels exceeds"), std::string::npos) << hfsd::checkParams(p);
  p.sensor.rows = 128;
  p.sensor.cols = 4096;
  EXPECT_EQ(hfsd::checkParams(p), "");
  p.sensor.rows = 2048;
  p.sensor.cols = 2048;
  EXPECT_EQ(hfsd::checkParams(p), "");  // exactly the limit
  p.sensor.cols = 2049;
  EXPECT_NE(hfsd::checkParams(p), "");
}

// Height 1 and width 10 million: with a buffer that small it is refused by the size check
// before anything is allocated; one that really holds 10 million points is refused by
// max_points (default 2^22) and processed with max_points raised.
TEST(Robustness, TenMillionPoints) {
  std::vector<float> small(30, 1.0F);
  hfsd::CloudView v = packed(small);
  v.width = 10000000;
  v.row_step = v.width * v.point_step;
  EXPECT_EQ(hfsd::checkCloud(v), "data holds 120 bytes < row_step 120000000 * height 1 = 120000000");
  hfsd::FreeSpaceDetector d;
  EXPECT_THROW(d.detect(v), hfsd::InvalidInput);

  const std::size_t n = 10000000;
  std::vector<float> xyz(3 * n);
  std::uint32_t s = 12345;
  for (std::size_t i = 0; i < n; ++i) {  // a floor 1.8 m below and every 4th point a wall
    s = s * 1664525U + 1013904223U;
    const float a = static_cast<float>(s >> 8) * (6.2831853F / 16777216.0F);
    const float dist = 2.0F + static_cast<float>(i % 997) * 0.03F;
    xyz[3 * i] = dist * std::cos(a);
    xyz[3 * i + 1] = dist * std::sin(a);
    xyz[3 * i + 2] = i % 4 == 0 ? static_cast<float>(i % 13) * 0.2F - 1.8F : -1.8F;
  }
  EXPECT_THROW(d.detect(packed(xyz)), hfsd::InvalidInput) << "10 million points > max_points 2^22";
  hfsd::Params big;
  big.max_points = static_cast<int>(n);
  d.setParams(big);
  const hfsd::Result& r = d.detect(packed(xyz));
  EXPECT_EQ(r.n_points, n);
  EXPECT_EQ(r.point_labels.size(), n);
  EXPECT_TRUE(hfsd_test::countsMatchLabels(r, n));
  EXPECT_GT(r.n_ground, 0U);
}

}  // namespace
