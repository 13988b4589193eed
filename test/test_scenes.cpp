// Paper-mode behaviour on ray-cast scenes (hfsd_sim) and on the real KITTI frames.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/surface_normals.hpp"
#include "label_counts.hpp"
#include "sim/simulator.hpp"
#include "test_inputs.hpp"

namespace {

namespace sim = hfsd::sim;
using hfsd::FreeSpaceDetector;
using hfsd::Params;
using hfsd::Result;

constexpr float kPi = 3.14159265358979323846F;

// The paper's method (these tests pin its behaviour; the default method is `local`).
Params paper() {
  Params p;
  p.method = hfsd::Method::Paper;
  p.keep_normals = true;
  return p;
}

sim::SensorSpec kittiLikeOrganized() {
  sim::SensorSpec s = sim::sensorSpec("hdl64");
  s.layout = sim::Layout::Organized;
  return s;
}

struct Scored {
  std::size_t floor_valid = 0, floor_ground = 0, other_valid = 0, other_ground = 0;
  // floor points whose 3x3 stencil is complete (the paper gives the others no normal)
  std::size_t floor_stencil = 0, floor_stencil_ground = 0;
};

// Counts by the simulator's truth: floor = ground labels of the hfsd protocol.
Scored score(const sim::SimCloud& cloud, const Result& res) {
  Scored s;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const sim::SimPoint& p = cloud.points[i];
    if (p.range_mm == 0) continue;
    const bool floor = sim::isGroundLabel(p.label);
    const bool ground = hfsd::isGround(res.point_labels[i]);
    if (floor) {
      ++s.floor_valid;
      s.floor_ground += ground;
      const std::int32_t pix = res.image.point_pixel[i];
      if (pix >= 0 && res.has_normal.ptr<std::uint8_t>()[pix]) {
        ++s.floor_stencil;
        s.floor_stencil_ground += ground;
      }
    } else {
      ++s.other_valid;
      s.other_ground += ground;
    }
  }
  return s;
}

// On a perfect floor, V is the floor alone and eq. 8 becomes a statement about the height
// distribution of V: k = 1 keeps about 68 % of Gaussian height noise, k = 3 about 99.7 %.
// The outermost floor ring borders no-returns (sky beyond max range), so the paper's rule
// "a stencil touching an invalid pixel gives no normal" takes that one ring out of V.
TEST(PaperScenes, FlatFloorIsGroundWithVerticalNormals) {
  const sim::Scene scene = sim::makeScene("flat");
  sim::SimOptions opt;
  opt.mount_height = 1.8F;
  const sim::SimCloud cloud = sim::simulate(scene, kittiLikeOrganized(), opt);
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::Kitti16);

  Params p = paper();
  p.sigma_factor = 3.0F;
  FreeSpaceDetector det(p);
  const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
  const Scored s = score(cloud, res);
  ASSERT_GT(s.floor_valid, 50000U);
  EXPECT_GE(static_cast<double>(s.floor_stencil) / s.floor_valid, 0.97);  // all but ~1 ring of ~57
  EXPECT_GE(static_cast<double>(s.floor_stencil_ground) / s.floor_stencil, 0.99);
  EXPECT_GE(static_cast<double>(s.floor_ground) / s.floor_valid, 0.97);

  // Normals (target frame) of floor pixels within 1 degree of vertical.
  const float cos1 = std::cos(1.0F * kPi / 180.0F);
  std::size_t with_normal = 0, vertical = 0;
  for (int r = 0; r < res.normals.rows; ++r)
    for (int c = 0; c < res.normals.cols; ++c) {
      if (!res.has_normal.at<std::uint8_t>(r, c)) continue;
      ++with_normal;
      vertical += std::abs(res.normals.at<cv::Vec3f>(r, c)[2]) >= cos1;
    }
  ASSERT_GT(with_normal, 50000U);
  EXPECT_EQ(vertical, with_normal);
  EXPECT_NEAR(res.mu_v, 0.0, 1e-3);  // floor at z = 0 in base_link
}

TEST(PaperScenes, OneSigmaFilterKeepsAboutTwoThirdsOfNoisyFloor) {
  const sim::Scene scene = sim::makeScene("flat");
  sim::SimOptions opt;
  opt.range_noise_sigma = 0.02F;
  opt.seed = 7;
  const sim::SimCloud cloud = sim::simulate(scene, kittiLikeOrganized(), opt);
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::Kitti16);
  Params p = paper();
  p.normal_z_min = 0.0F;  // every normal passes: V = all floor pixels with a normal
  FreeSpaceDetector det(p);
  const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
  std::size_t in_v = 0, in_g = 0;
  for (int r = 0; r < res.labels.rows; ++r)
    for (int c = 0; c < res.labels.cols; ++c) {
      if (!res.has_normal.at<std::uint8_t>(r, c)) continue;
      ++in_v;
      in_g += hfsd::isGround(res.labels.at<std::uint8_t>(r, c));
    }
  ASSERT_EQ(in_v, res.n_vertical);
  const double kept = static_cast<double>(in_g) / in_v;
  // Height noise is a mixture of Gaussians (noise along rays of different inclination), so the
  // fraction within 1 sigma is near, not at, 68 %.
  EXPECT_GT(kept, 0.55);
  EXPECT_LT(kept, 0.85);
}

TEST(PaperScenes, PitchedSensorWithMatchingTransformSeesGround) {
  const sim::Scene scene = sim::makeScene("flat");
  sim::SimOptions opt;
  opt.pitch_deg = 10.0F;  // nose down
  const sim::SimCloud cloud = sim::simulate(scene, kittiLikeOrganized(), opt);
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::Kitti16);
  Params p = paper();
  p.sigma_factor = 3.0F;
  FreeSpaceDetector det(p);
  const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
  const Scored s = score(cloud, res);
  ASSERT_GT(s.floor_valid, 50000U);
  EXPECT_GE(static_cast<double>(s.floor_stencil) / s.floor_valid, 0.96);
  // Heights of a perfect floor differ only by float rounding after the rotation, which grows
  // with range; its tails put ~1.5 % of the points beyond 3 sigma of that rounding noise.
  EXPECT_GE(static_cast<double>(s.floor_stencil_ground) / s.floor_stencil, 0.98);
  EXPECT_NEAR(res.mu_v, 0.0, 1e-3);
  const float cos1 = std::cos(1.0F * kPi / 180.0F);
  for (int r = 0; r < res.normal_z.rows; ++r)
    for (int c = 0; c < res.normal_z.cols; ++c)
      if (res.has_normal.at<std::uint8_t>(r, c)) {
        ASSERT_GE(std::abs(res.normal_z.at<float>(r, c)), cos1) << r << "," << c;
      }

  // Without the transform, the floor is tilted by 10 degrees in the frame used: cos(10) =
  // 0.985 still passes 0.90, but a threshold of 0.99 rejects all of it.
  Params strict = p;
  strict.normal_z_min = 0.99F;
  det.setParams(strict);
  const Scored wrong = score(cloud, det.detect(packed.view(), Eigen::Isometry3f::Identity()));
  EXPECT_EQ(wrong.floor_ground, 0U);
  const Scored right = score(cloud, det.detect(packed.view(), cloud.sensor_to_base));
  EXPECT_GE(static_cast<double>(right.floor_stencil_ground) / right.floor_stencil, 0.98);
}

// A scene with a floor, a wall ahead and a 1 m box: no wall or box-side point above the
// floor is ground. The wall's lowest ring lies within 5 cm of the floor and its stencil
// reaches the floor ring in front of it, so its normal is nearly vertical: geometrically it
// is floor, and the paper's features cannot tell it apart (pinned below: only that ring).
TEST(PaperScenes, WallAndBoxSidesAreNeverGround) {
  sim::Scene scene = sim::makeScene("flat");
  sim::Plane wall;
  wall.point = Eigen::Vector3f(12.0F, 0.0F, 0.0F);
  wall.normal = -Eigen::Vector3f::UnitX();
  wall.label = sim::kBuilding;
  scene.add(wall);
  sim::Box box;
  box.centre = Eigen::Vector3f(-5.0F, 3.0F, 0.5F);
  box.size = Eigen::Vector3f(1.0F, 1.0F, 1.0F);
  box.label = sim::kOtherObject;
  scene.add(box);
  const sim::SimCloud cloud = sim::simulate(scene, kittiLikeOrganized(), sim::SimOptions());
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::Kitti16);
  FreeSpaceDetector det(paper());
  const Result& res = det.detect(packed.view(), cloud.sensor_to_base);

  std::size_t wall_pts = 0, side_pts = 0, wall_base_ground = 0;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const sim::SimPoint& sp = cloud.points[i];
    if (sp.range_mm == 0 || sim::isGroundLabel(sp.label)) continue;
    const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(sp.x, sp.y, sp.z);
    const bool ground = hfsd::isGround(res.point_labels[i]);
    if (sp.label == sim::kBuilding) {
      ++wall_pts;
      if (w.z() < 0.06F) {
        wall_base_ground += ground;
      } else {
        EXPECT_FALSE(ground) << "wall point " << i << " z " << w.z();
      }
    } else if (sp.label == sim::kOtherObject && w.z() < 0.98F) {  // box side, not its top
      ++side_pts;
      EXPECT_FALSE(ground && w.z() > 0.06F) << "box side point " << i << " z " << w.z();
    }
  }
  EXPECT_GT(wall_pts, 1000U);
  EXPECT_GT(side_pts, 50U);
  EXPECT_LE(wall_base_ground, 2U * 2048U);  // at most the lowest ring, across the wall's columns
}

TEST(PaperScenes, NanInfAndZeroPointsAreInvalidNeverGround) {
  const sim::Scene scene = sim::makeScene("flat");
  sim::SimCloud cloud = sim::simulate(scene, kittiLikeOrganized(), sim::SimOptions());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<std::size_t> bad;
  for (std::size_t i = 40 * cloud.width; i < cloud.points.size(); i += 997) {
    sim::SimPoint& p = cloud.points[i];
    switch (bad.size() % 3) {
      case 0: p.x = nan; break;
      case 1: p.z = -inf; break;
      default: p.x = p.y = p.z = 0.0F; break;
    }
    bad.push_back(i);
  }
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::Xyz12);
  FreeSpaceDetector det(paper());
  const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
  for (std::size_t i : bad) {
    EXPECT_EQ(res.point_labels[i], hfsd::kInvalid) << i;
    EXPECT_EQ(res.image.point_pixel[i], -1) << i;
  }
  EXPECT_TRUE(hfsd_test::countsMatchLabels(res, cloud.points.size()));
  EXPECT_GE(res.n_invalid, bad.size());
  EXPECT_GT(res.n_ground, 0U);
}

// The floor behind the sensor crosses azimuth 180 degrees, i.e. columns 0 and w-1. The same
// cloud with its columns rolled by w/2 has those pixels in the middle of the image: with the
// seam wrapped, their normals (detector and computeSurfaceNormals) are the same either way.
// Without wrapping (a one-sided stencil at the border) they differ: range noise makes the
// stencil matter, which the control below checks, so this test fails without the wrap.
TEST(PaperScenes, SeamHasNoHoleInNormals) {
  const sim::Scene scene = sim::makeScene("flat");
  sim::SimOptions opt;
  opt.range_noise_sigma = 0.02F;
  const sim::SimCloud cloud = sim::simulate(scene, kittiLikeOrganized(), opt);
  const int w = static_cast<int>(cloud.width), h = static_cast<int>(cloud.height), half = w / 2;
  sim::SimCloud rolled = cloud;
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      rolled.points[static_cast<std::size_t>(r * w + (c + half) % w)] =
          cloud.points[static_cast<std::size_t>(r * w + c)];
    }
  }
  const sim::PackedCloud packed = sim::pack(cloud, sim::PointLayout::Kitti16);
  const sim::PackedCloud packed_rolled = sim::pack(rolled, sim::PointLayout::Kitti16);
  FreeSpaceDetector det(paper()), det_rolled(paper());
  const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
  const Result& rr = det_rolled.detect(packed_rolled.view(), cloud.sensor_to_base);
  ASSERT_EQ(res.has_normal.cols, w);
  ASSERT_EQ(rr.has_normal.cols, w);
  cv::Mat n_wrap, has_wrap, n_roll, has_roll, n_open, has_open;
  hfsd::computeSurfaceNormals(res.image, n_wrap, has_wrap, /*wrap_columns=*/true);
  hfsd::computeSurfaceNormals(rr.image, n_roll, has_roll, /*wrap_columns=*/true);
  hfsd::computeSurfaceNormals(res.image, n_open, has_open, /*wrap_columns=*/false);
  const auto differ = [](const cv::Vec3f& a, const cv::Vec3f& b, float tol) { return cv::norm(a - b) > tol; };
  int checked = 0, open_differs = 0, up = 0;
  for (int r = 1; r + 1 < h; ++r) {
    for (const int c : {0, w - 1}) {
      const int rc = (c + half) % w;  // the same pixel in the rolled image, away from any border
      if (!has_roll.at<std::uint8_t>(r, rc)) continue;
      ++checked;
      // The detector's fused kernel: a normal at the seam, the one of the interior pixel.
      ASSERT_TRUE(res.has_normal.at<std::uint8_t>(r, c)) << "row " << r << " col " << c;
      ASSERT_TRUE(rr.has_normal.at<std::uint8_t>(r, rc)) << "row " << r << " col " << rc;
      EXPECT_FALSE(differ(res.normals.at<cv::Vec3f>(r, c), rr.normals.at<cv::Vec3f>(r, rc), 1e-5F))
          << "row " << r << " col " << c << ": " << res.normals.at<cv::Vec3f>(r, c) << " vs "
          << rr.normals.at<cv::Vec3f>(r, rc);
      EXPECT_EQ(res.labels.at<std::uint8_t>(r, c), rr.labels.at<std::uint8_t>(r, rc)) << "row " << r;
      // computeSurfaceNormals: the same with the wrap, another normal without it.
      ASSERT_TRUE(has_wrap.at<std::uint8_t>(r, c)) << "row " << r << " col " << c;
      EXPECT_FALSE(differ(n_wrap.at<cv::Vec3f>(r, c), n_roll.at<cv::Vec3f>(r, rc), 1e-5F)) << "row " << r;
      open_differs +=
          !has_open.at<std::uint8_t>(r, c) || differ(n_open.at<cv::Vec3f>(r, c), n_roll.at<cv::Vec3f>(r, rc), 1e-3F);
      up += std::abs(res.normals.at<cv::Vec3f>(r, c)[2]) > 0.9F;
    }
  }
  EXPECT_GT(checked, 60);
  EXPECT_GT(up, checked * 3 / 4) << "the floor's normals at the seam are not up (noise tilts a few)";
  EXPECT_GT(open_differs, checked / 2)
      << "the seam's normals without wrapping are those with it: the test cannot see the wrap";
}

// The same scene organized and flattened into an unorganized cloud (KITTI order) projects
// back onto the same pixels, so the labels agree up to projection collisions.
TEST(PaperScenes, OrganizedAndUnorganizedGiveSameLabels) {
  const sim::Scene scene = sim::makeScene("hall", 3);
  const sim::SimCloud organized = sim::simulate(scene, kittiLikeOrganized(), sim::SimOptions());
  sim::SimCloud flat = organized;
  flat.height = 1;
  flat.width = static_cast<std::uint32_t>(flat.points.size());
  const sim::PackedCloud po = sim::pack(organized, sim::PointLayout::Kitti16);
  const sim::PackedCloud pf = sim::pack(flat, sim::PointLayout::Kitti16);

  FreeSpaceDetector det_o(paper()), det_f(paper());
  const Result& ro = det_o.detect(po.view(), organized.sensor_to_base);
  const Result& rf = det_f.detect(pf.view(), organized.sensor_to_base);
  ASSERT_FALSE(ro.image.projected);
  ASSERT_TRUE(rf.image.projected);
  ASSERT_EQ(ro.point_labels.size(), rf.point_labels.size());
  std::size_t same = 0, valid = 0;
  for (std::size_t i = 0; i < ro.point_labels.size(); ++i) {
    if (ro.point_labels[i] == hfsd::kInvalid) continue;
    ++valid;
    same += ro.point_labels[i] == rf.point_labels[i];
  }
  ASSERT_GT(valid, 60000U);
  EXPECT_GE(static_cast<double>(same) / valid, 0.995) << same << " of " << valid;
  EXPECT_GT(ro.n_ground, 10000U);
}

// Every buffer layout of the same points gives identical labels.
TEST(PaperScenes, PointLayoutsGiveEqualLabels) {
  const sim::Scene scene = sim::makeScene("hall", 5);
  const sim::SimCloud cloud = sim::simulate(scene, sim::sensorSpec("os0-128"), sim::SimOptions());
  FreeSpaceDetector det(paper());
  std::vector<std::uint8_t> reference;
  for (sim::PointLayout layout : sim::allPointLayouts()) {
    for (bool with_label : {false, true}) {
      const sim::PackedCloud packed = sim::pack(cloud, layout, with_label);
      const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
      if (reference.empty()) {
        reference = res.point_labels;
        ASSERT_GT(res.n_ground, 1000U);
      } else {
        EXPECT_EQ(res.point_labels, reference)
            << sim::toString(layout) << " label=" << with_label << " point_step " << packed.point_step;
      }
    }
  }
  EXPECT_EQ(sim::pack(cloud, sim::PointLayout::OusterPcd22).point_step, 22U);
  EXPECT_EQ(sim::pack(cloud, sim::PointLayout::OusterRos48).point_step, 48U);
}

// ---------------------------------------------------------------- real KITTI frame

using hfsd_test::readFile;

TEST(PaperKitti, LabelsEveryPointOfFrame0) {
  const std::string dir = hfsd_test::kittiSequence00();
  std::vector<char> bin, lab;
  if (!readFile(dir + "/velodyne/000000.bin", bin) || !readFile(dir + "/labels/000000.label", lab)) {
    GTEST_SKIP() << "no KITTI data at " << dir << " (../shared/data is absent in this clone)";
  }
  const std::size_t n = bin.size() / 16;
  ASSERT_EQ(lab.size() / 4, n);
  const hfsd::CloudView view = hfsd_test::kittiView(bin);
  FreeSpaceDetector det(paper());  // KITTI preset
  const Result& res = det.detect(view, hfsd_test::kittiSensorToBase());
  ASSERT_EQ(res.point_labels.size(), n);
  EXPECT_TRUE(hfsd_test::countsMatchLabels(res, n));
  EXPECT_GT(res.n_ground, n / 10);
  EXPECT_GT(res.n_obstacle, n / 10);

  // Ground IoU, benchmark protocol: ground = {40,44,48,49,60,72}; 0, 1, 70 not scored.
  std::size_t tp = 0, fp = 0, fn = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t l;
    std::memcpy(&l, &lab[i * 4], 4);
    l &= 0xFFFFU;
    if (l == 0 || l == 1 || l == 70) continue;
    const bool truth = l == 40 || l == 44 || l == 48 || l == 49 || l == 60 || l == 72;
    const bool pred = hfsd::isGround(res.point_labels[i]);
    tp += truth && pred;
    fp += !truth && pred;
    fn += truth && !pred;
  }
  const double iou = 100.0 * tp / static_cast<double>(tp + fp + fn);
  std::printf(
      "[ INFO     ] paper mode, KITTI 00/000000, benchmark protocol: ground IoU %.2f %% "
      "(TP %zu FP %zu FN %zu)\n",
      iou, tp, fp, fn);
  EXPECT_GT(iou, 30.0);  // the paper's method finds a good part of the road, not all of it
}

}  // namespace
