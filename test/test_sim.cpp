// Tests of the synthetic LiDAR: geometry against closed forms, layouts, determinism, scenes.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <set>

#include <gtest/gtest.h>
#include <unistd.h>

#include "hfsd/range_image.hpp"
#include "sim/simulator.hpp"

namespace {

using namespace hfsd::sim;
using Eigen::Vector3f;

constexpr float kDeg = static_cast<float>(M_PI) / 180.0F;

Vector3f toBase(const SimCloud& c, const SimPoint& p) { return c.sensor_to_base * Vector3f(p.x, p.y, p.z); }

TEST(SimRaycast, FlatFloorStraightDownAndAtAnAngle) {
  const Scene flat = makeScene("flat", 1);
  Hit hit;
  ASSERT_TRUE(flat.raycast(Vector3f(0, 0, 1.8F), Vector3f(0, 0, -1), 100.0F, hit));
  EXPECT_NEAR(hit.t, 1.8F, 1e-5F);
  EXPECT_EQ(hit.label, kRoad);
  EXPECT_TRUE(hit.ground);
  EXPECT_NEAR(hit.normal.z(), 1.0F, 1e-6F);

  const float a = 7.5F * kDeg;  // below the horizon
  ASSERT_TRUE(flat.raycast(Vector3f(0, 0, 1.8F), Vector3f(std::cos(a), 0, -std::sin(a)), 100.0F, hit));
  EXPECT_NEAR(hit.t, 1.8F / std::sin(a), 1e-3F);
  EXPECT_FALSE(flat.raycast(Vector3f(0, 0, 1.8F), Vector3f(std::cos(a), 0, -std::sin(a)), 10.0F, hit))
      << "the hit at 13.8 m is beyond max_t";
  EXPECT_FALSE(flat.raycast(Vector3f(0, 0, 1.8F), Vector3f(1, 0, 0), 100.0F, hit)) << "horizontal ray never lands";
}

TEST(SimRaycast, BoxCylinderAndBoundedPlaneAtKnownDistances) {
  Scene s;
  s.setFloor(false);
  Box b;
  b.centre = Vector3f(10, 0, 1);
  b.size = Vector3f(2, 2, 2);
  b.label = kCar;
  s.add(b);
  Hit hit;
  ASSERT_TRUE(s.raycast(Vector3f(0, 0, 1), Vector3f(1, 0, 0), 100.0F, hit));
  EXPECT_NEAR(hit.t, 9.0F, 1e-5F);
  EXPECT_EQ(hit.label, kCar);
  EXPECT_NEAR(hit.normal.x(), -1.0F, 1e-5F);

  // A 4 x 2 box turned by 90 degrees presents its 2 m side: near face at y = 9 - 1.
  Box r;
  r.centre = Vector3f(0, 9, 1);
  r.size = Vector3f(4, 2, 2);
  r.yaw_deg = 90.0F;
  r.label = kOtherObject;
  s.add(r);
  ASSERT_TRUE(s.raycast(Vector3f(0, 0, 1), Vector3f(0, 1, 0), 100.0F, hit));
  EXPECT_NEAR(hit.t, 7.0F, 1e-4F);
  EXPECT_EQ(hit.label, kOtherObject);

  Cylinder c;
  c.base = Vector3f(-5, 0, 0);
  c.radius = 0.5F;
  c.height = 1.75F;
  s.add(c);
  ASSERT_TRUE(s.raycast(Vector3f(0, 0, 1), Vector3f(-1, 0, 0), 100.0F, hit));
  EXPECT_NEAR(hit.t, 4.5F, 1e-5F);
  EXPECT_EQ(hit.label, kPerson);
  EXPECT_FALSE(s.raycast(Vector3f(0, 0, 2), Vector3f(-1, 0, 0), 100.0F, hit)) << "passes over the 1.75 m top";

  Plane p;  // a 2 x 2 m sign facing -y at y = -6
  p.point = Vector3f(0, -6, 1);
  p.normal = Vector3f(0, 1, 0);
  p.bounded = true;
  p.axis_u = Vector3f::UnitX();
  p.half_u = 1.0F;
  p.half_v = 1.0F;
  p.label = kOtherStructure;
  s.add(p);
  ASSERT_TRUE(s.raycast(Vector3f(0, 0, 1), Vector3f(0, -1, 0), 100.0F, hit));
  EXPECT_NEAR(hit.t, 6.0F, 1e-5F);
  EXPECT_EQ(hit.label, kOtherStructure);
  EXPECT_FALSE(s.raycast(Vector3f(1.5F, 0, 1), Vector3f(0, -1, 0), 100.0F, hit)) << "outside the rectangle";
}

TEST(SimCloud, FlatFloorCloudMatchesClosedForm) {
  SimOptions opt;
  opt.pitch_deg = 10.0F;  // exercises sensor_to_base: base-frame floor points must stay at z = 0
  opt.roll_deg = -4.0F;
  const SensorSpec spec = sensorSpec("os1-128");
  const SimCloud c = simulate(makeScene("flat", 1), spec, opt);
  const hfsd::SphericalProjection proj(spec.model);
  std::size_t n_valid = 0;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    const SimPoint& p = c.points[i];
    if (p.range_mm == 0) continue;
    ++n_valid;
    ASSERT_EQ(p.label, kRoad);
    EXPECT_NEAR(toBase(c, p).z(), 0.0F, 2e-3F) << "point " << i;
    const float r = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    EXPECT_NEAR(static_cast<float>(p.range_mm), r * 1000.0F, 1.0F);
    // The point must project back to the pixel whose ray made it (the core's convention).
    int row = -1, col = -1;
    ASSERT_TRUE(proj.project(p.x, p.y, p.z, row, col));
    EXPECT_EQ(row, static_cast<int>(i / c.width));
    EXPECT_EQ(col, static_cast<int>(i % c.width));
  }
  EXPECT_GT(n_valid, c.points.size() / 4);

  // Without tilt, beam `row` lands at 1.8 / sin(-theta) whatever the azimuth.
  const SimCloud level = simulate(makeScene("flat", 1), spec, SimOptions());
  const int row = 100;
  float phi, theta;
  proj.pixelToAngles(row, 0, phi, theta);
  ASSERT_LT(theta, 0.0F);
  for (int col = 0; col < spec.model.cols; col += 97)
    EXPECT_NEAR(level.points[static_cast<std::size_t>(row) * level.width + static_cast<std::size_t>(col)].range_mm,
                1800.0F / std::sin(-theta), 1.0F);
}

TEST(SimCloud, Os0OrganizedKeepsNoReturnsAsZeros) {
  const SimCloud c = simulate(makeScene("flat", 1), sensorSpec("os0-128"));
  EXPECT_EQ(c.width, 2048U);
  EXPECT_EQ(c.height, 128U);
  ASSERT_EQ(c.points.size(), 128U * 2048U);
  EXPECT_TRUE(c.organized());
  // No return: the upper half (sky) and the beams that meet the floor beyond max_range.
  const hfsd::SphericalProjection proj(sensorSpec("os0-128").model);
  std::size_t expected = 0;
  for (int r = 0; r < 128; ++r) {
    float phi, theta;
    proj.pixelToAngles(r, 0, phi, theta);
    if (theta >= 0.0F || 1.8F / std::sin(-theta) > SimOptions().max_range) expected += 2048;
  }
  EXPECT_EQ(expected, 65U * 2048U);
  std::size_t no_return = 0;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    const SimPoint& p = c.points[i];
    EXPECT_EQ(p.ring, i / 2048);
    if (p.range_mm != 0) continue;
    ++no_return;
    EXPECT_EQ(p.x, 0.0F);
    EXPECT_EQ(p.y, 0.0F);
    EXPECT_EQ(p.z, 0.0F);
    EXPECT_EQ(p.label, kUnlabeled);
  }
  EXPECT_EQ(no_return, expected);
}

TEST(SimCloud, Hdl64IsUnorganizedRingByRing) {
  SimOptions opt;
  opt.mount_height = 1.73F;
  opt.dropout_prob = 0.05F;
  const SimCloud c = simulate(makeScene("yard", 3), sensorSpec("hdl64"), opt);
  EXPECT_EQ(c.height, 1U);
  EXPECT_EQ(c.width, c.points.size());
  EXPECT_FALSE(c.organized());
  EXPECT_GT(c.points.size(), 64U * 2048U / 2);
  EXPECT_LT(c.points.size(), 64U * 2048U);
  std::set<std::uint16_t> rings;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    const SimPoint& p = c.points[i];
    ASSERT_GT(p.range_mm, 0U) << "no-returns are omitted";
    rings.insert(p.ring);
    if (i == 0) continue;
    const SimPoint& q = c.points[i - 1];
    ASSERT_TRUE(q.ring < p.ring || (q.ring == p.ring && q.col < p.col)) << "order broken at " << i;
  }
  EXPECT_EQ(rings.size(), 64U);
}

TEST(SimCloud, DeterministicForASeed) {
  const Scene hall = makeScene("hall", 7);
  SimOptions opt;
  opt.seed = 7;
  opt.range_noise_sigma = 0.02F;
  opt.dropout_prob = 0.1F;
  opt.n_below_floor = 50;
  const SensorSpec spec = sensorSpec("os0-64");
  const PackedCloud a = pack(simulate(hall, spec, opt), PointLayout::OusterPcd22, true);
  const PackedCloud b = pack(simulate(makeScene("hall", 7), spec, opt), PointLayout::OusterPcd22, true);
  EXPECT_TRUE(a.bytes == b.bytes);
  opt.seed = 8;
  const PackedCloud c = pack(simulate(hall, spec, opt), PointLayout::OusterPcd22, true);
  EXPECT_EQ(c.bytes.size(), a.bytes.size());
  EXPECT_FALSE(a.bytes == c.bytes);
  // A different scene seed moves the objects.
  EXPECT_FALSE(makeScene("hall", 7).boxes().back().centre.isApprox(makeScene("hall", 8).boxes().back().centre));
}

TEST(SimPack, EveryLayoutReadsBackThroughCloudView) {
  SimOptions opt;
  opt.range_noise_sigma = 0.01F;
  const SimCloud cloud = simulate(makeScene("yard", 1), sensorSpec("os0-64"), opt);
  const std::uint32_t steps[] = {12, 16, 22, 48, 24};
  const auto layouts = allPointLayouts();
  ASSERT_EQ(layouts.size(), 5U);
  for (std::size_t k = 0; k < layouts.size(); ++k) {
    for (bool with_label : {false, true}) {
      SCOPED_TRACE(std::string(toString(layouts[k])) + (with_label ? " +gt_label" : ""));
      const PackedCloud packed = pack(cloud, layouts[k], with_label);
      EXPECT_EQ(packed.point_step, steps[k] + (with_label ? 4U : 0U));
      EXPECT_EQ(packed.row_step, packed.point_step * cloud.width);
      const hfsd::CloudView v = packed.view();
      EXPECT_EQ(v.width, 2048U);
      EXPECT_EQ(v.height, 64U);
      EXPECT_EQ(v.data_size, packed.bytes.size());
      ASSERT_TRUE(v.x.present && v.y.present && v.z.present);
      EXPECT_EQ(hfsd::checkCloud(v), "");
      // The ground truth is gt_label: a field named label would read as the detector's own.
      const PackedCloud::Field* label = packed.field("gt_label");
      ASSERT_EQ(label != nullptr, with_label);
      EXPECT_EQ(packed.field("label"), nullptr);
      if (label != nullptr) {
        EXPECT_EQ(label->datatype, PackedCloud::UINT32);
      }
      for (std::uint32_t r = 0; r < v.height; r += 5) {
        for (std::uint32_t c = 0; c < v.width; c += 13) {
          const SimPoint& p = cloud.points[r * cloud.width + c];
          const std::uint8_t* pt = v.point(r, c);
          ASSERT_EQ(hfsd::readField(pt, v.x), p.x);
          ASSERT_EQ(hfsd::readField(pt, v.y), p.y);
          ASSERT_EQ(hfsd::readField(pt, v.z), p.z);
          if (label != nullptr) {
            std::uint32_t l;
            std::memcpy(&l, pt + label->offset, 4);
            ASSERT_EQ(l, p.label);
          }
          // The ring field (Ouster layouts) reaches the view: the row_source ring / auto input.
          ASSERT_EQ(v.ring.present, packed.field("ring") != nullptr);
          if (v.ring.present) {
            ASSERT_EQ(v.ring.type, hfsd::FieldType::UInt16);
            ASSERT_EQ(hfsd::readFieldDouble(pt, v.ring), static_cast<double>(p.ring));
          }
          if (const PackedCloud::Field* range = packed.field("range")) {
            std::uint32_t mm;
            std::memcpy(&mm, pt + range->offset, 4);
            ASSERT_EQ(mm, p.range_mm);
          }
        }
      }
    }
  }
  const PackedCloud ros = pack(cloud, PointLayout::OusterRos48);
  EXPECT_EQ(ros.field("intensity")->offset, 16U);
  EXPECT_EQ(ros.field("ring")->offset, 26U);
  EXPECT_EQ(ros.field("range")->offset, 32U);
  EXPECT_EQ(pack(cloud, PointLayout::Float64Xyz).view().z.type, hfsd::FieldType::Float64);
}

TEST(SimScene, YardGroundFollowsTheSlopes) {
  const Scene yard = makeScene("yard", 1);
  EXPECT_FLOAT_EQ(yard.groundHeight(0.0F, 0.0F), 0.0F);
  EXPECT_NEAR(yard.groundHeight(26.0F, 0.0F), 0.48F + 0.12F * 8.0F, 1e-5F);
  EXPECT_NEAR((yard.groundHeight(30.0F, 1.0F) - yard.groundHeight(22.0F, 1.0F)) / 8.0F, 0.12F, 1e-5F);
  EXPECT_NEAR((yard.groundHeight(-9.0F, 12.0F) - yard.groundHeight(-14.0F, 12.0F)) / 5.0F, 0.20F, 1e-5F);
  EXPECT_NEAR(yard.groundHeight(0.0F, -7.0F), 0.15F, 1e-6F) << "sidewalk behind the curb";

  Hit hit;  // the ray cast agrees with groundHeight and labels curb tops and sides
  ASSERT_TRUE(yard.raycast(Vector3f(26, 0, 5), Vector3f(0, 0, -1), 50.0F, hit));
  EXPECT_NEAR(hit.t, 5.0F - yard.groundHeight(26.0F, 0.0F), 1e-4F);
  EXPECT_NEAR(hit.normal.x(), -0.12F / std::sqrt(1.0F + 0.0144F), 1e-4F);
  ASSERT_TRUE(yard.raycast(Vector3f(0, -7, 5), Vector3f(0, 0, -1), 50.0F, hit));
  EXPECT_EQ(hit.label, kSidewalk);
  EXPECT_NEAR(hit.t, 4.85F, 1e-4F);
  ASSERT_TRUE(yard.raycast(Vector3f(0, 0, 0.07F), Vector3f(0, -1, 0), 50.0F, hit));
  EXPECT_EQ(hit.label, kOtherStructure) << "curb side";
  EXPECT_NEAR(hit.t, 6.0F, 1e-4F);
}

TEST(SimScene, HallShowsAllItsClassesAndLeavesTheOriginFree) {
  const Scene hall = makeScene("hall", 1);
  const SimCloud c = simulate(hall, sensorSpec("os0-128"));
  std::set<std::uint32_t> seen;
  for (const auto& p : c.points) {
    if (p.range_mm == 0) continue;
    seen.insert(p.label);
    const Vector3f b = toBase(c, p);
    if (p.label != kRoad && b.z() < 7.9F) {
      EXPECT_GT(b.head<2>().norm(), 3.0F) << "label " << p.label;
    }
  }
  for (std::uint32_t want : {40U, 50U, 30U, 99U, 10U}) EXPECT_EQ(seen.count(want), 1U) << "label " << want;
  // A closed hall: every ray returns.
  EXPECT_EQ(seen.count(kUnlabeled), 0U);
  for (const auto& p : c.points) ASSERT_GT(p.range_mm, 0U);
}

// The true drop edges: a raised patch drops on its four sides (down pointing out), a pit is
// dropped into from the floor around it (down pointing in), each border listed once; the flat
// floor and shallower steps have none.
TEST(SimScene, DropEdgesOfARaisedPatchAPitAndTheDock) {
  EXPECT_TRUE(makeScene("flat").dropEdges(0.15F).empty());
  Scene s;
  GroundPatch raised;
  raised.x0 = 0.0F;
  raised.x1 = 2.0F;
  raised.y0 = 0.0F;
  raised.y1 = 1.0F;
  raised.z0 = 0.5F;
  s.add(raised);
  GroundPatch pit = raised;
  pit.x0 = 10.0F;
  pit.x1 = 11.0F;
  pit.z0 = -0.3F;
  s.add(pit);
  GroundPatch curb = raised;
  curb.x0 = 20.0F;
  curb.x1 = 21.0F;
  curb.z0 = 0.1F;  // shallower than 0.15: no drop
  s.add(curb);
  const std::vector<Scene::DropPoint> e = s.dropEdges(0.15F, 0.1F);
  std::size_t on_raised = 0, on_pit = 0;
  for (const Scene::DropPoint& d : e) {
    const Eigen::Vector2f p = d.point.head<2>();
    const Eigen::Vector2f upper = p - 0.01F * d.down, lower = p + 0.01F * d.down;
    EXPECT_NEAR(s.groundHeight(upper.x(), upper.y()) - s.groundHeight(lower.x(), lower.y()), d.depth, 1e-4F);
    EXPECT_NEAR(d.point.z(), s.groundHeight(upper.x(), upper.y()), 1e-4F);
    if (p.x() < 5.0F) {
      ++on_raised;
      EXPECT_NEAR(d.depth, 0.5F, 1e-4F);
    } else {
      ++on_pit;
      EXPECT_LT(p.x(), 11.01F);
      EXPECT_NEAR(d.depth, 0.3F, 1e-4F);
      EXPECT_NEAR(d.point.z(), 0.0F, 1e-4F);  // the floor's rim
    }
  }
  EXPECT_EQ(on_raised, 60U);  // (2 + 1 + 2 + 1) m at 0.1 m
  EXPECT_EQ(on_pit, 40U);
  // The dock: its front edge 4-8 m ahead and its side edge, 1.2 m deep.
  const Scene dock = makeScene("dock", 1);
  std::size_t deep = 0;
  for (const Scene::DropPoint& d : dock.dropEdges(0.15F)) deep += std::abs(d.depth - 1.2F) < 1e-3F;
  EXPECT_GT(deep, 1000U);
  EXPECT_GT(dock.groundHeight(0.0F, 0.0F), -0.01F);
  EXPECT_NEAR(dock.groundHeight(9.0F, 0.0F), -1.2F, 1e-4F);
  EXPECT_NEAR(dock.groundHeight(0.0F, -6.0F), -1.2F, 1e-4F);
}

TEST(SimNoise, BelowFloorReflectionsAndDropout) {
  SimOptions opt;
  opt.n_below_floor = 100;
  const SimCloud c = simulate(makeScene("hall", 1), sensorSpec("os0-64"), opt);
  std::size_t outliers = 0;
  for (const auto& p : c.points) {
    if (p.label != kOutlier) continue;
    ++outliers;
    EXPECT_LT(toBase(c, p).z(), 0.0F);
  }
  EXPECT_EQ(outliers, 100U);

  opt = SimOptions();
  opt.dropout_prob = 1.0F;
  const SimCloud none = simulate(makeScene("flat", 1), sensorSpec("vlp16"), opt);
  EXPECT_EQ(none.points.size(), 0U);
  opt.dropout_prob = 1.5F;
  EXPECT_THROW(simulate(makeScene("flat", 1), sensorSpec("vlp16"), opt), std::invalid_argument);
}

TEST(SimIo, WritersAndNamesAndErrors) {
  const SimCloud c = simulate(makeScene("yard", 1), sensorSpec("vlp16"));
  const auto dir = std::filesystem::temp_directory_path() / ("hfsd_test_sim_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  writeKittiBin((dir / "a.bin").string(), c);
  writeLabels((dir / "a.label").string(), c);
  EXPECT_EQ(std::filesystem::file_size(dir / "a.bin"), c.points.size() * 16);
  EXPECT_EQ(std::filesystem::file_size(dir / "a.label"), c.points.size() * 4);
  std::FILE* f = std::fopen((dir / "a.bin").c_str(), "rb");
  ASSERT_NE(f, nullptr);
  float first[4];
  ASSERT_EQ(std::fread(first, sizeof(float), 4, f), 4U);
  std::fclose(f);
  EXPECT_EQ(first[0], c.points[0].x);
  EXPECT_EQ(first[3], c.points[0].intensity);
  std::filesystem::remove_all(dir);
  EXPECT_THROW(writeLabels("/nonexistent_dir_hfsd/x.label", c), std::runtime_error);

  EXPECT_THROW(makeScene("moon", 1), std::invalid_argument);
  EXPECT_THROW(sensorSpec("hdl65"), std::invalid_argument);
  for (const auto& n : sceneNames()) EXPECT_NO_THROW(makeScene(n, 1));
  for (const auto& n : sensorSpecNames()) {
    EXPECT_EQ(sensorSpec(n).name, n);
    const hfsd::SensorModel core = hfsd::sensorPreset(n);  // the detector's K matrix must agree
    const hfsd::SensorModel mine = sensorSpec(n).model;
    EXPECT_EQ(mine.rows, core.rows) << n;
    EXPECT_EQ(mine.cols, core.cols) << n;
    EXPECT_FLOAT_EQ(mine.fov_up_deg, core.fov_up_deg) << n;
    EXPECT_FLOAT_EQ(mine.fov_down_deg, core.fov_down_deg) << n;
  }
  EXPECT_EQ(sensorSpec("vlp16").model.cols, 1800);
  const SensorSpec custom = customSensor(32, 512, 10.0F, -30.0F, Layout::Organized);
  const SimCloud small = simulate(makeScene("flat", 1), custom);
  EXPECT_EQ(small.width * small.height, 32U * 512U);
}

}  // namespace
