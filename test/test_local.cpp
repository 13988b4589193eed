// Method `local` (the default): regression floors measured on simulated scenes and on the
// shared KITTI frames, and the behaviours it adds over the paper (slopes, pallets,
// reflections, a mount height that tf gets wrong).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "label_counts.hpp"
#include "sim/simulator.hpp"
#include "test_inputs.hpp"

namespace {

namespace sim = hfsd::sim;
using hfsd::FreeSpaceDetector;
using hfsd::Params;
using hfsd::Result;

struct SimScore {
  std::size_t tp = 0, fp = 0, fn = 0;
  float max_ground_height = -1e9F;  ///< highest point labelled ground, above the true floor
  double iou() const { return static_cast<double>(tp) / static_cast<double>(tp + fp + fn); }
};

Params paramsFor(const sim::SensorSpec& spec, hfsd::Method method) {
  Params p;
  p.method = method;
  p.sensor = spec.model;
  return p;
}

// Method local for `spec` with the steep-ground rule (`on`) and without it (`off`).
struct WithAndWithoutSteepRule {
  FreeSpaceDetector on, off;
  explicit WithAndWithoutSteepRule(const sim::SensorSpec& spec) : on(paramsFor(spec, hfsd::Method::Local)) {
    Params p = paramsFor(spec, hfsd::Method::Local);
    p.terrain_slope = 0.0F;
    off.setParams(p);
  }
};

// Scores a simulated cloud in the benchmark sense (outliers unscored).
SimScore scoreSim(const sim::Scene& scene, const sim::SimCloud& cloud, const Result& res) {
  SimScore s;
  const Eigen::Isometry3f to_world = cloud.base_to_world * cloud.sensor_to_base;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const sim::SimPoint& p = cloud.points[i];
    if (p.range_mm == 0 || p.label <= sim::kOutlier) continue;
    const bool truth = sim::isBenchmarkGround(p.label);
    const bool ground = hfsd::isGround(res.point_labels[i]);
    s.tp += truth && ground;
    s.fp += !truth && ground;
    s.fn += truth && !ground;
    if (ground) {
      const Eigen::Vector3f w = to_world * Eigen::Vector3f(p.x, p.y, p.z);
      s.max_ground_height = std::max(s.max_ground_height, w.z() - scene.groundHeight(w.x(), w.y()));
    }
  }
  return s;
}

SimScore runSim(const std::string& scene_name, const std::string& sensor, hfsd::Method method,
                const sim::SimOptions& opt = sim::SimOptions(), float tf_height_error = 0.0F) {
  const sim::Scene scene = sim::makeScene(scene_name, 1);
  const sim::SensorSpec spec = sim::sensorSpec(sensor);
  const sim::SimCloud cloud = sim::simulate(scene, spec, opt);
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
  FreeSpaceDetector det(paramsFor(spec, method));
  Eigen::Isometry3f tf = cloud.sensor_to_base;
  tf.translation().z() += tf_height_error;
  const Result& res = det.detect(packed.view(), tf);
  return scoreSim(scene, cloud, res);
}

// Issue goal: ground IoU >= 97 % on hall and yard, and nothing higher than 0.25 m above the
// true floor labelled ground. Measured 2026-12-12: hall 98.8 / 97.7, yard 97.1 / 97.4 %
// (os0-128 / hdl64), highest ground point 0.17 m.
TEST(LocalSim, HallAndYardAboveNinetySevenPercentNothingHighIsGround) {
  for (const char* scene : {"hall", "yard"}) {
    for (const char* sensor : {"os0-128", "hdl64"}) {
      const SimScore s = runSim(scene, sensor, hfsd::Method::Local);
      std::printf("[ INFO     ] local %s %s: ground IoU %.2f %%, highest ground point %.3f m\n", scene, sensor,
                  100.0 * s.iou(), s.max_ground_height);
      EXPECT_GE(s.iou(), 0.97) << scene << " " << sensor;
      EXPECT_LE(s.max_ground_height, 0.25F) << scene << " " << sensor;
    }
  }
}

// The yard's lawns (grass: +-5 cm bumps, brighter than the asphalt) are terrain, the asphalt
// and the sidewalks stay paved. Measured 2026-12-24: lawn 91.1 / 99.3 % terrain, paved ground
// 0.01 / 0.19 % terrain (os0-128 / hdl64).
TEST(LocalSim, YardLawnsAreTerrainThePavementIsNot) {
  const sim::Scene scene = sim::makeScene("yard", 1);
  for (const char* sensor : {"os0-128", "hdl64"}) {
    const sim::SensorSpec spec = sim::sensorSpec(sensor);
    const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
    const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
    FreeSpaceDetector det(paramsFor(spec, hfsd::Method::Local));
    const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
    std::size_t lawn = 0, lawn_terrain = 0, paved = 0, paved_terrain = 0;
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const sim::SimPoint& p = cloud.points[i];
      if (p.range_mm == 0) continue;
      const bool terrain = res.point_labels[i] == hfsd::kTerrain;
      if (p.label == sim::kTerrain) {
        ++lawn;
        lawn_terrain += terrain;
      } else if (sim::isGroundLabel(p.label)) {
        ++paved;
        paved_terrain += terrain;
      }
    }
    std::printf("[ INFO     ] yard %s: lawn %zu points, %.1f %% terrain; paved ground %.2f %% terrain\n", sensor, lawn,
                100.0 * lawn_terrain / std::max<std::size_t>(lawn, 1),
                100.0 * paved_terrain / std::max<std::size_t>(paved, 1));
    ASSERT_GT(lawn, 1000U) << sensor;
    EXPECT_GE(static_cast<double>(lawn_terrain), 0.90 * static_cast<double>(lawn)) << sensor;
    EXPECT_LT(static_cast<double>(paved_terrain), 0.02 * static_cast<double>(paved)) << sensor;
  }
}

// The hall defeats the paper's global statistics (the ceiling and rack decks are in V) and
// the local method does not care.
TEST(LocalSim, HallWherePaperFails) {
  const SimScore paper = runSim("hall", "os0-128", hfsd::Method::Paper);
  const SimScore local = runSim("hall", "os0-128", hfsd::Method::Local);
  std::printf("[ INFO     ] hall os0-128 ground IoU: paper %.2f %%, local %.2f %%\n", 100.0 * paper.iou(),
              100.0 * local.iou());
  EXPECT_LT(paper.iou(), 0.90);
  EXPECT_GT(local.iou(), paper.iou() + 0.08);
}

// The yard's 12 % slope and 20 % ramp: points on the sloped patches.
TEST(LocalSim, SlopesAreGround) {
  const sim::Scene scene = sim::makeScene("yard", 1);
  const sim::SensorSpec spec = sim::sensorSpec("os0-128");
  const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
  std::size_t slope_points = 0, paper_ground = 0, local_ground = 0;
  FreeSpaceDetector paper(paramsFor(spec, hfsd::Method::Paper)), local(paramsFor(spec, hfsd::Method::Local));
  const Result& rp = paper.detect(packed.view(), cloud.sensor_to_base);
  const Result& rl = local.detect(packed.view(), cloud.sensor_to_base);
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const sim::SimPoint& p = cloud.points[i];
    if (p.range_mm == 0 || !sim::isGroundLabel(p.label)) continue;
    const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(p.x, p.y, p.z);
    const int patch = scene.patchAt(w.x(), w.y());
    if (patch < 0 || scene.patches()[static_cast<std::size_t>(patch)].slope < 0.05F) continue;
    ++slope_points;
    paper_ground += hfsd::isGround(rp.point_labels[i]);
    local_ground += hfsd::isGround(rl.point_labels[i]);
  }
  ASSERT_GT(slope_points, 2000U);
  const double fp = static_cast<double>(paper_ground) / slope_points;
  const double fl = static_cast<double>(local_ground) / slope_points;
  std::printf("[ INFO     ] yard slope points labelled ground: paper %.1f %%, local %.1f %%\n", 100 * fp, 100 * fl);
  // Measured: paper 36.4 %, local 99.6 % (94.0 % before the walk followed its column's slope:
  // the far rings of the 12 % section, where the ring spacing outgrew the tolerance).
  EXPECT_GE(fl, 0.97);
  EXPECT_GT(fl, fp + 0.40);
}

// Steep ground kept as terrain (terrain_slope): a grass bank of 24 degrees (0.45 m/m, +-5 cm
// bumps) rising ahead from level grass, 8 m to 16 m out, with a level field on top. The column
// walk loses it a few rings up (max_gradient 0.35, slopes followed up to 15 %); the rule keeps
// it as terrain, and every point and pixel it changes goes from obstacle to terrain (label 3),
// never to paved ground. Measured 2026-12-24: os0-128 93.9 % of the bank's points ground
// (46.8 % with terrain_slope 0), hdl64 95.7 % (86.4 %).
TEST(LocalSim, SteepGrassBankIsTerrainNeverPaved) {
  sim::Scene scene = sim::makeScene("flat");
  const auto grass = [&](float x0, float x1, float z0, float slope) {
    sim::GroundPatch g;
    g.x0 = x0;
    g.x1 = x1;
    g.y0 = -10.0F;
    g.y1 = 10.0F;
    g.z0 = z0;
    g.slope = slope;
    g.label = sim::kTerrain;
    g.roughness = 0.05F;
    return g;
  };
  const sim::GroundPatch bank = grass(8.0F, 16.0F, 0.0F, 0.45F);
  scene.add(bank);
  scene.add(grass(16.0F, 60.0F, 3.6F, 0.0F));
  scene.add(grass(-60.0F, 8.0F, 0.0F, 0.0F));
  // os0-128 organized (points through their pixels), hdl64 projected (a pixel's nearest point
  // and the points sharing it)
  struct Case {
    const char* name;
    double share, gain;  // floors: of the bank's points ground, and more than without the rule
  };
  for (const Case& k : {Case{"os0-128", 0.92, 0.40}, Case{"hdl64", 0.94, 0.07}}) {
    const char* name = k.name;
    const sim::SensorSpec spec = sim::sensorSpec(name);
    const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
    const sim::PackedCloud packed = sim::pack(
        cloud, spec.layout == sim::Layout::Organized ? sim::PointLayout::OusterRos48 : sim::PointLayout::Kitti16);
    WithAndWithoutSteepRule d(spec);
    const Result& a = d.on.detect(packed.view(), cloud.sensor_to_base);
    const Result& b = d.off.detect(packed.view(), cloud.sensor_to_base);
    ASSERT_TRUE(hfsd_test::countsMatchLabels(a, cloud.points.size())) << name;
    std::size_t on_bank = 0, ground_a = 0, ground_b = 0, changed = 0, to_terrain = 0;
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const sim::SimPoint& pt = cloud.points[i];
      if (a.point_labels[i] != b.point_labels[i]) {
        ++changed;
        to_terrain += b.point_labels[i] == hfsd::kObstacle && a.point_labels[i] == hfsd::kTerrain;
      }
      if (pt.range_mm == 0) continue;
      const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(pt.x, pt.y, pt.z);
      if (!bank.contains(w.x(), w.y())) continue;
      ++on_bank;
      ground_a += hfsd::isGround(a.point_labels[i]);
      ground_b += hfsd::isGround(b.point_labels[i]);
    }
    std::size_t pixels = 0, pixels_to_terrain = 0;  // the labels image alike
    for (int r = 0; r < a.labels.rows; ++r) {
      for (int c = 0; c < a.labels.cols; ++c) {
        const std::uint8_t la = a.labels.at<std::uint8_t>(r, c), lb = b.labels.at<std::uint8_t>(r, c);
        pixels += la != lb;
        pixels_to_terrain += la != lb && lb == hfsd::kObstacle && la == hfsd::kTerrain;
      }
    }
    ASSERT_GT(on_bank, 5000U) << name;
    const double share_a = static_cast<double>(ground_a) / on_bank, share_b = static_cast<double>(ground_b) / on_bank;
    std::printf("[ INFO     ] %s, 24 deg grass bank: %.1f %% of %zu points ground, %.1f %% with terrain_slope 0\n",
                name, 100 * share_a, on_bank, 100 * share_b);
    EXPECT_GE(share_a, k.share) << name;
    EXPECT_GE(share_a, share_b + k.gain) << name;
    EXPECT_GT(changed, 0U) << name;
    EXPECT_EQ(to_terrain, changed) << name << ": the rule only turns obstacle points into terrain";
    EXPECT_GT(pixels, 0U) << name;
    EXPECT_EQ(pixels_to_terrain, pixels) << name << ": and obstacle pixels";
  }
}

// The hall has no slope: whatever the steep-ground rule keeps there is a wrong ground point
// (the feet of walls and racks, box sides seen by sparse rings). With its rise bounded by the
// surface's own tilt it costs the sparse-beamed VLP-32C (1.8 m up) and the Pandar64 mounted
// 2.6 m up at most 0.7 points of IoU. Measured 2026-12-24: VLP-32C 97.92 -> 97.38 %, Pandar64
// 97.51 -> 96.94 % (96.71 % without the tilt bound).
TEST(LocalSim, SteepTerrainRuleCostsLittleInAFlatHall) {
  const sim::Scene scene = sim::makeScene("hall", 1);
  for (const auto& [sensor, height] : {std::pair<const char*, float>{"vlp32c", 1.8F}, {"pandar64", 2.6F}}) {
    const sim::SensorSpec spec = sim::sensorSpec(sensor);
    sim::SimOptions opt;
    opt.mount_height = height;
    const sim::SimCloud cloud = sim::simulate(scene, spec, opt);
    const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::Kitti16);
    WithAndWithoutSteepRule d(spec);
    const double iou_with = scoreSim(scene, cloud, d.on.detect(packed.view(), cloud.sensor_to_base)).iou();
    const double iou_without = scoreSim(scene, cloud, d.off.detect(packed.view(), cloud.sensor_to_base)).iou();
    std::printf("[ INFO     ] hall %s %.1f m up: IoU %.2f %% without the rule, %.2f %% with it\n", sensor, height,
                100.0 * iou_without, 100.0 * iou_with);
    EXPECT_GE(iou_with, iou_without - 0.007) << sensor;
  }
}

// What terrain_slope must not take: a wall, a log-sized box (0.45 m), a pallet-sized box
// (0.15 m) and a low block (0.3 m) on level grass, near and far. Measured 2026-12-24: of their
// points above 5 cm, os0-128 114 of 5177 ground (112 with terrain_slope 0), hdl64 89 of 6814
// (89): the walk's own rim and foot pixels.
TEST(LocalSim, SteepTerrainRuleTakesNoWallBoxOrLog) {
  sim::Scene scene = sim::makeScene("flat");
  sim::GroundPatch grass;
  grass.x0 = grass.y0 = -60.0F;
  grass.x1 = grass.y1 = 60.0F;
  grass.label = sim::kTerrain;
  grass.roughness = 0.03F;
  scene.add(grass);
  const auto add = [&](float x, float y, float sx, float sy, float h, float yaw) {
    sim::Box b;
    b.centre = Eigen::Vector3f(x, y, 0.5F * h);
    b.size = Eigen::Vector3f(sx, sy, h);
    b.yaw_deg = yaw;
    b.label = sim::kOtherObject;
    scene.add(b);
  };
  add(12.0F, 0.0F, 0.3F, 8.0F, 3.0F, 0.0F);       // a wall ahead
  add(-6.0F, 5.0F, 4.0F, 0.45F, 0.45F, 20.0F);    // a log
  add(5.0F, -6.0F, 1.2F, 0.8F, 0.15F, 30.0F);     // a pallet
  add(-15.0F, -10.0F, 1.0F, 1.0F, 0.3F, 45.0F);   // a block, far
  add(25.0F, 12.0F, 3.0F, 0.45F, 0.45F, -30.0F);  // a log, far
  for (const char* name : {"os0-128", "hdl64"}) {
    const sim::SensorSpec spec = sim::sensorSpec(name);
    const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
    const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
    WithAndWithoutSteepRule d(spec);
    const Result& a = d.on.detect(packed.view(), cloud.sensor_to_base);
    const Result& b = d.off.detect(packed.view(), cloud.sensor_to_base);
    std::size_t objects = 0, ground_a = 0, ground_b = 0;
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const sim::SimPoint& pt = cloud.points[i];
      if (pt.range_mm == 0 || pt.label != sim::kOtherObject) continue;
      const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(pt.x, pt.y, pt.z);
      if (w.z() < 0.05F) continue;
      ++objects;
      ground_a += hfsd::isGround(a.point_labels[i]);
      ground_b += hfsd::isGround(b.point_labels[i]);
    }
    std::printf("[ INFO     ] %s: %zu object points above 5 cm, ground %zu (%zu with terrain_slope 0)\n", name, objects,
                ground_a, ground_b);
    ASSERT_GT(objects, 1000U) << name;
    // at most 1 in 1000 more: a single pixel on a box's side between the grass in front and
    // behind it, with a normal tilted like a bank's, reads as a bump (2 on os0-128)
    EXPECT_LE(ground_a, ground_b + objects / 1000) << name;
  }
}

// A pallet (0.15 m, flat top) in front of the vehicle is an obstacle, not a step onto a
// sidewalk: its top ends in a step back down to the floor. Measured 2026-12-12: 8 % of its
// points (the rim pixels, whose stencils reach the floor) are ground, 72 % without the check.
TEST(LocalSim, PalletTopIsAnObstacle) {
  sim::Scene scene = sim::makeScene("flat");
  sim::Box pallet;
  pallet.centre = Eigen::Vector3f(4.0F, 0.0F, 0.075F);
  pallet.size = Eigen::Vector3f(1.2F, 0.8F, 0.15F);
  pallet.label = sim::kOtherObject;
  scene.add(pallet);
  const sim::SensorSpec spec = sim::sensorSpec("os0-128");
  const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
  FreeSpaceDetector det(paramsFor(spec, hfsd::Method::Local));
  const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
  std::size_t pallet_pts = 0, pallet_ground = 0;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    if (cloud.points[i].label != sim::kOtherObject) continue;
    ++pallet_pts;
    pallet_ground += hfsd::isGround(res.point_labels[i]);
  }
  ASSERT_GT(pallet_pts, 200U);
  EXPECT_LE(pallet_ground, pallet_pts / 10) << pallet_ground << " of " << pallet_pts << " pallet points are ground";

  // Without the extent check (min_step_surface 0) the step rule takes the flat top as ground.
  Params p = paramsFor(spec, hfsd::Method::Local);
  p.min_step_surface = 0.0F;
  det.setParams(p);
  const Result& loose = det.detect(packed.view(), cloud.sensor_to_base);
  std::size_t loose_ground = 0;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    loose_ground += cloud.points[i].label == sim::kOtherObject && hfsd::isGround(loose.point_labels[i]);
  }
  EXPECT_GT(loose_ground, 5 * pallet_ground);
}

// Wet-floor reflections (points mirrored below the floor) are invalid, never ground or obstacles.
TEST(LocalSim, ReflectionsBelowTheFloorAreInvalid) {
  sim::SimOptions opt;
  opt.n_below_floor = 300;
  opt.seed = 11;
  const sim::Scene scene = sim::makeScene("hall", 1);
  const sim::SensorSpec spec = sim::sensorSpec("os0-128");
  const sim::SimCloud cloud = sim::simulate(scene, spec, opt);
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
  FreeSpaceDetector det(paramsFor(spec, hfsd::Method::Local));
  const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
  std::size_t reflections = 0, invalid = 0, ground = 0;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const sim::SimPoint& p = cloud.points[i];
    if (p.label != sim::kOutlier || p.range_mm == 0) continue;
    const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(p.x, p.y, p.z);
    if (w.z() > -0.6F) continue;  // a reflection shallower than reflection_depth: allowed either way
    ++reflections;
    invalid += res.point_labels[i] == hfsd::kInvalid;
    ground += hfsd::isGround(res.point_labels[i]);
  }
  ASSERT_GT(reflections, 100U);
  EXPECT_EQ(ground, 0U);
  EXPECT_GE(invalid, reflections * 95 / 100) << invalid << " of " << reflections;
  EXPECT_TRUE(hfsd_test::countsMatchLabels(res, cloud.points.size()));
}

// tf says the sensor is 0.5 m lower or higher than it is: the ground height is estimated
// per cloud, so the walk still starts on the floor. With the estimate off, it does not.
TEST(LocalSim, WrongMountHeightInTfIsTolerated) {
  for (float err : {-0.5F, 0.5F}) {
    const SimScore s = runSim("hall", "os0-128", hfsd::Method::Local, sim::SimOptions(), err);
    EXPECT_GE(s.iou(), 0.97) << "tf height error " << err;
  }
  const sim::Scene scene = sim::makeScene("hall", 1);
  const sim::SensorSpec spec = sim::sensorSpec("os0-128");
  const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
  Params fixed = paramsFor(spec, hfsd::Method::Local);
  fixed.ground_search = 0.0F;
  FreeSpaceDetector det(fixed);
  Eigen::Isometry3f tf = cloud.sensor_to_base;
  tf.translation().z() += 0.5F;
  EXPECT_LT(scoreSim(scene, cloud, det.detect(packed.view(), tf)).iou(), 0.5);
}

// The sensor 1.2 to 2.6 m above the floor while tf says 1.73 m (KITTI's mount, a common
// default): the per-cloud ground estimate finds the floor, so the labels score within half a
// point of IoU of the run told the true height, and the free-space grid's cells differ in under
// 1 % of its known cells. Measured 2026-12-24 (hall, yard, trail x os0-128, hdl64 x 1.2, 2.6 m):
// largest IoU difference 0.07 points.
TEST(LocalSim, MountHeightIsRecoveredFromAWrongOneInTf) {
  for (const char* scene_name : {"hall", "yard", "trail"}) {
    const sim::Scene scene = sim::makeScene(scene_name, 1);
    for (const char* sensor : {"os0-128", "hdl64"}) {
      const sim::SensorSpec spec = sim::sensorSpec(sensor);
      for (float height : {1.2F, 2.6F}) {
        sim::SimOptions opt;
        opt.mount_height = height;
        const sim::SimCloud cloud = sim::simulate(scene, spec, opt);
        const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
        FreeSpaceDetector told_true(paramsFor(spec, hfsd::Method::Local)), told_default(told_true);
        Eigen::Isometry3f wrong = cloud.sensor_to_base;
        wrong.translation().z() = 1.73F;
        const Result& a = told_true.detect(packed.view(), cloud.sensor_to_base);
        const Result& b = told_default.detect(packed.view(), wrong);
        const double iou_true = scoreSim(scene, cloud, a).iou(), iou_wrong = scoreSim(scene, cloud, b).iou();
        std::printf("[ INFO     ] %s %s mount %.1f m: IoU %.2f %% told the truth, %.2f %% told 1.73 m\n", scene_name,
                    sensor, height, 100.0 * iou_true, 100.0 * iou_wrong);
        EXPECT_NEAR(iou_wrong, iou_true, 0.005) << scene_name << " " << sensor << " " << height;
        EXPECT_NEAR(b.ground_height, a.ground_height + (1.73F - height), 0.05F) << scene_name << " " << sensor;
        hfsd::OccupancyGridBuilder ga, gb;
        const hfsd::FreeSpaceGrid& grid_a = ga.build(a, cloud.sensor_to_base, Eigen::Vector2f::Zero());
        const hfsd::FreeSpaceGrid& grid_b = gb.build(b, wrong, Eigen::Vector2f::Zero());
        std::size_t known = 0, differ = 0;
        for (std::size_t k = 0; k < grid_a.data.size(); ++k) {
          known += grid_a.data[k] != hfsd::kCellUnknown;
          differ += grid_a.data[k] != grid_b.data[k];
        }
        ASSERT_GT(known, grid_a.data.size() / 10) << scene_name << " " << sensor;
        EXPECT_LT(differ, known / 100) << scene_name << " " << sensor << " " << height << ": " << differ << " of "
                                       << known << " cells differ";
      }
    }
  }
}

// ---------------------------------------------------------------- ground that bends, neighbours that agree

// Share of the ground points of `cloud` inside patch `patch` (-1: all ground points) that
// `res` labels ground.
double groundKept(const sim::Scene& scene, const sim::SimCloud& cloud, const Result& res, int patch) {
  std::size_t n = 0, kept = 0;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const sim::SimPoint& p = cloud.points[i];
    if (p.range_mm == 0 || !sim::isGroundLabel(p.label)) continue;
    const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(p.x, p.y, p.z);
    if (patch >= 0 && scene.patchAt(w.x(), w.y()) != patch) continue;
    ++n;
    kept += hfsd::isGround(res.point_labels[i]);
  }
  return n ? static_cast<double>(kept) / static_cast<double>(n) : -1.0;
}

// The road falls away downhill (10 %, 3.2 m over 32 m) beyond 8 m: the far rings of the
// HDL-64 step more than the symmetric tolerance (height_tolerance + tolerance_slope dd)
// down, and rule (b)'s lower bound, growing with down_slope, keeps them.
TEST(LocalSim, DownhillRoadIsGround) {
  sim::Scene scene = sim::makeScene("flat");
  sim::GroundPatch hill;
  hill.x0 = 8.0F;
  hill.x1 = 40.0F;
  hill.y0 = -8.0F;
  hill.y1 = 8.0F;
  hill.slope = -0.10F;
  scene.add(hill);
  const sim::SensorSpec spec = sim::sensorSpec("hdl64");
  const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
  Params p = paramsFor(spec, hfsd::Method::Local);
  FreeSpaceDetector det(p);
  const double kept = groundKept(scene, cloud, det.detect(packed.view(), cloud.sensor_to_base), 0);
  p.down_slope = p.tolerance_slope;  // the symmetric rule
  p.neighbour_band = 0.0F;
  det.setParams(p);
  const double kept_symmetric = groundKept(scene, cloud, det.detect(packed.view(), cloud.sensor_to_base), 0);
  std::printf("[ INFO     ] downhill road points labelled ground: %.1f %% (symmetric rule (b): %.1f %%)\n", 100 * kept,
              100 * kept_symmetric);
  EXPECT_GE(kept, 0.97);
  // Measured: 98.3 % vs 95.8 % (98.1 % vs 92.9 % before the walk followed its column's
  // slope, which keeps part of the falling road by itself).
  EXPECT_GT(kept, kept_symmetric + 0.015);
}

// The ground falls away 0.5 m within 8 m to one side of the vehicle (a road banking sideways):
// its low side stays ground (the rest: the floor beyond the patch's far end, 1.9 m higher,
// is partly hidden behind its step face).
TEST(LocalSim, GroundFallingAwayToOneSideIsGround) {
  sim::Scene scene = sim::makeScene("flat");
  sim::GroundPatch bank;
  bank.x0 = 2.0F;
  bank.x1 = 30.0F;
  bank.y0 = -30.0F;
  bank.y1 = 30.0F;
  bank.slope = -0.0625F;  // 0.5 m lower 8 m out
  scene.add(bank);
  for (const char* sensor : {"hdl64", "os0-128"}) {
    const sim::SensorSpec spec = sim::sensorSpec(sensor);
    const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
    const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
    FreeSpaceDetector det(paramsFor(spec, hfsd::Method::Local));
    const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
    const double low = groundKept(scene, cloud, res, 0), all = groundKept(scene, cloud, res, -1);
    std::printf("[ INFO     ] %s banked ground labelled ground: low side %.1f %%, all %.1f %%\n", sensor, 100 * low,
                100 * all);
    EXPECT_GE(low, 0.97) << sensor;
    EXPECT_GE(all, 0.95) << sensor;
  }
}

// A pole and a car beside the road: no point of either higher than 0.25 m above the road
// is labelled ground (no climbing), while the road around them stays ground.
TEST(LocalSim, PoleAndCarBesideTheRoadAreNotClimbed) {
  sim::Scene scene = sim::makeScene("flat");
  sim::Cylinder pole;
  pole.base = Eigen::Vector3f(7.0F, 3.0F, 0.0F);
  pole.radius = 0.08F;
  pole.height = 3.0F;
  pole.label = sim::kBuilding;
  scene.add(pole);
  sim::Box car;
  car.centre = Eigen::Vector3f(9.0F, -3.5F, 0.75F);
  car.size = Eigen::Vector3f(4.2F, 1.8F, 1.5F);
  car.label = sim::kCar;
  scene.add(car);
  for (const char* sensor : {"hdl64", "os0-128"}) {
    const sim::SensorSpec spec = sim::sensorSpec(sensor);
    const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
    const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
    FreeSpaceDetector det(paramsFor(spec, hfsd::Method::Local));
    const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
    std::size_t object_pts = 0, climbed = 0;
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const sim::SimPoint& p = cloud.points[i];
      if (p.range_mm == 0 || sim::isGroundLabel(p.label)) continue;
      const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(p.x, p.y, p.z);
      if (w.z() <= 0.25F) continue;
      ++object_pts;
      climbed += hfsd::isGround(res.point_labels[i]);
    }
    const SimScore s = scoreSim(scene, cloud, res);
    std::printf(
        "[ INFO     ] %s pole + car: %zu of %zu object points above 0.25 m labelled ground; ground IoU %.2f %%\n",
        sensor, climbed, object_pts, 100.0 * s.iou());
    ASSERT_GT(object_pts, 200U) << sensor;
    EXPECT_EQ(climbed, 0U) << sensor;
    EXPECT_LE(s.max_ground_height, 0.25F) << sensor;
    EXPECT_GE(s.iou(), 0.97) << sensor;
  }
}

// Where returns are missing (here 30 % of the pixels, as in a projected KITTI scan) most
// stencils are incomplete and a thin pole has no normal; each ring climbs it by a few
// centimetres with no horizontal progress: a missing normal must not excuse the gradient test.
TEST(LocalSim, ThinPoleWithoutNormalsIsNotClimbed) {
  for (const char* sensor : {"hdl64", "os0-128"}) {
    sim::Scene scene = sim::makeScene("flat");
    for (int k = 0; k < 8; ++k) {  // poles around the vehicle, 4-11 m away
      sim::Cylinder pole;
      const float a = 0.785F * static_cast<float>(k), d = 4.0F + static_cast<float>(k);
      pole.base = Eigen::Vector3f(d * std::cos(a), d * std::sin(a), 0.0F);
      pole.radius = 0.025F;
      pole.height = 2.0F;
      pole.label = sim::kOtherObject;
      scene.add(pole);
    }
    const sim::SensorSpec spec = sim::sensorSpec(sensor);
    sim::SimOptions opt;
    opt.dropout_prob = 0.3F;
    const sim::SimCloud cloud = sim::simulate(scene, spec, opt);
    const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
    FreeSpaceDetector det(paramsFor(spec, hfsd::Method::Local));
    const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
    std::size_t pole_pts = 0, without_normal = 0, climbed = 0;
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const sim::SimPoint& p = cloud.points[i];
      if (p.range_mm == 0 || p.label != sim::kOtherObject) continue;
      const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(p.x, p.y, p.z);
      if (w.z() <= 0.25F) continue;
      ++pole_pts;
      const std::int32_t px = res.image.point_pixel[i];
      without_normal += px >= 0 && std::isnan(res.normal_z.ptr<float>()[px]);
      climbed += hfsd::isGround(res.point_labels[i]);
    }
    std::printf("[ INFO     ] %s thin poles: %zu of %zu points above 0.25 m labelled ground, %zu without a normal\n",
                sensor, climbed, pole_pts, without_normal);
    ASSERT_GT(pole_pts, 100U) << sensor;
    EXPECT_GT(without_normal, pole_pts / 2) << sensor << ": the poles are meant to have no trusted normal";
    EXPECT_EQ(climbed, 0U) << sensor;
  }
}

/// The hall seen by an OS0-128 with 3 cm range noise (and `dropout` of the returns missing).
sim::SimCloud roughHall(const sim::Scene& scene, std::uint32_t seed, float dropout = 0.0F) {
  sim::SimOptions opt;
  opt.range_noise_sigma = 0.03F;
  opt.dropout_prob = dropout;
  opt.seed = seed;
  return sim::simulate(scene, sim::sensorSpec("os0-128"), opt);
}

// Range noise (3 cm along the ray) makes the floor rough: single pixels leave the walk's
// tolerance, and the neighbourhood (neighbour_band) gives them back.
TEST(LocalSim, NeighbourhoodRecoversRoughFloor) {
  const sim::Scene scene = sim::makeScene("hall", 1);
  const sim::SensorSpec spec = sim::sensorSpec("os0-128");
  const sim::SimCloud cloud = roughHall(scene, 5);
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
  Params p = paramsFor(spec, hfsd::Method::Local);
  FreeSpaceDetector det(p);
  const SimScore with = scoreSim(scene, cloud, det.detect(packed.view(), cloud.sensor_to_base));
  p.neighbour_band = 0.0F;
  det.setParams(p);
  const SimScore without = scoreSim(scene, cloud, det.detect(packed.view(), cloud.sensor_to_base));
  std::printf(
      "[ INFO     ] hall, 3 cm range noise: ground IoU %.2f %% (without the neighbourhood %.2f %%), FN %zu vs %zu,"
      " highest ground point %.3f m\n",
      100 * with.iou(), 100 * without.iou(), with.fn, without.fn, with.max_ground_height);
  EXPECT_LT(with.fn, without.fn * 8 / 10);
  EXPECT_GT(with.iou(), without.iou());
  EXPECT_LE(with.max_ground_height, 0.25F);
}

// The consensus (the last stage of the neighbourhood): an obstacle pixel at the height of at
// least three ground pixels around it becomes ground. On a rough floor with missing returns
// (3 cm range noise, 30 % dropout) the walk and the band leave floor pixels as obstacles; the
// consensus gives nearly all back (measured: 18 of 72,685 floor points left obstacles; 722
// without the consensus).
TEST(LocalSim, ConsensusMakesFloorPixelsAtTheirNeighboursHeightGround) {
  const sim::Scene scene = sim::makeScene("hall", 1);
  const sim::SensorSpec spec = sim::sensorSpec("os0-128");
  const sim::SimCloud cloud = roughHall(scene, 7, 0.3F);
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
  FreeSpaceDetector det(paramsFor(spec, hfsd::Method::Local));
  const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
  std::size_t floor = 0, floor_obstacle = 0;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const sim::SimPoint& p = cloud.points[i];
    if (p.range_mm == 0 || !sim::isGroundLabel(p.label)) continue;
    ++floor;
    floor_obstacle += res.point_labels[i] == hfsd::kObstacle;
  }
  std::printf("[ INFO     ] hall, 3 cm range noise, 30 %% dropout: %zu of %zu floor points obstacles\n", floor_obstacle,
              floor);
  ASSERT_GT(floor, 50000U);
  EXPECT_LT(floor_obstacle, floor / 500);
}

// A projected cloud can put several points on one pixel; the pixel keeps the nearest. Ground
// seen past the edge of a nearer obstacle on the same pixel (beam divergence, rings falling on
// one pixel row) is ground: here every ray that meets a thin post (0.1 m wide, 0.5 degrees at
// 12 m) also returns the ground behind it. A point on the same ray 0.3 m above the ground stays
// an obstacle, and the pixels' labels do not change.
TEST(LocalSim, GroundSharingAPixelWithANearerObstacleIsGround) {
  sim::Scene scene = sim::makeScene("flat");
  sim::Cylinder post;
  post.base = Eigen::Vector3f(12.0F, 2.0F, 0.0F);
  post.radius = 0.05F;
  post.height = 2.0F;
  post.label = sim::kOtherObject;
  scene.add(post);
  const sim::SensorSpec spec = sim::sensorSpec("hdl64");
  const sim::SimCloud cloud = sim::simulate(scene, spec, sim::SimOptions());
  const float h = cloud.sensor_to_base.translation().z();  // the sensor above flat ground at z = 0
  std::vector<float> xyz;
  for (const sim::SimPoint& p : cloud.points) {
    if (p.range_mm == 0) continue;
    xyz.insert(xyz.end(), {p.x, p.y, p.z});
  }
  const std::size_t n_scene = xyz.size() / 3;
  // Behind every car point whose ray goes down: where the ray meets the ground, and where it
  // is 0.3 m above it.
  std::size_t n_hidden = 0;
  for (const sim::SimPoint& p : cloud.points) {
    if (p.range_mm == 0 || p.label != sim::kOtherObject || !(p.z < -0.05F)) continue;
    for (const float above : {0.0F, 0.3F}) {
      const float t = (above - h) / p.z;  // scale of the ray (p.x, p.y, p.z) reaching z = above - h
      if (t > 1.05F) xyz.insert(xyz.end(), {t * p.x, t * p.y, t * p.z});
      n_hidden += above == 0.0F && t > 1.05F;
    }
  }
  Params params = paramsFor(spec, hfsd::Method::Local);
  params.projection = hfsd::ProjectionMode::Spherical;
  params.row_source = hfsd::RowSource::Inclination;
  FreeSpaceDetector alone(params), shared(params);
  const Result& a = alone.detect(hfsd::packedFloatView(xyz.data(), n_scene), cloud.sensor_to_base);
  const Result& b = shared.detect(hfsd::packedFloatView(xyz.data(), xyz.size() / 3), cloud.sensor_to_base);
  std::size_t ground_hidden = 0, raised = 0, raised_ground = 0;
  for (std::size_t i = n_scene; i < xyz.size() / 3; ++i) {
    const float z_base = xyz[3 * i + 2] + h;
    const bool ground = hfsd::isGround(b.point_labels[i]);
    if (z_base < 0.15F) {
      ground_hidden += ground;
    } else {
      ++raised;
      raised_ground += ground;
    }
  }
  std::printf(
      "[ INFO     ] hdl64, post at 12 m: %zu of %zu ground points behind it on its pixels labelled ground, %zu of %zu"
      " points 0.3 m up\n",
      ground_hidden, n_hidden, raised_ground, raised);
  ASSERT_GT(n_hidden, 20U);
  ASSERT_GT(raised, 20U);
  EXPECT_GE(ground_hidden, n_hidden * 95 / 100);
  EXPECT_EQ(raised_ground, 0U);
  // The extra points are farther than the car's on their pixels: the image is the same.
  EXPECT_EQ(cv::countNonZero(a.labels != b.labels), 0);
  EXPECT_TRUE(std::equal(a.point_labels.begin(), a.point_labels.end(), b.point_labels.begin()));
}

// ---------------------------------------------------------------- shared KITTI frames

using hfsd_test::readFile;

// Ground IoU etc. of the default detector over KITTI scans, summed over points, under both
// protocols (0: benchmark, 1: hfsd; see ../shared/data/README.md).
struct KittiScore {
  std::size_t tp[2] = {0, 0}, fp[2] = {0, 0}, fn[2] = {0, 0}, scans = 0;
  double iou(int k) const { return static_cast<double>(tp[k]) / static_cast<double>(tp[k] + fp[k] + fn[k]); }
  double precision() const { return static_cast<double>(tp[0]) / static_cast<double>(tp[0] + fp[0]); }
  double recall() const { return static_cast<double>(tp[0]) / static_cast<double>(tp[0] + fn[0]); }
};

// Scores frames [0, frames) of a sequence (those present); false when none is.
bool scoreKitti(FreeSpaceDetector& det, const std::string& sequence, int frames, KittiScore& s) {
  const std::string dir = hfsd_test::sharedData() + "/semantickitti/sequences/" + sequence;
  for (int frame = 0; frame < frames; ++frame) {
    const std::string name = hfsd_test::kittiName(frame);
    std::vector<char> bin, lab;
    if (!readFile(dir + "/velodyne/" + name + ".bin", bin) || !readFile(dir + "/labels/" + name + ".label", lab))
      continue;
    const std::size_t n = bin.size() / 16;
    EXPECT_EQ(lab.size() / 4, n);
    if (lab.size() / 4 != n) continue;
    const Result& res = det.detect(hfsd_test::kittiView(bin), hfsd_test::kittiSensorToBase());
    EXPECT_TRUE(res.image.rows_from_order) << sequence << "/" << name;
    ++s.scans;
    for (std::size_t i = 0; i < n; ++i) {
      std::uint32_t l;
      std::memcpy(&l, &lab[i * 4], 4);
      l &= 0xFFFFU;
      if (l <= 1) continue;
      const bool road = l == 40 || l == 44 || l == 48 || l == 49 || l == 60;
      for (int proto = 0; proto < 2; ++proto) {
        if (proto == 0 && l == 70) continue;
        // benchmark: both ground labels are ground; hfsd (free space): paved ground alone
        const bool pred = proto == 0 ? hfsd::isGround(res.point_labels[i]) : res.point_labels[i] == hfsd::kGround;
        const bool truth = proto == 0 ? (road || l == 72) : road;
        s.tp[proto] += truth && pred;
        s.fp[proto] += !truth && pred;
        s.fn[proto] += truth && !pred;
      }
    }
  }
  return s.scans > 0;
}

// Frames 0-2 of sequence 00, summed over points: benchmark ground IoU >= 98 %, hfsd protocol
// >= 90 % (paved ground alone: label 1), precision >= 97 %, recall >= 99 %. Measured 2026-12-12: 98.34 / 91.62 / 99.29
// / 99.03.
TEST(LocalKitti, FramesZeroToTwoMeetTheGoal) {
  FreeSpaceDetector det;  // the defaults: method local, KITTI preset, rows from the firing order
  KittiScore s;
  if (!scoreKitti(det, "00", 3, s)) {
    GTEST_SKIP() << "no KITTI data at " << hfsd_test::kittiSequence00() << " (../shared/data is absent in this clone)";
  }
  std::printf("[ INFO     ] local, KITTI 00/000000-000002: benchmark IoU %.2f %% (P %.2f, R %.2f), hfsd IoU %.2f %%\n",
              100 * s.iou(0), 100 * s.precision(), 100 * s.recall(), 100 * s.iou(1));
  EXPECT_EQ(s.scans, 3U);
  EXPECT_GE(s.iou(0), 0.98);
  EXPECT_GE(s.iou(1), 0.90);
  EXPECT_GE(s.precision(), 0.97);
  EXPECT_GE(s.recall(), 0.99);
}

// The whole dev set (26 scans of sequences 00, 02, 03, 04, 06), summed over points: ahead of
// Patchwork++ on the same scans (../shared/data/README.md: benchmark IoU 96.91 %, precision
// 98.32 %, recall 98.54 %, hfsd protocol 77.53 %) with benchmark IoU >= 97.7 %, precision
// >= 99.0 %, recall >= 98.55 % and no sequence more than 0.1 points below Patchwork++'s IoU.
// Measured 2026-12-24 (rough ground kept as terrain): IoU 97.77, P 99.12, R 98.63; per
// sequence 98.85, 99.00, 95.15, 97.86, 97.10.
TEST(LocalKitti, DevSetAheadOfPatchworkPlusPlus) {
  const std::vector<std::pair<std::string, double>> sequences = {
      {"00", 97.96}, {"02", 98.86}, {"03", 91.90}, {"04", 97.08}, {"06", 97.11}};
  FreeSpaceDetector det;
  KittiScore total;
  std::size_t present = 0;
  for (const auto& [sequence, patchwork] : sequences) {
    KittiScore s;
    if (!scoreKitti(det, sequence, 6, s)) continue;
    ++present;
    std::printf("[ INFO     ] dev set %s: benchmark IoU %.2f %% (Patchwork++ %.2f %%), hfsd IoU %.2f %%\n",
                sequence.c_str(), 100 * s.iou(0), patchwork, 100 * s.iou(1));
    EXPECT_GE(100 * s.iou(0), patchwork - 0.1) << "sequence " << sequence;
    for (int k = 0; k < 2; ++k) {
      total.tp[k] += s.tp[k];
      total.fp[k] += s.fp[k];
      total.fn[k] += s.fn[k];
    }
    total.scans += s.scans;
  }
  if (present == 0)
    GTEST_SKIP() << "no KITTI dev set under " << hfsd_test::sharedData() << "/semantickitti (absent in this clone)";
  std::printf("[ INFO     ] dev set, %zu scans: benchmark IoU %.2f %% (P %.2f, R %.2f), hfsd IoU %.2f %%\n",
              total.scans, 100 * total.iou(0), 100 * total.precision(), 100 * total.recall(), 100 * total.iou(1));
  ASSERT_EQ(present, sequences.size()) << "part of the dev set is missing";
  EXPECT_EQ(total.scans, 26U);
  EXPECT_GE(total.iou(0), 0.977);
  EXPECT_GE(total.recall(), 0.9855);
  EXPECT_GE(total.precision(), 0.990);
  // Free space (hfsd protocol: paved ground, label 1, alone), measured 2026-12-24 with the
  // surface class: IoU 89.26, precision 91.47, recall 97.37 (79.00 / 79.39 / 99.39 without).
  EXPECT_GE(total.iou(1), 0.885);
  const double p1 = static_cast<double>(total.tp[1]) / static_cast<double>(total.tp[1] + total.fp[1]);
  const double r1 = static_cast<double>(total.tp[1]) / static_cast<double>(total.tp[1] + total.fn[1]);
  std::printf("[ INFO     ] dev set, hfsd protocol: precision %.2f %%, recall %.2f %%\n", 100 * p1, 100 * r1);
  EXPECT_GE(p1, 0.905);
  EXPECT_GE(r1, 0.970);
}

// ------------------------------------------------------------------------------ trail

// The off-road trail over the frames hfsd_eval --sim trail --frames 5 scores (1 m apart).
struct TrailScore {
  std::size_t tp = 0, fp = 0, fn = 0;
  std::size_t slope = 0, slope_ground = 0;            // benchmark ground on the 20 / 24 deg patches
  std::size_t rise = 0, rise_ground = 0;              // of which on the 20 deg rise ahead
  std::size_t trunk_high = 0, trunk_high_ground = 0;  // 71 more than 0.3 m above the ground
  std::size_t trunk_low = 0, trunk_low_ground = 0;    // 71 up to 0.3 m (roots, the log's base)
  std::size_t log = 0, log_ground = 0;                // the fallen log
  std::size_t branch = 0, branch_ground = 0;          // the low branches
  std::size_t stem_high = 0, stem_high_ground = 0;    // the trunks themselves more than 0.3 m up
  float stem_ground_max = 0.0F;                       // m, the highest of those taken as ground
  std::size_t shrub = 0, shrub_ground = 0;            // undergrowth (99)
  float trunk_ground_max = 0.0F;                      // m above the ground, highest trunk point taken as ground
  std::map<std::string, std::size_t> fn_at, fp_of;    // where the ground was missed, what was taken for it
  double iou() const { return static_cast<double>(tp) / static_cast<double>(std::max<std::size_t>(tp + fp + fn, 1)); }
  double precision() const { return static_cast<double>(tp) / static_cast<double>(std::max<std::size_t>(tp + fp, 1)); }
  static double share(std::size_t k, std::size_t n) { return static_cast<double>(k) / std::max<std::size_t>(n, 1); }
};

// True when w lies on box b (within 1 cm).
bool onBox(const sim::Box& b, const Eigen::Vector3f& w) {
  const Eigen::Vector3f c = w - b.centre;
  const float yaw = b.yaw_deg * static_cast<float>(M_PI) / 180.0F;
  const float lx = std::cos(yaw) * c.x() + std::sin(yaw) * c.y();
  const float ly = -std::sin(yaw) * c.x() + std::cos(yaw) * c.y();
  return std::fabs(lx) <= 0.5F * b.size.x() + 0.01F && std::fabs(ly) <= 0.5F * b.size.y() + 0.01F &&
         std::fabs(c.z()) <= 0.5F * b.size.z() + 0.01F;
}

// True when w lies on a wall of the trail's ditch (1 m wide, 0.4 m deep, y from -2.5 to -1.5
// m, x from -8 to 10 m), off its floor and its rims.
bool onDitchWall(const Eigen::Vector3f& w) {
  return w.x() > -8.0F && w.x() < 10.0F && (std::fabs(w.y() + 1.5F) < 0.03F || std::fabs(w.y() + 2.5F) < 0.03F) &&
         w.z() > -0.38F && w.z() < -0.02F;
}

// True when w lies on one of the trail's low branches (thin boxes 1.2 m up or more).
bool onBranch(const sim::Scene& scene, const Eigen::Vector3f& w) {
  for (const sim::Box& b : scene.boxes())
    if (b.label == sim::kTrunk && b.size.z() < 0.1F && b.centre.z() > 1.0F && onBox(b, w)) return true;
  return false;
}

TrailScore runTrail(const sim::SensorSpec& spec, int frames) {
  const sim::Scene scene = sim::makeScene("trail", 1);
  const sim::Box* log = nullptr;
  for (const sim::Box& b : scene.boxes())
    if (b.label == sim::kTrunk && b.size.x() > 2.5F) log = &b;
  EXPECT_NE(log, nullptr);
  FreeSpaceDetector det(paramsFor(spec, hfsd::Method::Local));
  TrailScore s;
  for (int k = 0; k < frames; ++k) {
    sim::SimOptions opt;
    opt.seed = 1U + static_cast<std::uint32_t>(k);
    opt.base_to_world.translation() = Eigen::Vector3f(static_cast<float>(k) * sim::kDefaultFrameStep, 0.0F, 0.0F);
    const sim::SimCloud cloud = sim::simulate(scene, spec, opt);
    const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::OusterRos48);
    const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
    const Eigen::Isometry3f to_world = cloud.base_to_world * cloud.sensor_to_base;
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const sim::SimPoint& p = cloud.points[i];
      if (p.range_mm == 0 || p.label <= sim::kOutlier) continue;
      const bool ground = hfsd::isGround(res.point_labels[i]);
      const Eigen::Vector3f w = to_world * Eigen::Vector3f(p.x, p.y, p.z);
      const float above = w.z() - scene.groundHeight(w.x(), w.y());
      if (p.label != sim::kVegetation) {  // unscored by the benchmark protocol
        const bool truth = sim::isBenchmarkGround(p.label);
        s.tp += truth && ground;
        s.fp += !truth && ground;
        s.fn += truth && !ground;
        const int patch = scene.patchAt(w.x(), w.y());
        const float slope = patch < 0 ? 0.0F : scene.patches()[static_cast<std::size_t>(patch)].slope;
        if (truth && !ground)
          ++s.fn_at[slope != 0.0F                                     ? "slopes"
                    : onDitchWall(w)                                  ? "ditch walls"
                    : w.z() < -0.2F                                   ? "ditch floor"
                    : w.x() > 19.0F                                   ? "plateau"
                    : w.y() < -2.5F && w.x() > -8.0F && w.x() < 10.0F ? "grass beyond the ditch"
                    : p.label == sim::kTerrain                        ? "other level grass"
                                                                      : "level track"];
        if (!truth && ground)
          ++s.fp_of[p.label == sim::kTrunk         ? (onBox(*log, w) ? "log"
                                                      : above > 0.3F ? (onBranch(scene, w) ? "branch" : "trunk>0.3")
                                                                     : "trunk<=0.3")
                    : p.label == sim::kOtherObject ? "undergrowth"
                    : p.label == sim::kPerson      ? "person"
                                                   : "other"];
        if (truth && patch >= 0 && std::fabs(scene.patches()[static_cast<std::size_t>(patch)].slope) > 0.3F) {
          ++s.slope;
          s.slope_ground += ground;
          if (scene.patches()[static_cast<std::size_t>(patch)].slope > 0.0F) {
            ++s.rise;
            s.rise_ground += ground;
          }
        }
      }
      if (p.label == sim::kTrunk) {
        (above > 0.3F ? s.trunk_high : s.trunk_low) += 1;
        (above > 0.3F ? s.trunk_high_ground : s.trunk_low_ground) += ground;
        if (ground) s.trunk_ground_max = std::max(s.trunk_ground_max, above);
        if (onBox(*log, w)) {
          ++s.log;
          s.log_ground += ground;
        } else if (above > 0.5F && onBranch(scene, w)) {
          ++s.branch;
          s.branch_ground += ground;
        } else if (above > 0.3F) {
          ++s.stem_high;
          s.stem_high_ground += ground;
          if (ground) s.stem_ground_max = std::max(s.stem_ground_max, above);
        }
      }
      if (p.label == sim::kOtherObject) {
        ++s.shrub;
        s.shrub_ground += ground;
      }
    }
  }
  std::printf(
      "[ INFO     ] trail %s x %d: IoU %.2f %%, precision %.2f %%, slope kept %.1f %% of %zu (20 deg rise %.1f %%, 24 "
      "deg bank %.1f %%), 71 > 0.3 m "
      "ground %zu of %zu, 71 <= 0.3 m ground %.1f %% of %zu, log ground %zu of %zu, undergrowth ground "
      "%.1f %% of %zu\n",
      spec.name.c_str(), frames, 100.0 * s.iou(), 100.0 * s.precision(),
      100.0 * TrailScore::share(s.slope_ground, s.slope), s.slope, 100.0 * TrailScore::share(s.rise_ground, s.rise),
      100.0 * TrailScore::share(s.slope_ground - s.rise_ground, s.slope - s.rise), s.trunk_high_ground, s.trunk_high,
      100.0 * TrailScore::share(s.trunk_low_ground, s.trunk_low), s.trunk_low, s.log_ground, s.log,
      100.0 * TrailScore::share(s.shrub_ground, s.shrub), s.shrub);
  std::string fn, fp;
  for (const auto& kv : s.fn_at) fn += " " + kv.first + " " + std::to_string(kv.second);
  for (const auto& kv : s.fp_of) fp += " " + kv.first + " " + std::to_string(kv.second);
  std::printf(
      "[ INFO     ]   missed ground:%s; taken for ground:%s; highest 71 point taken %.2f m; trunks "
      "(cylinders) > 0.3 m ground %zu of %zu (highest %.2f m), branches ground %zu of %zu\n",
      fn.c_str(), fp.c_str(), s.trunk_ground_max, s.stem_high_ground, s.stem_high, s.stem_ground_max, s.branch_ground,
      s.branch);
  return s;
}

// The trail is built as documented: track, grass, ditch, slopes, trunks, undergrowth, the log,
// the person and a puddle that returns nothing; and it is the same for the same seed.
TEST(LocalSim, TrailSceneHasTrackGrassTreesAndAPuddle) {
  const sim::Scene scene = sim::makeScene("trail", 1);
  EXPECT_EQ(scene.labels(),
            (std::vector<std::uint32_t>{sim::kUnlabeled, sim::kPerson, sim::kOtherGround, sim::kOtherStructure,
                                        sim::kVegetation, sim::kTrunk, sim::kTerrain, sim::kOtherObject}));
  EXPECT_EQ(scene.boxes().size(), sim::makeScene("trail", 1).boxes().size());
  EXPECT_NE(scene.cylinders()[0].base, sim::makeScene("trail", 2).cylinders()[0].base);
  const sim::SimCloud cloud = sim::simulate(scene, sim::sensorSpec("os0-128"), sim::SimOptions());
  const sim::GroundPatch& puddle = scene.patches().front();
  ASSERT_EQ(puddle.label, sim::kUnlabeled);
  std::map<std::uint32_t, std::size_t> count;
  std::size_t puddle_returns = 0, ditch_wall = 0, ditch_wall_terrain = 0;
  for (const sim::SimPoint& p : cloud.points) {
    if (p.range_mm == 0) continue;
    ++count[p.label];
    // Inside the puddle by more than the track's bumps can move a return along its ray.
    const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(p.x, p.y, p.z);
    if (onDitchWall(w)) {  // the soil the ditch is dug in: terrain, as its floor
      ++ditch_wall;
      ditch_wall_terrain += p.label == sim::kTerrain;
    }
    puddle_returns += puddle.x0 + 0.05F < w.x() && w.x() < puddle.x1 - 0.05F && puddle.y0 + 0.05F < w.y() &&
                      w.y() < puddle.y1 - 0.05F && std::fabs(w.z()) < 0.05F;
  }
  std::printf(
      "[ INFO     ] trail os0-128: track %zu, grass %zu, trunk %zu, undergrowth %zu, vegetation %zu, "
      "ditch walls %zu, person %zu points\n",
      count[sim::kOtherGround], count[sim::kTerrain], count[sim::kTrunk], count[sim::kOtherObject],
      count[sim::kVegetation], ditch_wall, count[sim::kPerson]);
  EXPECT_GT(count[sim::kOtherGround], 10000U);
  EXPECT_GT(count[sim::kTerrain], 50000U);
  EXPECT_GT(count[sim::kTrunk], 2000U);
  EXPECT_GT(count[sim::kOtherObject], 200U);
  EXPECT_GT(count[sim::kVegetation], 1000U);
  EXPECT_GT(ditch_wall, 50U);
  EXPECT_EQ(ditch_wall_terrain, ditch_wall) << "the ditch's walls are terrain";
  EXPECT_GT(count[sim::kPerson], 100U);
  EXPECT_EQ(count[sim::kUnlabeled], 0U);
  EXPECT_EQ(puddle_returns, 0U);  // the puddle gives no return
  // The slopes: 20 deg up ahead and a 24 deg bank behind.
  EXPECT_NEAR(scene.groundHeight(20.0F, 0.0F) - scene.groundHeight(12.0F, 0.0F), 2.88F, 1e-3F);
  EXPECT_NEAR(scene.groundHeight(-24.0F, 5.0F) - scene.groundHeight(-14.0F, 5.0F), 4.5F, 1e-3F);
  EXPECT_NEAR(scene.groundHeight(0.0F, -2.0F), -0.4F, 1e-6F);  // the ditch
}

// The detector on the trail, default parameters, the 5 frames of hfsd_eval --sim trail
// --frames 5. Measured 2026-12-24, os0-128 / hdl64 / os0-64 / 64 beams over +-16.6 deg x 1024
// (an OS1-64 of the first generation), the ditch's walls labelled terrain:
//   benchmark IoU 86.18 / 95.01 / 84.37 / 93.04 %, precision 99.73 / 99.52 / 99.65 / 99.40 %;
//   slope points (20 and 24 deg) ground 83.0 / 91.8 / 69.5 / 87.1 % (the 20 deg rise 89.9 /
//   97.7 / 79.4 / 95.9 %, the 24 deg bank 74.7 / 82.7 / 57.9 / 76.7 %; terrain_slope keeps what
//   max_gradient 0.35 loses); trunk points (label 71) more than 0.3 m up taken as ground 40 /
//   22 / 0 / 80, of which on the trunks themselves 2 / 0 / 0 / 1 (highest 0.36 / - / - / 0.49
//   m), the rest on the low branches 1.2-2.5 m up; the log 1.0 / 2.7 / 1.1 / 1.0 % ground;
//   label 71 up to 0.3 m (roots) 12.2 / 16.1 / 12.7 / 36.0 % and undergrowth 19.2 / 14.8 / 36.9
//   / 15.4 % ground. Most of what is missed is the ditch (floor and walls) and the grass beyond it.
// The assertions are floors against regressions (measured - 0.5 to 1 point; ceilings:
// measured), not the goals (IoU and precision >= 97 %, >= 95 % of the slope points ground, no
// trunk point more than 0.3 m up ground), which only the precision meets.
TEST(LocalSim, TrailFloors) {
  struct Case {
    sim::SensorSpec spec;
    double iou, precision, slope, log_ground;
    std::size_t stem_ground;  // trunk (cylinder) points more than 0.3 m up taken as ground
  };
  sim::SensorSpec os1_64 = sim::customSensor(64, 1024, 16.6F, -16.6F, sim::Layout::Organized);
  os1_64.name = "os1-64 (64 x 1024, +-16.6 deg)";
  const Case cases[] = {
      {sim::sensorSpec("os0-128"), 0.855, 0.992, 0.820, 0.020, 2},
      {sim::sensorSpec("hdl64"), 0.945, 0.990, 0.910, 0.037, 0},
      {sim::sensorSpec("os0-64"), 0.838, 0.991, 0.685, 0.021, 0},
      {os1_64, 0.925, 0.989, 0.860, 0.020, 1},
  };
  for (const Case& c : cases) {
    const TrailScore s = runTrail(c.spec, 5);
    ASSERT_GT(s.slope, 10000U) << c.spec.name;
    ASSERT_GT(s.stem_high, 10000U) << c.spec.name;
    ASSERT_GT(s.log, 1000U) << c.spec.name;
    EXPECT_GE(s.iou(), c.iou) << c.spec.name;
    EXPECT_GE(s.precision(), c.precision) << c.spec.name;
    EXPECT_GE(TrailScore::share(s.slope_ground, s.slope), c.slope) << c.spec.name;
    // The fallen log (0.45 m high) is an obstacle: only points at its foot, in the grass's
    // bumps, are ground.
    EXPECT_LE(TrailScore::share(s.log_ground, s.log), c.log_ground) << c.spec.name;
    EXPECT_LE(s.stem_high_ground, c.stem_ground) << c.spec.name;
  }
}

// Uneven-beam sensors (the Pandar64, Ouster's gradient OS1-32, the VLP-32C: beams dense near
// the horizon, sparse below) on the yard, packed without a ring field and with rows from the
// inclination, so the beam table is what puts each beam in its own row. The uniform rows over
// the same field of view (several beams in one row, empty rows between) do worse. The Pandar64
// and the OS1-32 score within 1 point of an even-beam sensor with the same rows and field of
// view, or better; the VLP-32C does not (its three lowest beams, -25, -15.6 and -11.3 degrees,
// see little of the ground near the vehicle: sidewalk beyond the curb missed), and is held to
// 2 points. The HDL-64E (its 64 beams within +2 .. -24.9 degrees) is printed alongside.
// Measured 2026-12-24 (even / table / uniform rows): pandar64 95.97 / 96.38 / 94.81 %,
// os1-32-g 92.23 / 94.16 / 90.49 %, vlp32c 95.53 / 93.65 / 89.83 %; hdl64 97.52 %.
TEST(LocalSim, UnevenBeamsWithTheirTableMatchAnEvenBeamSensor) {
  const sim::Scene scene = sim::makeScene("yard", 1);
  const auto score = [&](const sim::SensorSpec& spec, const hfsd::SensorModel& model) {
    const sim::SimCloud cloud = sim::simulate(scene, spec);
    const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::Kitti16);
    Params p = paramsFor(spec, hfsd::Method::Local);
    p.sensor = model;
    p.row_source = hfsd::RowSource::Inclination;
    FreeSpaceDetector det(p);
    return scoreSim(scene, cloud, det.detect(packed.view(), cloud.sensor_to_base)).iou();
  };
  const sim::SensorSpec hdl64 = sim::sensorSpec("hdl64");
  std::printf("[ INFO     ] yard ground IoU: hdl64 %.2f %%\n", 100 * score(hdl64, hdl64.model));
  for (const auto& [name, allowed_loss] :
       {std::pair<const char*, double>{"pandar64", 0.01}, {"os1-32-g", 0.01}, {"vlp32c", 0.02}}) {
    const sim::SensorSpec table = sim::sensorSpec(name);
    ASSERT_EQ(table.model.beam_elevation_deg.size(), static_cast<std::size_t>(table.model.rows)) << name;
    const sim::SensorSpec even = sim::customSensor(table.model.rows, table.model.cols, table.model.fov_up_deg,
                                                   table.model.fov_down_deg, sim::Layout::Unorganized);
    hfsd::SensorModel uniform = table.model;
    uniform.beam_elevation_deg.clear();
    const double iou_even = score(even, even.model), iou_table = score(table, table.model);
    const double iou_uniform = score(table, uniform);
    std::printf(
        "[ INFO     ] yard ground IoU: even %d beams %.2f %%, %s with its beam table %.2f %%, on uniform rows "
        "%.2f %%\n",
        table.model.rows, 100 * iou_even, name, 100 * iou_table, 100 * iou_uniform);
    EXPECT_GE(iou_table, iou_even - allowed_loss) << name;
    EXPECT_LT(iou_uniform, iou_table) << name;
  }
}

}  // namespace
