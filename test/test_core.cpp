// Unit tests of the core that need no scene: views, parameters, projection, normals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/param_table.hpp"
#include "hfsd/surface_normals.hpp"
#include "core/normals_in_target.hpp"  // the fused kernel (internal)

namespace {

using hfsd::CloudView;
using hfsd::FieldType;

struct Xyz {
  float x, y, z;
};

// Writes points into a byte buffer with x, y, z at the given offsets (float32).
std::vector<std::uint8_t> packPoints(const std::vector<Xyz>& pts, std::uint32_t step, std::uint32_t ox,
                                     std::uint32_t oy, std::uint32_t oz) {
  std::vector<std::uint8_t> buf(pts.size() * step, 0xAB);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    std::memcpy(&buf[i * step + ox], &pts[i].x, 4);
    std::memcpy(&buf[i * step + oy], &pts[i].y, 4);
    std::memcpy(&buf[i * step + oz], &pts[i].z, 4);
  }
  return buf;
}

CloudView viewOf(const std::vector<std::uint8_t>& buf, std::uint32_t w, std::uint32_t h, std::uint32_t step,
                 std::uint32_t ox = 0, std::uint32_t oy = 4, std::uint32_t oz = 8) {
  CloudView v;
  v.data = buf.data();
  v.data_size = buf.size();
  v.width = w;
  v.height = h;
  v.point_step = step;
  v.row_step = w * step;
  v.x = {ox, FieldType::Float32, true};
  v.y = {oy, FieldType::Float32, true};
  v.z = {oz, FieldType::Float32, true};
  return v;
}

std::string errorOf(const CloudView& v) { return hfsd::checkCloud(v); }

TEST(CloudView, AcceptsWellFormedCloud) {
  std::vector<std::uint8_t> buf = packPoints({{1, 2, 3}, {4, 5, 6}}, 16, 0, 4, 8);
  EXPECT_EQ(errorOf(viewOf(buf, 2, 1, 16)), "");
  const CloudView v = viewOf(buf, 2, 1, 16);
  EXPECT_FLOAT_EQ(hfsd::readField(v.point(0, 1), v.y), 5.0F);
}

TEST(CloudView, RejectsMissingField) {
  std::vector<std::uint8_t> buf(32);
  CloudView v = viewOf(buf, 2, 1, 16);
  v.z.present = false;
  EXPECT_EQ(errorOf(v), "field 'z' missing");
  v.z.present = true;
  v.x.present = false;
  EXPECT_EQ(errorOf(v), "field 'x' missing");
}

TEST(CloudView, RejectsPointStepTooSmall) {
  std::vector<std::uint8_t> buf(16);
  CloudView v = viewOf(buf, 2, 1, 8);
  EXPECT_EQ(errorOf(v), "point_step 8 < 12 bytes needed by the x, y, z fields");
  v = viewOf(buf, 1, 1, 16);
  v.z = {12, FieldType::Float64, true};  // 12 + 8 > 16
  EXPECT_NE(errorOf(v).find("point_step 16 < 20"), std::string::npos) << errorOf(v);
}

TEST(CloudView, RejectsShortBufferBigEndianAndEmpty) {
  std::vector<std::uint8_t> buf(16 * 10);
  CloudView v = viewOf(buf, 10, 1, 16);
  v.data_size = 16 * 9;
  EXPECT_NE(errorOf(v).find("data holds 144 bytes < row_step 160 * height 1"), std::string::npos) << errorOf(v);
  v = viewOf(buf, 10, 1, 16);
  v.is_bigendian = true;
  EXPECT_EQ(errorOf(v), "big-endian point data is not supported");
  v = viewOf(buf, 0, 1, 16);
  EXPECT_NE(errorOf(v).find("empty cloud"), std::string::npos);
  v = viewOf(buf, 10, 1, 16);
  v.row_step = 100;
  EXPECT_NE(errorOf(v).find("row_step 100 < width 10 * point_step 16"), std::string::npos) << errorOf(v);
  v = viewOf(buf, 10, 1, 16);
  v.data = nullptr;
  EXPECT_NE(errorOf(v).find("null"), std::string::npos);
}

TEST(CloudView, DetectorThrowsNamedErrorOnBadCloud) {
  std::vector<std::uint8_t> buf(16 * 4);
  CloudView v = viewOf(buf, 4, 1, 16);
  v.y.present = false;
  hfsd::FreeSpaceDetector det;
  try {
    det.detect(v);
    FAIL() << "expected InvalidInput";
  } catch (const hfsd::InvalidInput& e) {
    EXPECT_STREQ(e.what(), "field 'y' missing");
  }
}

TEST(Params, DefaultsAreValidAndThePapersWhereThePaperHasOne) {
  const hfsd::Params p;
  EXPECT_EQ(hfsd::checkParams(p), "");
  EXPECT_FLOAT_EQ(p.normal_z_min, 0.90F);
  EXPECT_FLOAT_EQ(p.sigma_factor, 1.0F);
  EXPECT_EQ(p.sensor.rows, 64);
  EXPECT_EQ(p.sensor.cols, 2048);
  EXPECT_EQ(p.method, hfsd::Method::Local);
  EXPECT_EQ(p.row_source, hfsd::RowSource::Auto);
}

TEST(Params, RejectsBadValuesWithMessage) {
  hfsd::Params p;
  p.normal_z_min = 1.5F;
  EXPECT_NE(hfsd::checkParams(p).find("normal_z_min 1.5 must be in [0, 1]"), std::string::npos);
  p = hfsd::Params();
  p.sensor.rows = 0;
  EXPECT_NE(hfsd::checkParams(p).find("rows 0"), std::string::npos);
  p = hfsd::Params();
  p.sensor.fov_up_deg = -30.0F;
  EXPECT_NE(hfsd::checkParams(p).find("must be greater than fov_down"), std::string::npos);
  p = hfsd::Params();
  p.max_range = 0.5F;
  p.min_range = 1.0F;
  EXPECT_NE(hfsd::checkParams(p).find("max_range"), std::string::npos);
  p = hfsd::Params();
  p.sigma_factor = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(hfsd::checkParams(p).find("sigma_factor"), std::string::npos);
  p.sigma_factor = 1.0F;
  EXPECT_THROW(hfsd::FreeSpaceDetector{p}.setParams([] {
    hfsd::Params q;
    q.normal_z_min = -0.1F;
    return q;
  }()),
               hfsd::InvalidInput);
}

TEST(Params, SetParamsKeepsOldValuesOnError) {
  hfsd::FreeSpaceDetector det;
  hfsd::Params bad;
  bad.sensor.cols = 0;
  EXPECT_THROW(det.setParams(bad), hfsd::InvalidInput);
  EXPECT_EQ(det.params().sensor.cols, 2048);
}

TEST(Params, SensorPresets) {
  const hfsd::SensorModel k = hfsd::sensorPreset("kitti");
  EXPECT_EQ(k.rows, 64);
  EXPECT_EQ(k.cols, 2048);
  EXPECT_FLOAT_EQ(k.fov_up_deg, 2.0F);
  EXPECT_FLOAT_EQ(k.fov_down_deg, -24.9F);
  EXPECT_EQ(hfsd::sensorPreset("vlp16").rows, 16);
  const hfsd::SensorModel os0 = hfsd::sensorPreset("os0-128");
  EXPECT_EQ(os0.rows, 128);
  EXPECT_FLOAT_EQ(os0.fov_up_deg, 45.0F);
  EXPECT_EQ(hfsd::sensorPreset("os1-32").rows, 32);
  EXPECT_EQ(hfsd::sensorPreset("os2-64").rows, 64);
  try {
    hfsd::sensorPreset("vls128");
    FAIL();
  } catch (const hfsd::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("unknown sensor preset 'vls128'"), std::string::npos);
  }
  EXPECT_EQ(hfsd::parseMethod("paper"), hfsd::Method::Paper);
  EXPECT_THROW(hfsd::parseMethod("magic"), hfsd::InvalidInput);
  EXPECT_EQ(hfsd::parseProjection("spherical"), hfsd::ProjectionMode::Spherical);
}

TEST(SphericalProjection, KMatrixPixelCentresRoundTrip) {
  const hfsd::SphericalProjection proj(hfsd::sensorPreset("kitti"));
  EXPECT_FLOAT_EQ(proj.cPhi(), 1024.0F);
  EXPECT_NEAR(proj.deltaPhi(), -2.0 * M_PI / 2048.0, 1e-9);
  for (int row : {0, 17, 63}) {
    for (int col : {0, 1, 1023, 1024, 2047}) {
      float phi, theta;
      proj.pixelToAngles(row, col, phi, theta);
      const float x = 10.0F * std::cos(theta) * std::cos(phi);
      const float y = 10.0F * std::cos(theta) * std::sin(phi);
      const float z = 10.0F * std::sin(theta);
      int r, c;
      ASSERT_TRUE(proj.project(x, y, z, r, c));
      EXPECT_EQ(r, row);
      EXPECT_EQ(c, col);
    }
  }
  // Straight ahead is the middle column; +y (left) is left of it; above fov clamps to row 0.
  int r, c;
  proj.project(10.0F, 0.0F, 0.0F, r, c);
  EXPECT_EQ(c, 1024);
  proj.project(0.0F, 10.0F, 0.0F, r, c);
  EXPECT_EQ(c, 512);
  proj.project(1.0F, 0.0F, 5.0F, r, c);
  EXPECT_EQ(r, 0);
  proj.project(1.0F, 0.0F, -5.0F, r, c);
  EXPECT_EQ(r, 63);
  EXPECT_FALSE(proj.project(0.0F, 0.0F, 0.0F, r, c));
}

TEST(RangeImage, NearestRangeWinsAndInvalidPointsMapNowhere) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  // Two points on the same ray (same pixel), one NaN, one Inf, one zero, one too far.
  const std::vector<Xyz> pts = {{20, 0, 0}, {10, 0, 0}, {nan, 1, 1}, {inf, 0, 0}, {0, 0, 0}, {500, 0, 1}};
  auto buf = packPoints(pts, 16, 0, 4, 8);
  hfsd::Params p;
  p.max_range = 300.0F;
  p.row_source = hfsd::RowSource::Inclination;
  hfsd::RangeImage img;
  hfsd::buildRangeImage(viewOf(buf, 6, 1, 16), p, img);
  ASSERT_TRUE(img.projected);
  ASSERT_EQ(img.point_pixel.size(), 6U);
  EXPECT_EQ(img.point_pixel[0], img.point_pixel[1]);
  ASSERT_GE(img.point_pixel[1], 0);
  EXPECT_FLOAT_EQ(img.x.ptr<float>()[img.point_pixel[1]], 10.0F);
  EXPECT_FLOAT_EQ(img.range.ptr<float>()[img.point_pixel[1]], 10.0F);
  for (int i = 2; i < 6; ++i) EXPECT_EQ(img.point_pixel[i], -1) << "point " << i;
  EXPECT_EQ(cv::countNonZero(img.valid), 1);
}

TEST(RangeImage, OrganizedUsedAsIsOrTransposed) {
  // 3 rows x 4 columns, point (r, c) = (r + 1, c + 1, 1).
  std::vector<Xyz> pts;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) pts.push_back({float(r + 1), float(c + 1), 1.0F});
  auto buf = packPoints(pts, 12, 0, 4, 8);
  hfsd::Params p;
  hfsd::RangeImage img;
  hfsd::buildRangeImage(viewOf(buf, 4, 3, 12), p, img);
  EXPECT_FALSE(img.projected);
  ASSERT_EQ(img.rows(), 3);
  ASSERT_EQ(img.cols(), 4);
  EXPECT_FLOAT_EQ(img.x.at<float>(2, 1), 3.0F);
  EXPECT_FLOAT_EQ(img.y.at<float>(2, 1), 2.0F);
  EXPECT_EQ(img.xyz().at<cv::Vec3f>(2, 1), cv::Vec3f(3.0F, 2.0F, 1.0F));
  EXPECT_EQ(img.point_pixel[2 * 4 + 1], 2 * 4 + 1);

  p.organized_transposed = true;  // cloud rows are firings, columns lasers
  hfsd::buildRangeImage(viewOf(buf, 4, 3, 12), p, img);
  ASSERT_EQ(img.rows(), 4);
  ASSERT_EQ(img.cols(), 3);
  EXPECT_FLOAT_EQ(img.x.at<float>(1, 2), 3.0F);  // cloud (2, 1) -> image (1, 2)
  EXPECT_EQ(img.point_pixel[2 * 4 + 1], 1 * 3 + 2);

  p = hfsd::Params();
  p.projection = hfsd::ProjectionMode::Organized;
  auto flat = packPoints(pts, 12, 0, 4, 8);
  EXPECT_THROW(hfsd::buildRangeImage(viewOf(flat, 12, 1, 12), p, img), hfsd::InvalidInput);
}

TEST(RangeImage, EveryPointSizeAndOffsetReadExactly) {
  // Organized rows of 29 points (three runs of eight and a rest) in every point size with a
  // fast path, x at offsets 0 and 16 where it fits: each point's x, y, z in the image, bit for
  // bit, whichever way the row was read. Sizes that leave no 16 bytes after x (12; 16 with x
  // at 4) take the point-by-point path and must agree as well.
  const int w = 29, h = 3;
  std::vector<Xyz> pts;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-40.0F, 40.0F);
  for (int i = 0; i < w * h; ++i) pts.push_back({u(rng), u(rng), u(rng) + 50.0F});  // z > 0: every point valid
  struct Layout {
    std::uint32_t step, ox;
  };
  for (const Layout l : {Layout{12, 0}, Layout{16, 0}, Layout{16, 4}, Layout{32, 0}, Layout{32, 16}, Layout{48, 0},
                         Layout{48, 16}, Layout{48, 32}, Layout{20, 0}}) {
    SCOPED_TRACE("point_step " + std::to_string(l.step) + ", x at " + std::to_string(l.ox));
    const auto buf = packPoints(pts, l.step, l.ox, l.ox + 4, l.ox + 8);
    hfsd::Params p;
    hfsd::RangeImage img;
    hfsd::buildRangeImage(viewOf(buf, w, h, l.step, l.ox, l.ox + 4, l.ox + 8), p, img);
    ASSERT_EQ(img.rows(), h);
    ASSERT_EQ(img.cols(), w);
    std::size_t wrong = 0;
    for (int i = 0; i < w * h; ++i) {
      const int r = i / w, c = i % w;
      wrong += std::memcmp(&img.x.at<float>(r, c), &pts[i].x, 4) != 0 ||
               std::memcmp(&img.y.at<float>(r, c), &pts[i].y, 4) != 0 ||
               std::memcmp(&img.z.at<float>(r, c), &pts[i].z, 4) != 0 || img.point_pixel[i] != i;
    }
    EXPECT_EQ(wrong, 0U);
  }
}

TEST(RangeImage, Float64CoordinatesAccepted) {
  std::vector<std::uint8_t> buf(2 * 32, 0);
  const double a[3] = {5.0, 1.0, -1.0}, b[3] = {6.0, -1.0, -1.0};
  std::memcpy(&buf[4], a, 24);
  std::memcpy(&buf[32 + 4], b, 24);
  CloudView v = viewOf(buf, 2, 1, 32);
  v.x = {4, FieldType::Float64, true};
  v.y = {12, FieldType::Float64, true};
  v.z = {20, FieldType::Float64, true};
  hfsd::RangeImage img;
  hfsd::buildRangeImage(v, hfsd::Params(), img);
  ASSERT_GE(img.point_pixel[1], 0);
  EXPECT_FLOAT_EQ(img.x.ptr<float>()[img.point_pixel[1]], 6.0F);
}

// An analytic tilted plane z = 0.1 x in a small organized image: every interior normal is
// the plane's, and a hole removes the normals of its 3x3 neighbourhood only.
TEST(SurfaceNormals, PlaneNormalAndHoleNeighbourhood) {
  hfsd::RangeImage img;
  const int rows = 8, cols = 16;
  for (cv::Mat* m : {&img.x, &img.y, &img.z, &img.range}) m->create(rows, cols, CV_32F);
  img.valid.create(rows, cols, CV_8U);
  img.valid.setTo(255);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const float x = 2.0F + 0.3F * r, y = 0.2F * c;
      img.range.at<float>(r, c) = std::sqrt(x * x + y * y + 0.01F * x * x);
      img.x.at<float>(r, c) = x;
      img.y.at<float>(r, c) = y;
      img.z.at<float>(r, c) = 0.1F * x;
    }
  img.valid.at<std::uint8_t>(4, 8) = 0;
  img.range.at<float>(4, 8) = 0.0F;
  cv::Mat n, has;
  hfsd::computeSurfaceNormals(img, n, has, /*wrap_columns=*/false);
  const cv::Vec3f expect = cv::normalize(cv::Vec3f(-0.1F, 0.0F, 1.0F));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const bool near_hole = std::abs(r - 4) <= 1 && std::abs(c - 8) <= 1;
      EXPECT_EQ(has.at<std::uint8_t>(r, c) != 0, !near_hole) << r << "," << c;
      if (!near_hole) {
        const cv::Vec3f v = n.at<cv::Vec3f>(r, c);
        EXPECT_NEAR(std::abs(v.dot(expect)), 1.0F, 1e-4F) << r << "," << c;
      }
    }
}

// The fast projection (polynomial atan2 with exact re-evaluation near pixel borders) must
// give exactly the pixel of SphericalProjection::project, also for points on the borders.
TEST(SphericalProjection, FastPathGivesTheExactPixels) {
  hfsd::Params p;  // KITTI preset
  p.row_source = hfsd::RowSource::Inclination;
  const hfsd::SphericalProjection proj(p.sensor);
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-60.0F, 60.0F), h(-4.0F, 2.0F), jitter(-2e-4F, 2e-4F);
  std::vector<Xyz> pts;
  for (int i = 0; i < 20000; ++i) pts.push_back({u(rng), u(rng), h(rng)});
  for (int row = 0; row < p.sensor.rows; row += 3) {
    for (int col = 0; col < p.sensor.cols; col += 7) {
      float phi, theta;  // a pixel corner: both borders at once, plus a hair either side
      proj.pixelToAngles(row, col, phi, theta);
      phi -= 0.5F * proj.deltaPhi();
      theta -= 0.5F * proj.deltaTheta();
      phi += jitter(rng) * 0.01F;
      const float r = 5.0F + static_cast<float>(col % 50);
      pts.push_back({r * std::cos(theta) * std::cos(phi), r * std::cos(theta) * std::sin(phi), r * std::sin(theta)});
    }
  }
  auto buf = packPoints(pts, 12, 0, 4, 8);
  hfsd::RangeImage img;
  hfsd::buildRangeImage(viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 12), p, img);
  ASSERT_FALSE(img.rows_from_order);
  ASSERT_GT(pts.size(), 25000U);
  ASSERT_EQ(img.point_pixel.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    int r, c;
    ASSERT_TRUE(proj.project(pts[i].x, pts[i].y, pts[i].z, r, c));
    ASSERT_EQ(img.point_pixel[i], r * p.sensor.cols + c) << "point " << i;
  }
}

// Rows from the firing order: a ring starts where the sweep crosses +x from right to left.
TEST(RangeImage, RowsFromFiringOrder) {
  hfsd::Params p;
  p.sensor = {4, 360, 10.0F, -30.0F, {}};
  p.row_source = hfsd::RowSource::FiringOrder;
  std::vector<Xyz> pts;
  for (int ring = 0; ring < 4; ++ring) {
    // Start just left of straight ahead, sweep counter-clockwise, end just right of it.
    for (int k = 0; k < 350; ++k) {
      const float phi = (0.5F + static_cast<float>(k)) * 2.0F * 3.14159265F / 350.0F;
      const float elev = 0.02F * static_cast<float>(ring);  // inclinations all in one row band
      pts.push_back({10.0F * std::cos(phi), 10.0F * std::sin(phi), elev});
    }
  }
  auto buf = packPoints(pts, 12, 0, 4, 8);
  hfsd::RangeImage img;
  hfsd::buildRangeImage(viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 12), p, img);
  ASSERT_TRUE(img.rows_from_order);
  for (int ring = 0; ring < 4; ++ring) {
    EXPECT_EQ(img.point_pixel[ring * 350 + 10] / 360, ring);
    EXPECT_EQ(img.point_pixel[ring * 350 + 340] / 360, ring);
  }
  // Three rings for a four-row image: an error naming both counts; auto falls back.
  pts.resize(3 * 350);
  buf = packPoints(pts, 12, 0, 4, 8);
  try {
    hfsd::buildRangeImage(viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 12), p, img);
    FAIL() << "expected InvalidInput";
  } catch (const hfsd::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("gives 3 rings, the image has 4 rows"), std::string::npos) << e.what();
  }
  p.row_source = hfsd::RowSource::Auto;
  hfsd::buildRangeImage(viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 12), p, img);
  EXPECT_FALSE(img.rows_from_order);
}

// The detector's fused kernel equals the OpenCV reference (six Scharr convolutions, cross
// product, normalisation) followed by the rotation into the target frame: one image, several
// sizes (the kernel sweeps 256-column chunks; a single row or column replicates / wraps onto
// itself), with and without the distance output.
void expectFusedKernelMatchesReference(int rows, int cols) {
  SCOPED_TRACE(std::to_string(rows) + " x " + std::to_string(cols));
  hfsd::RangeImage img;
  for (cv::Mat* m : {&img.x, &img.y, &img.z, &img.range}) m->create(rows, cols, CV_32F);
  img.valid.create(rows, cols, CV_8U);
  img.valid.setTo(255);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const float phi = 6.2831853F * (c + 0.5F) / cols, d = 3.0F + 0.4F * r;
      img.x.at<float>(r, c) = d * std::cos(phi);
      img.y.at<float>(r, c) = d * std::sin(phi);
      img.z.at<float>(r, c) = -1.5F + 0.2F * std::sin(0.7F * d) + 0.05F * std::cos(3.0F * phi);
      img.range.at<float>(r, c) = std::hypot(d, img.z.at<float>(r, c));
    }
  const int holes = std::min(40, rows * cols / 8);
  for (int k = 0; k < holes; ++k) {
    const int r = (k * 7) % rows, c = (k * 37) % cols;
    img.valid.at<std::uint8_t>(r, c) = 0;
    img.x.at<float>(r, c) = img.y.at<float>(r, c) = img.z.at<float>(r, c) = img.range.at<float>(r, c) = 0.0F;
  }
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.rotate(Eigen::AngleAxisf(0.17F, Eigen::Vector3f::UnitY()) * Eigen::AngleAxisf(-0.05F, Eigen::Vector3f::UnitX()));
  T.translation() = Eigen::Vector3f(0.3F, -0.1F, 1.8F);

  cv::Mat ref_n, ref_has;
  hfsd::computeSurfaceNormals(img, ref_n, ref_has);
  cv::Mat nz, has, zt, n3;
  hfsd::detail::computeNormalsInTarget(img, T, {}, {nz, has, zt, &n3});
  cv::Mat nz2, has2, zt2, dist;  // the variant the local method runs: distances, no normals
  hfsd::detail::computeNormalsInTarget(img, T, {}, {nz2, has2, zt2, nullptr, &dist});
  int with_normal = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      ASSERT_EQ(has.at<std::uint8_t>(r, c), ref_has.at<std::uint8_t>(r, c)) << r << "," << c;
      ASSERT_EQ(has2.at<std::uint8_t>(r, c), has.at<std::uint8_t>(r, c)) << r << "," << c;
      const Eigen::Vector3f p(img.x.at<float>(r, c), img.y.at<float>(r, c), img.z.at<float>(r, c));
      if (img.valid.at<std::uint8_t>(r, c)) {
        EXPECT_NEAR(zt.at<float>(r, c), (T * p).z(), 1e-5F);
        EXPECT_NEAR(dist.at<float>(r, c), (T * p).head<2>().norm(), 1e-5F);
      } else {
        EXPECT_EQ(dist.at<float>(r, c), -1.0F);
      }
      EXPECT_EQ(zt2.at<float>(r, c), zt.at<float>(r, c));
      if (!has.at<std::uint8_t>(r, c)) {
        EXPECT_TRUE(std::isnan(nz.at<float>(r, c))) << r << "," << c;
        continue;
      }
      ++with_normal;
      const cv::Vec3f rn = ref_n.at<cv::Vec3f>(r, c);
      const Eigen::Vector3f expect = T.linear() * Eigen::Vector3f(rn[0], rn[1], rn[2]);
      const cv::Vec3f got = n3.at<cv::Vec3f>(r, c);
      EXPECT_NEAR(got[0], expect.x(), 1e-5F);
      EXPECT_NEAR(got[1], expect.y(), 1e-5F);
      EXPECT_NEAR(got[2], expect.z(), 1e-5F);
      EXPECT_FLOAT_EQ(nz.at<float>(r, c), got[2]);
      EXPECT_EQ(nz2.at<float>(r, c), nz.at<float>(r, c));  // bit-equal across the variants
    }
  if (rows >= 8 && cols >= 8) {
    EXPECT_GT(with_normal, rows * cols / 2);
  }
}

TEST(SurfaceNormals, FusedKernelMatchesOpenCvReference) {
  expectFusedKernelMatchesReference(24, 96);
  expectFusedKernelMatchesReference(9, 600);  // three column chunks, the last partial
  expectFusedKernelMatchesReference(5, 512);  // exactly two chunks
  expectFusedKernelMatchesReference(2, 257);  // a chunk of one column at the seam
  expectFusedKernelMatchesReference(1, 300);  // one row: replicated above and below
  expectFusedKernelMatchesReference(6, 1);    // one column: its own neighbour
}

TEST(Params, LocalMethodParametersValidated) {
  hfsd::Params p;
  p.method = hfsd::parseMethod("local");
  EXPECT_EQ(hfsd::checkParams(p), "");
  p.height_tolerance = -0.1F;
  EXPECT_NE(hfsd::checkParams(p).find("height_tolerance -0.1 must be in [0, 100]"), std::string::npos);
  p = hfsd::Params();
  p.step_normal_z_min = 2.0F;
  EXPECT_NE(hfsd::checkParams(p).find("step_normal_z_min"), std::string::npos);
  EXPECT_STREQ(hfsd::toString(hfsd::Method::Local), "local");
  EXPECT_EQ(hfsd::parseRowSource("firing_order"), hfsd::RowSource::FiringOrder);
  EXPECT_THROW(hfsd::parseRowSource("rings"), hfsd::InvalidInput);
}

// ---------------------------------------------------------------- uneven beams, ring field

constexpr float kDegree = 3.14159265358979F / 180.0F;

// Points at 20 m, `per_beam` azimuths per beam, each beam's inclination within +-0.02 degrees
// of its table value (a tenth of the Pandar64's closest spacing); beams in table order.
std::vector<Xyz> beamCloud(const std::vector<float>& beams_deg, int per_beam) {
  std::vector<Xyz> pts;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> jitter(-0.02F, 0.02F);
  for (float e : beams_deg) {
    for (int k = 0; k < per_beam; ++k) {
      const float phi = (static_cast<float>(k) + 0.5F) * 2.0F * 3.14159265F / static_cast<float>(per_beam);
      const float theta = (e + jitter(rng)) * kDegree;
      pts.push_back(
          {20.0F * std::cos(theta) * std::cos(phi), 20.0F * std::cos(theta) * std::sin(phi), 20.0F * std::sin(theta)});
    }
  }
  return pts;
}

// The rows of a projected cloud's points (-1: invalid).
std::vector<int> rowsOf(const hfsd::RangeImage& img) {
  std::vector<int> rows;
  for (const std::int32_t p : img.point_pixel) rows.push_back(p < 0 ? -1 : p / img.cols());
  return rows;
}

// A preset with a beam table: each beam lands on its own row (row i = the i-th highest beam),
// no two beams share a row and no row stays empty; the paper's uniform rows over the same
// field of view and row count put several of the Pandar64's dense beams in one row.
TEST(BeamTable, EachBeamOnItsOwnRow) {
  for (const char* name : {"pandar64", "pandar40p", "vlp32c", "hdl32", "os1-32-g"}) {
    SCOPED_TRACE(name);
    hfsd::Params p;
    p.sensor = hfsd::sensorPreset(name);
    p.row_source = hfsd::RowSource::Inclination;
    const std::vector<float>& beams = p.sensor.beam_elevation_deg;
    ASSERT_EQ(static_cast<int>(beams.size()), p.sensor.rows);
    ASSERT_EQ(hfsd::checkParams(p), "");
    const int per_beam = 360;
    const std::vector<Xyz> pts = beamCloud(beams, per_beam);
    const auto buf = packPoints(pts, 12, 0, 4, 8);
    hfsd::RangeImage img;
    hfsd::buildRangeImage(viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 12), p, img);
    const std::vector<int> rows = rowsOf(img);
    std::vector<int> per_row(static_cast<std::size_t>(p.sensor.rows), 0);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const int beam = static_cast<int>(i) / per_beam;
      ASSERT_EQ(rows[i], beam) << "point " << i << " of beam " << beam << " (" << beams[static_cast<std::size_t>(beam)]
                               << " deg)";
      ++per_row[static_cast<std::size_t>(rows[i])];
    }
    for (int r = 0; r < p.sensor.rows; ++r) EXPECT_EQ(per_row[static_cast<std::size_t>(r)], per_beam) << "row " << r;
    // The row's angle is its beam's.
    const hfsd::SphericalProjection proj(p.sensor);
    for (int r = 0; r < p.sensor.rows; ++r) {
      float phi, theta;
      proj.pixelToAngles(r, 0, phi, theta);
      EXPECT_NEAR(theta / kDegree, beams[static_cast<std::size_t>(r)], 1e-4F);
    }
  }
  // Without the table (uniform rows, the same 64 rows and field of view) beams share rows.
  hfsd::Params p;
  p.sensor = hfsd::sensorPreset("pandar64");
  p.row_source = hfsd::RowSource::Inclination;
  const std::vector<Xyz> pts = beamCloud(p.sensor.beam_elevation_deg, 90);
  p.sensor.beam_elevation_deg.clear();
  const auto buf = packPoints(pts, 12, 0, 4, 8);
  hfsd::RangeImage img;
  hfsd::buildRangeImage(viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 12), p, img);
  std::vector<std::set<int>> beams_of_row(64);
  for (std::size_t i = 0; i < pts.size(); ++i)
    beams_of_row[static_cast<std::size_t>(rowsOf(img)[i])].insert(static_cast<int>(i) / 90);
  std::size_t shared = 0, empty = 0;
  for (const auto& b : beams_of_row) {
    shared += b.size() > 1;
    empty += b.empty();
  }
  std::printf("[ INFO     ] pandar64 beams on uniform rows: %zu rows hold several beams, %zu rows none\n", shared,
              empty);
  EXPECT_GT(shared, 5U);
  EXPECT_GT(empty, 5U);
}

// The vectorised projection with a beam table gives the pixel SphericalProjection::project
// gives, also for inclinations right at the borders between beams and outside the table.
TEST(BeamTable, FastPathAgreesWithProject) {
  hfsd::Params p;
  p.sensor = hfsd::sensorPreset("pandar64");
  p.row_source = hfsd::RowSource::Inclination;
  const hfsd::SphericalProjection proj(p.sensor);
  std::vector<float> thetas;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> any(-40.0F * kDegree, 30.0F * kDegree);
  for (int k = 0; k < 20000; ++k) thetas.push_back(any(rng));
  for (float b : proj.rowBorders()) {
    for (float d : {-2e-6F, -5e-7F, 0.0F, 5e-7F, 2e-6F}) thetas.push_back(b + d);
  }
  std::vector<Xyz> pts;
  for (std::size_t i = 0; i < thetas.size(); ++i) {
    const float phi = static_cast<float>(i) * 0.618F;
    const float r = 5.0F + static_cast<float>(i % 50);
    pts.push_back(
        {r * std::cos(thetas[i]) * std::cos(phi), r * std::cos(thetas[i]) * std::sin(phi), r * std::sin(thetas[i])});
  }
  const auto buf = packPoints(pts, 12, 0, 4, 8);
  hfsd::RangeImage img;
  hfsd::buildRangeImage(viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 12), p, img);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    int r, c;
    ASSERT_TRUE(proj.project(pts[i].x, pts[i].y, pts[i].z, r, c));
    ASSERT_EQ(img.point_pixel[i], r * p.sensor.cols + c) << "point " << i;
  }
  // The rows are the nearest beams.
  const std::vector<float>& beams = p.sensor.beam_elevation_deg;
  for (float t : {15.5F, 14.0F, 1.87F, 1.85F, -0.01F, -18.0F, -22.0F, -30.0F}) {
    std::size_t best = 0;
    for (std::size_t b = 0; b < beams.size(); ++b) {
      if (std::abs(beams[b] - t) < std::abs(beams[best] - t)) best = b;
    }
    EXPECT_EQ(proj.rowOfInclination(t * kDegree), static_cast<int>(best)) << t << " deg";
  }
}

TEST(BeamTable, ChecksAndOverrides) {
  hfsd::Params p;
  p.sensor = hfsd::sensorPreset("vlp32c");
  EXPECT_EQ(p.sensor.rows, 32);
  EXPECT_FLOAT_EQ(p.sensor.beam_elevation_deg.front(), 15.0F);
  EXPECT_FLOAT_EQ(p.sensor.beam_elevation_deg.back(), -25.0F);
  EXPECT_GT(p.sensor.fov_up_deg, 15.0F);
  EXPECT_LT(p.sensor.fov_down_deg, -25.0F);
  std::swap(p.sensor.beam_elevation_deg[3], p.sensor.beam_elevation_deg[4]);
  EXPECT_NE(hfsd::checkParams(p).find("must fall from row 0 down"), std::string::npos) << hfsd::checkParams(p);
  p.sensor = hfsd::sensorPreset("vlp32c");
  p.sensor.beam_elevation_deg.pop_back();
  EXPECT_NE(hfsd::checkParams(p).find("beam table has 31 elevations, rows is 32"), std::string::npos);
  p.sensor = hfsd::sensorPreset("vlp32c");
  p.sensor.beam_elevation_deg[0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(hfsd::checkParams(p).find("finite"), std::string::npos);
  // Other row counts drop the table (the uniform rows); the preset's own count keeps it.
  hfsd::ParamSet set;
  set.sensor = "pandar64";
  set.rows = 240;
  EXPECT_TRUE(hfsd::resolveSensor(set).sensor.beam_elevation_deg.empty());
  set.rows = 64;
  EXPECT_EQ(hfsd::resolveSensor(set).sensor.beam_elevation_deg.size(), 64U);
  EXPECT_EQ(hfsd::parseRowSource("ring"), hfsd::RowSource::Ring);
  EXPECT_STREQ(hfsd::toString(hfsd::RowSource::Ring), "ring");
}

// Points with x, y, z and a ring field of the given type at offset 12 (16-byte points).
template <typename T>
std::vector<std::uint8_t> packWithRing(const std::vector<Xyz>& pts, const std::vector<T>& rings) {
  std::vector<std::uint8_t> buf = packPoints(pts, 16, 0, 4, 8);
  for (std::size_t i = 0; i < pts.size(); ++i) std::memcpy(&buf[i * 16 + 12], &rings[i], sizeof(T));
  return buf;
}

// 16 beams packed within 3 degrees (the K matrix's 16 rows over 30 degrees put them in one or
// two rows), azimuths interleaved so the point order gives no rings either. `ouster`: ring 0
// is the highest beam, else (velodyne_pointcloud) the lowest.
std::vector<Xyz> ringCloud(bool ouster, std::vector<int>& ring_of_point, std::vector<int>& row_of_point) {
  std::vector<Xyz> pts;
  for (int k = 0; k < 200; ++k) {
    for (int beam = 0; beam < 16; ++beam) {  // beam 0 the highest
      const float phi = static_cast<float>((k * 37 + beam * 11) % 200) * 2.0F * 3.14159265F / 200.0F;
      const float theta = (-1.0F - 0.2F * static_cast<float>(beam)) * kDegree;
      pts.push_back(
          {10.0F * std::cos(theta) * std::cos(phi), 10.0F * std::cos(theta) * std::sin(phi), 10.0F * std::sin(theta)});
      ring_of_point.push_back(ouster ? beam : 15 - beam);
      row_of_point.push_back(beam);
    }
  }
  return pts;
}

template <typename T>
void expectRowsFromRing(bool ouster, FieldType type, hfsd::RowSource source) {
  SCOPED_TRACE(std::string(ouster ? "ouster order, " : "velodyne order, ") + "type " +
               std::to_string(static_cast<int>(type)) + ", row_source " + hfsd::toString(source));
  hfsd::Params p;
  p.sensor = {16, 200, 15.0F, -15.0F, {}};
  p.row_source = source;
  std::vector<int> ring, row;
  const std::vector<Xyz> pts = ringCloud(ouster, ring, row);
  std::vector<T> values(ring.begin(), ring.end());
  const auto buf = packWithRing(pts, values);
  CloudView v = viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 16);
  v.ring = {12, type, true};
  hfsd::RangeImage img;
  hfsd::buildRangeImage(v, p, img);
  EXPECT_TRUE(img.rows_from_ring);
  EXPECT_EQ(img.bad_rings, 0U);
  const std::vector<int> rows = rowsOf(img);
  for (std::size_t i = 0; i < pts.size(); ++i) ASSERT_EQ(rows[i], row[i]) << "point " << i << " ring " << ring[i];
}

// A ring field gives the rows (ring order, the highest beam in row 0), whichever way the
// driver counts and whatever its type; auto takes it too.
TEST(RingField, RowsFollowTheRings) {
  for (bool ouster : {false, true}) {
    for (hfsd::RowSource s : {hfsd::RowSource::Ring, hfsd::RowSource::Auto}) {
      expectRowsFromRing<std::uint16_t>(ouster, FieldType::UInt16, s);
      expectRowsFromRing<std::uint8_t>(ouster, FieldType::UInt8, s);
      expectRowsFromRing<float>(ouster, FieldType::Float32, s);
      expectRowsFromRing<std::int32_t>(ouster, FieldType::Int32, s);
    }
  }
  // Without the ring field the same cloud's inclination rows crowd into a few rows.
  hfsd::Params p;
  p.sensor = {16, 200, 15.0F, -15.0F, {}};
  std::vector<int> ring, row;
  const std::vector<Xyz> pts = ringCloud(false, ring, row);
  const auto buf = packPoints(pts, 16, 0, 4, 8);
  hfsd::RangeImage img;
  hfsd::buildRangeImage(viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 16), p, img);
  EXPECT_FALSE(img.rows_from_ring);
  std::set<int> used;
  for (int r : rowsOf(img)) used.insert(r);
  EXPECT_LE(used.size(), 3U);
  // row_source ring without a ring field: an error naming it.
  p.row_source = hfsd::RowSource::Ring;
  try {
    hfsd::buildRangeImage(viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 16), p, img);
    FAIL() << "expected InvalidInput";
  } catch (const hfsd::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("no ring field"), std::string::npos) << e.what();
  }
}

// Ring values that are no row (>= rows, negative, fractional, NaN, infinite, huge) make their
// points invalid and are counted; nothing is written out of the image, the detector labels
// them kInvalid; auto does not use such a ring field.
TEST(RingField, BadRingsAreInvalidPoints) {
  hfsd::Params p;
  p.sensor = {16, 200, 15.0F, -15.0F, {}};
  p.row_source = hfsd::RowSource::Ring;
  std::vector<int> ring, row;
  const std::vector<Xyz> pts = ringCloud(false, ring, row);
  std::vector<float> values(ring.begin(), ring.end());
  const float bad[] = {16.0F,
                       17.0F,
                       65535.0F,
                       -1.0F,
                       -0.5F,
                       2.5F,
                       std::numeric_limits<float>::quiet_NaN(),
                       std::numeric_limits<float>::infinity(),
                       -std::numeric_limits<float>::infinity(),
                       3.0e38F,
                       -3.0e38F,
                       2147483648.0F};
  std::vector<bool> is_bad(pts.size(), false);
  for (std::size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
    const std::size_t i = 97 * k + 5;
    values[i] = bad[k];
    is_bad[i] = true;
  }
  const auto buf = packWithRing(pts, values);
  CloudView v = viewOf(buf, static_cast<std::uint32_t>(pts.size()), 1, 16);
  v.ring = {12, FieldType::Float32, true};
  hfsd::RangeImage img;
  hfsd::buildRangeImage(v, p, img);
  EXPECT_TRUE(img.rows_from_ring);
  EXPECT_EQ(img.bad_rings, sizeof bad / sizeof bad[0]);
  const std::vector<int> rows = rowsOf(img);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (is_bad[i]) {
      EXPECT_EQ(img.point_pixel[i], -1) << "point " << i << " ring " << values[i];
    } else {
      ASSERT_EQ(rows[i], row[i]) << "point " << i;
    }
  }
  hfsd::FreeSpaceDetector det(p);
  const hfsd::Result& res = det.detect(v, Eigen::Isometry3f::Identity());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (is_bad[i]) {
      EXPECT_EQ(res.point_labels[i], hfsd::kInvalid) << "point " << i;
    }
  }
  // uint16 rings past the rows (65535: a driver's "no ring") the same way.
  std::vector<std::uint16_t> u16(ring.begin(), ring.end());
  u16[3] = 65535;
  u16[4] = 16;
  const auto buf16 = packWithRing(pts, u16);
  CloudView v16 = viewOf(buf16, static_cast<std::uint32_t>(pts.size()), 1, 16);
  v16.ring = {12, FieldType::UInt16, true};
  hfsd::buildRangeImage(v16, p, img);
  EXPECT_EQ(img.bad_rings, 2U);
  EXPECT_EQ(img.point_pixel[3], -1);
  EXPECT_EQ(img.point_pixel[4], -1);
  // auto: a ring field with values that are no row is not used (the inclination rows are).
  p.row_source = hfsd::RowSource::Auto;
  hfsd::buildRangeImage(v16, p, img);
  EXPECT_FALSE(img.rows_from_ring);
  EXPECT_EQ(img.bad_rings, 0U);
  EXPECT_GE(img.point_pixel[3], 0);
  // A ring field that does not fit in the point is a cloud error.
  v16.ring = {15, FieldType::UInt16, true};
  EXPECT_NE(hfsd::checkCloud(v16).find("field 'ring'"), std::string::npos) << hfsd::checkCloud(v16);
}

}  // namespace
