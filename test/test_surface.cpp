// The ground's surface class (Params: terrain_*): paved ground stays kGround, rough or
// brighter ground becomes kTerrain, and the free-space grid follows GridParams::terrain.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "label_counts.hpp"

namespace {

using hfsd::FreeSpaceDetector;
using hfsd::Params;
using hfsd::Result;

constexpr float kHeight = 1.8F;  // sensor above the floor (m)
constexpr int kRows = 64, kCols = 1024;

// A patch of the floor: x in [x0, x1], y in [y0, y1].
struct Patch {
  float x0, x1, y0, y1;
  bool contains(float x, float y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};

// An organized 64 x 1024 scan (x y z intensity per point, sensor frame) of a level floor
// kHeight below the sensor, beams from -3 to -30 degrees: the floor has intensity
// `intensity`; inside `rough` its height is uniform noise of +-`amplitude` m and its
// intensity `patch_intensity`; beyond `step_x` the floor is `step` m higher (a sidewalk); a
// wall (the plane x = wall_x) stands on it.
struct Floor {
  float intensity = 0.2F;
  Patch rough{0, 0, 0, 0};
  float amplitude = 0.0F;
  float patch_intensity = 0.2F;
  float step_x = 1e9F, step = 0.0F;
  float wall_x = 1e9F;
  float bumps = 0.0F, wavelength = 2.0F;  // inside `rough`: bumps * sin(2 pi x / wl) * sin(2 pi y / wl) too
  std::uint32_t seed = 1;

  std::vector<float> scan() const {
    std::vector<float> pts(static_cast<std::size_t>(kRows) * kCols * 4, 0.0F);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> noise(-1.0F, 1.0F);
    for (int r = 0; r < kRows; ++r) {
      const float elev = (-3.0F - 27.0F * static_cast<float>(r) / (kRows - 1)) * static_cast<float>(M_PI) / 180.0F;
      for (int c = 0; c < kCols; ++c) {
        const float az =
            static_cast<float>(M_PI) - 2.0F * static_cast<float>(M_PI) * (static_cast<float>(c) + 0.5F) / kCols;
        const float dx = std::cos(elev) * std::cos(az), dy = std::cos(elev) * std::sin(az), dz = std::sin(elev);
        float t = kHeight / -dz;  // the level floor
        float x = t * dx, y = t * dy;
        float ground = 0.0F;
        if (x > step_x) {
          ground = step;
          t = (kHeight - step) / -dz;
          x = t * dx;
          y = t * dy;
        }
        float value = intensity;
        if (rough.contains(x, y)) {
          const float k = 2.0F * static_cast<float>(M_PI) / wavelength;
          ground += amplitude * noise(rng) + bumps * std::sin(k * x) * std::sin(k * y);
          t = (kHeight - ground) / -dz;
          x = t * dx;
          y = t * dy;
          value = patch_intensity;
        }
        if (x > wall_x && dx > 0.0F) {  // the ray meets the wall first
          t = wall_x / dx;
          x = wall_x;
          y = t * dy;
          value = intensity;
        }
        float* p = &pts[(static_cast<std::size_t>(r) * kCols + c) * 4];
        p[0] = x;
        p[1] = y;
        p[2] = t * dz;
        p[3] = value;
      }
    }
    return pts;
  }
};

Eigen::Isometry3f sensorToBase() {
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.translation() = Eigen::Vector3f(0.0F, 0.0F, kHeight);
  return T;
}

// The scan as the detector's view: x y z intensity.
hfsd::CloudView floorView(const std::vector<float>& pts) {
  return hfsd::packedFloatView(pts.data(), pts.size() / 4, 4, kRows);
}

// A lawn (kLawn, +-4 cm) in a smooth floor of one intensity.
Floor lawn() {
  Floor f;
  f.rough = Patch{4.0F, 12.0F, 2.0F, 9.0F};
  f.amplitude = 0.04F;
  return f;
}

struct Split {
  std::size_t paved_in = 0, terrain_in = 0, paved_out = 0, terrain_out = 0;
  double terrainShareIn() const {
    return static_cast<double>(terrain_in) / std::max<std::size_t>(paved_in + terrain_in, 1);
  }
  double terrainShareOut() const {
    return static_cast<double>(terrain_out) / std::max<std::size_t>(paved_out + terrain_out, 1);
  }
};

// Labels of the ground points inside and outside `patch`, from a detect() of `pts`.
Split split(const Result& res, const std::vector<float>& pts, const Patch& patch, std::size_t floats = 4) {
  Split s;
  for (std::size_t i = 0; i < res.point_labels.size(); ++i) {
    const std::uint8_t l = res.point_labels[i];
    if (!hfsd::isGround(l)) continue;
    const bool in = patch.contains(pts[i * floats], pts[i * floats + 1]);
    const bool t = l == hfsd::kTerrain;
    (in ? (t ? s.terrain_in : s.paved_in) : (t ? s.terrain_out : s.paved_out))++;
  }
  return s;
}

const Patch kLawn{4.0F, 12.0F, 2.0F, 9.0F};

// A smooth floor stays paved whatever the scale of its intensity (KITTI 0-1, Ouster 0-65535).
TEST(Surface, SmoothFloorStaysPavedAtAnyIntensityScale) {
  for (const float scale : {0.2F, 1.0F, 3000.0F}) {
    Floor f;
    f.intensity = scale;
    const std::vector<float> pts = f.scan();
    FreeSpaceDetector det;
    const Result& res = det.detect(floorView(pts), sensorToBase());
    ASSERT_TRUE(hfsd_test::countsMatchLabels(res, pts.size() / 4));
    EXPECT_GT(res.n_ground, pts.size() / 4 * 9 / 10) << "scale " << scale;
    EXPECT_EQ(res.n_terrain, 0U) << "intensity scale " << scale;
    EXPECT_NEAR(res.reference_intensity, scale, 1e-3F * scale);
  }
}

// A rough patch (grass: +-4 cm) in a smooth floor of the same intensity becomes terrain by its
// roughness alone; the floor around it stays paved.
TEST(Surface, RoughPatchBecomesTerrain) {
  const std::vector<float> pts = lawn().scan();
  FreeSpaceDetector det;
  const Result& res = det.detect(floorView(pts), sensorToBase());
  ASSERT_TRUE(hfsd_test::countsMatchLabels(res, pts.size() / 4));
  const Split s = split(res, pts, kLawn);
  std::printf("[ INFO     ] rough patch: %.1f %% of its ground terrain, %.2f %% of the floor around it\n",
              100 * s.terrainShareIn(), 100 * s.terrainShareOut());
  ASSERT_GT(s.paved_in + s.terrain_in, 500U) << "the patch is seen";
  EXPECT_GE(s.terrainShareIn(), 0.85);
  EXPECT_LE(s.terrainShareOut(), 0.03);

  // The same patch with the surface class off: all ground paved, the same ground.
  Params p;
  p.terrain_class = false;
  FreeSpaceDetector off(p);
  const Result& r2 = off.detect(floorView(pts), sensorToBase());
  EXPECT_EQ(r2.n_terrain, 0U);
  // This lawn is all ground to the column walk already: the same ground, only split.
  EXPECT_EQ(r2.n_ground, res.n_ground);
}

// Bumpy grass: the column walk calls some of its points obstacles; the surface class keeps
// those that are low, rough and gently sloped as terrain (ground). Measured: 83.4 % of the
// lawn ground with it, 82.0 % without. A wall rising from the lawn gains no ground point.
TEST(Surface, BumpyGrassStaysGroundAWallDoesNot) {
  Floor f = lawn();
  f.amplitude = 0.02F;  // +-2 cm of noise on bumps of +-0.2 m, 3 m apart (slopes up to 23 degrees)
  f.bumps = 0.2F;
  f.wavelength = 3.0F;
  f.wall_x = 10.0F;
  const std::vector<float> pts = f.scan();
  FreeSpaceDetector with;
  Params p;
  p.terrain_class = false;
  FreeSpaceDetector without(p);
  const Result& a = with.detect(floorView(pts), sensorToBase());
  const Result& b = without.detect(floorView(pts), sensorToBase());
  ASSERT_TRUE(hfsd_test::countsMatchLabels(a, pts.size() / 4));
  std::size_t lawn_pts = 0, ground_a = 0, ground_b = 0, wall = 0, wall_ground = 0, wall_ground_b = 0;
  for (std::size_t i = 0; i < pts.size() / 4; ++i) {
    const float x = pts[i * 4], y = pts[i * 4 + 1], z = pts[i * 4 + 2] + kHeight;
    if (x >= f.wall_x - 1e-3F) {
      if (z > 0.03F) {  // the wall from 3 cm up
        ++wall;
        wall_ground += hfsd::isGround(a.point_labels[i]);
        wall_ground_b += hfsd::isGround(b.point_labels[i]);
      }
      continue;
    }
    if (!kLawn.contains(x, y) || x > f.wall_x - 0.5F) continue;
    ++lawn_pts;
    ground_a += hfsd::isGround(a.point_labels[i]);
    ground_b += hfsd::isGround(b.point_labels[i]);
    // what the walk calls ground stays ground
    if (hfsd::isGround(b.point_labels[i])) EXPECT_TRUE(hfsd::isGround(a.point_labels[i])) << i;
  }
  std::printf(
      "[ INFO     ] bumpy lawn: %.1f %% ground with the surface class, %.1f %% without; wall %zu points, "
      "%zu ground (%zu without)\n",
      100.0 * ground_a / lawn_pts, 100.0 * ground_b / lawn_pts, wall, wall_ground, wall_ground_b);
  ASSERT_GT(lawn_pts, 500U);
  ASSERT_GT(wall, 500U);
  EXPECT_GT(ground_a, ground_b + lawn_pts / 200) << "at least 0.5 % more of the lawn kept as ground";
  EXPECT_EQ(wall_ground, wall_ground_b) << "the surface class makes no wall point ground";
}

// The floor with a patch only slightly rough (+-1.2 cm) but twice as bright as the ground
// under the vehicle.
Floor brightSlightlyRoughPatch() {
  Floor f;
  f.rough = kLawn;
  f.amplitude = 0.012F;
  f.intensity = 0.15F;
  f.patch_intensity = 0.40F;
  return f;
}

// Intensity: a patch only slightly rough (+-1.2 cm, paved-like alone) but twice as bright as the
// ground under the vehicle is terrain; without the intensity field it is not (roughness alone).
TEST(Surface, BrightSlightlyRoughPatchNeedsTheIntensity) {
  const std::vector<float> pts = brightSlightlyRoughPatch().scan();
  FreeSpaceDetector det;
  const Result& with = det.detect(floorView(pts), sensorToBase());
  const Split a = split(with, pts, kLawn);
  // x y z only (no intensity field): the same points, 4 floats a point, intensity not declared.
  hfsd::CloudView xyz = floorView(pts);
  xyz.intensity.present = false;
  FreeSpaceDetector det2;
  const Result& without = det2.detect(xyz, sensorToBase());
  const Split b = split(without, pts, kLawn);
  std::printf("[ INFO     ] bright patch: terrain %.1f %% with intensity, %.1f %% without\n", 100 * a.terrainShareIn(),
              100 * b.terrainShareIn());
  EXPECT_GE(a.terrainShareIn(), 0.85);
  EXPECT_LE(a.terrainShareOut(), 0.03);
  EXPECT_LE(b.terrainShareIn(), 0.30);
  EXPECT_EQ(without.reference_intensity, 0.0F);
  // terrain_intensity_power 0: the intensity is not used either.
  Params p;
  p.terrain_intensity_power = 0;
  FreeSpaceDetector det3(p);
  EXPECT_LE(split(det3.detect(floorView(pts), sensorToBase()), pts, kLawn).terrainShareIn(), 0.30);
}

// The x y z intensity floats of `pts` repacked `step` bytes a point, the intensity at byte
// `at` (22: the Ouster PCD's unaligned points; 48: ouster-ros, intensity at 16).
struct Repacked {
  std::vector<std::uint8_t> bytes;
  hfsd::CloudView view;
  Repacked(const std::vector<float>& pts, std::uint32_t step, std::uint32_t at) {
    const std::size_t n = pts.size() / 4;
    bytes.assign(n * step, 0);
    for (std::size_t i = 0; i < n; ++i) {
      std::memcpy(&bytes[i * step], &pts[i * 4], 3 * sizeof(float));
      std::memcpy(&bytes[i * step + at], &pts[i * 4 + 3], sizeof(float));
    }
    view.data = bytes.data();
    view.data_size = bytes.size();
    view.width = kCols;
    view.height = kRows;
    view.point_step = step;
    view.row_step = step * kCols;
    view.x = {0, hfsd::FieldType::Float32, true};
    view.y = {4, hfsd::FieldType::Float32, true};
    view.z = {8, hfsd::FieldType::Float32, true};
    view.intensity = {at, hfsd::FieldType::Float32, true};
  }
};

// An organized cloud's intensities are taken into the image's plane with its x, y, z, whatever
// the point layout (aligned or not): the plane holds each point's intensity, and the bright
// patch's split is the same point for point.
TEST(Surface, OrganizedIntensityPlaneIsTheSameForAnyLayout) {
  const std::vector<float> pts = brightSlightlyRoughPatch().scan();
  FreeSpaceDetector det;
  const Result& packed = det.detect(floorView(pts), sensorToBase());
  ASSERT_GE(split(packed, pts, kLawn).terrainShareIn(), 0.85);  // the intensity decides here
  const std::vector<std::uint8_t> reference = packed.point_labels;
  for (const std::uint32_t step : {22U, 48U}) {
    SCOPED_TRACE("point_step " + std::to_string(step));
    const Repacked cloud(pts, step, step == 48U ? 16U : 12U);
    FreeSpaceDetector other;
    const Result& res = other.detect(cloud.view, sensorToBase());
    ASSERT_EQ(res.image.intensity.rows, kRows);
    ASSERT_EQ(res.image.intensity.cols, kCols);
    std::size_t wrong = 0;
    for (int r = 0; r < kRows; ++r) {
      for (int c = 0; c < kCols; ++c) {
        wrong += res.image.intensity.at<float>(r, c) != pts[(static_cast<std::size_t>(r) * kCols + c) * 4 + 3] ? 1 : 0;
      }
    }
    EXPECT_EQ(wrong, 0U) << "pixels whose intensity is not their point's";
    EXPECT_EQ(res.point_labels, reference);
  }
}

// A step up to a smooth sidewalk (0.12 m, a curb) leaves both surfaces paved: the curb's edge
// is not texture.
TEST(Surface, StepToASidewalkStaysPaved) {
  Floor f;
  f.step_x = 6.0F;
  f.step = 0.12F;
  const std::vector<float> pts = f.scan();
  FreeSpaceDetector det;
  const Result& res = det.detect(floorView(pts), sensorToBase());
  std::size_t beyond = 0;
  for (std::size_t i = 0; i < res.point_labels.size(); ++i)
    beyond += hfsd::isGround(res.point_labels[i]) && pts[i * 4] > 6.5F;
  ASSERT_GT(beyond, 1000U) << "the sidewalk is ground";
  EXPECT_LE(static_cast<double>(res.n_terrain), 0.01 * static_cast<double>(res.n_ground));
}

// The grid's three choices for terrain cells: not_free (occupied), cost, free.
TEST(Surface, GridMarksTerrainAsChosen) {
  const std::vector<float> pts = lawn().scan();
  FreeSpaceDetector det;
  const Result& res = det.detect(floorView(pts), sensorToBase());
  ASSERT_GT(res.n_terrain, 500U);
  const Eigen::Isometry3f T = sensorToBase();
  const auto cellsIn = [](const hfsd::FreeSpaceGrid& g, const Patch& p, std::int8_t value) {
    std::size_t n = 0, all = 0;
    for (float x = p.x0 + 0.5F; x < p.x1 - 0.5F; x += 0.1F) {
      for (float y = p.y0 + 0.5F; y < p.y1 - 0.5F; y += 0.1F) {
        ++all;
        n += g.at(x, y) == value;
      }
    }
    return static_cast<double>(n) / static_cast<double>(all);
  };
  const Patch paved{4.0F, 12.0F, -9.0F, -2.0F};  // the mirror of the lawn: smooth floor
  hfsd::GridParams gp;
  for (const auto& [mode, value] : {std::pair{hfsd::GridParams::Terrain::NotFree, std::int8_t{hfsd::kCellOccupied}},
                                    std::pair{hfsd::GridParams::Terrain::Cost, std::int8_t{37}},
                                    std::pair{hfsd::GridParams::Terrain::Free, std::int8_t{hfsd::kCellFree}}}) {
    gp.terrain = mode;
    gp.terrain_cost = 37;
    hfsd::OccupancyGridBuilder b(gp);
    const hfsd::FreeSpaceGrid& g = b.build(res, T, Eigen::Vector2f::Zero());
    SCOPED_TRACE(hfsd::toString(mode));
    EXPECT_GE(cellsIn(g, kLawn, value), 0.80) << "the lawn's cells";
    EXPECT_GE(cellsIn(g, paved, hfsd::kCellFree), 0.80) << "the paved floor's cells stay free";
  }
  EXPECT_EQ(hfsd::parseGridTerrain("cost"), hfsd::GridParams::Terrain::Cost);
  EXPECT_THROW(hfsd::parseGridTerrain("lawn"), hfsd::InvalidInput);
  gp.terrain_cost = 100;
  EXPECT_THROW(hfsd::OccupancyGridBuilder{gp}, hfsd::InvalidInput);
}

// method paper keeps the paper: no surface class.
TEST(Surface, PaperMethodHasNoTerrain) {
  const std::vector<float> pts = lawn().scan();
  Params p;
  p.method = hfsd::Method::Paper;
  FreeSpaceDetector det(p);
  const Result& res = det.detect(floorView(pts), sensorToBase());
  EXPECT_EQ(res.n_terrain, 0U);
  for (const std::uint8_t l : res.point_labels) ASSERT_NE(l, hfsd::kTerrain);
}

}  // namespace
