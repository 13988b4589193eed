// Drop-offs in the free-space grid (GridParams::drop_height): a loading dock edge, a pit and
// stairs going down are never free space, their edges are occupied, a ramp down stays free,
// and the road of real scans keeps its free cells.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "io/kitti.hpp"
#include "io/pcd.hpp"
#include "sim/simulator.hpp"
#include "test_inputs.hpp"

namespace {

namespace sim = hfsd::sim;
using hfsd::FreeSpaceGrid;
using hfsd::GridParams;
using hfsd::Result;

constexpr float kMount = 1.8F;  // SimOptions' default sensor height above z = 0
constexpr float kHalf = 19.5F;  // judged part of the 40 m grid
constexpr float kDrop = 0.15F;  // GridParams::drop_height's default

struct DropRun {
  sim::Scene scene;
  sim::SimCloud cloud;
  sim::PackedCloud packed;
  hfsd::FreeSpaceDetector detector;
  hfsd::OccupancyGridBuilder grid;

  DropRun(const std::string& scene_name, std::uint32_t seed, const std::string& sensor,
          const GridParams& gp = GridParams())
      : scene(sim::makeScene(scene_name, seed)),
        cloud(sim::simulate(scene, sim::sensorSpec(sensor), sim::SimOptions())),
        packed(sim::pack(cloud, cloud.organized() ? sim::PointLayout::OusterRos48 : sim::PointLayout::Kitti16)),
        grid(gp) {
    hfsd::Params p;
    p.sensor = cloud.model;
    detector.setParams(p);
    detector.detect(packed.view(), cloud.sensor_to_base);
    grid.build(detector.result(), cloud.sensor_to_base, Eigen::Vector2f::Zero());  // base_link = world
  }
  const FreeSpaceGrid& g() const { return grid.grid(); }
};

const Eigen::Vector3f kSensor(0.0F, 0.0F, kMount);

/// True when the straight line from the sensor to `p` reaches it (nothing within 3 cm before).
bool visible(const sim::Scene& scene, const Eigen::Vector3f& p, sim::Hit* blocker = nullptr) {
  const Eigen::Vector3f d = p - kSensor;
  const float dist = d.norm();
  sim::Hit hit;
  if (!scene.raycast(kSensor, d / dist, dist + 1.0F, hit)) return true;
  if (blocker) *blocker = hit;
  return hit.t >= dist - 0.03F;
}

/// Whether a grid cell whose centre lies within `radius` of (x, y) is occupied.
bool occupiedNear(const FreeSpaceGrid& g, float x, float y, float radius) {
  const float r = g.resolution;
  for (float dy = -radius; dy <= radius + 1e-4F; dy += r * 0.5F) {
    for (float dx = -radius; dx <= radius + 1e-4F; dx += r * 0.5F) {
      int ix = 0, iy = 0;
      if (!g.cellOf(x + dx, y + dy, ix, iy)) continue;
      const float cx = g.origin.x() + (static_cast<float>(ix) + 0.5F) * r;
      const float cy = g.origin.y() + (static_cast<float>(iy) + 0.5F) * r;
      if (std::hypot(cx - x, cy - y) > radius) continue;
      if (g.data[static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.width) + static_cast<std::size_t>(ix)] ==
          hfsd::kCellOccupied)
        return true;
    }
  }
  return false;
}

/// The true edge points the sensor sees the drop of: inside the judged square, within the
/// sensor's field of view (an HDL-64 1.8 m up sees no floor nearer than 3.9 m), in view (the
/// beam reaches the upper side 2 cm before the edge), and crossed from the upper side (the
/// sensor stands on the upper side of the border's line; a pit's far rim is a step up).
std::vector<sim::Scene::DropPoint> seenEdges(const sim::Scene& scene, const hfsd::SensorModel& model,
                                             bool (*keep)(const sim::Scene::DropPoint&)) {
  std::vector<sim::Scene::DropPoint> out;
  for (const sim::Scene::DropPoint& e : scene.dropEdges(kDrop)) {
    if (std::abs(e.point.x()) > kHalf || std::abs(e.point.y()) > kHalf || !keep(e)) continue;
    const float elevation =
        std::atan2(e.point.z() - kMount, e.point.head<2>().norm()) * 180.0F / static_cast<float>(M_PI);
    if (elevation < model.fov_down_deg + 0.5F) continue;
    const Eigen::Vector2f to = e.point.head<2>();  // from the sensor (the origin) to the edge
    if (to.dot(e.down) <= 0.0F) continue;
    Eigen::Vector3f upper = e.point;
    upper.head<2>() -= 0.02F * e.down;
    upper.z() += 0.005F;
    if (visible(scene, upper)) out.push_back(e);
  }
  return out;
}

/// Whether (x, y) lies in the footprint of one of the scene's boxes, grown by `margin`.
bool insideBox(const sim::Scene& scene, float x, float y, float margin = 0.0F) {
  for (const sim::Box& b : scene.boxes()) {
    const float yaw = b.yaw_deg * static_cast<float>(M_PI) / 180.0F;
    const float dx = x - b.centre.x(), dy = y - b.centre.y();
    const float u = std::cos(yaw) * dx + std::sin(yaw) * dy, v = -std::sin(yaw) * dx + std::cos(yaw) * dy;
    if (std::abs(u) <= 0.5F * b.size.x() + margin && std::abs(v) <= 0.5F * b.size.y() + margin) return true;
  }
  return false;
}

/// Cells over a drop: on the lower side (ground more than kDrop below the upper level
/// `upper_z`), and all of the cell hidden by the ground itself (each corner's floor point is
/// hidden from the sensor by a ground surface or a step face, not by an object), with a
/// margin of 6 cm around the cell: a cell touching the edge may hold a return on the rim
/// (which frees its own cell). Nor within 0.2 m of a wall: the detector may take the foot of
/// a wall rising from the lower level, a few cm below the upper one, for ground, and the
/// grid frees the beam spacing before it. Nor below the sensor's field of view at the upper
/// level (an HDL-64 1.8 m up sees no floor nearer than 3.9 m: the grid frees each column from
/// the sensor to its first ground return, and a drop nearer than that is seen by no sensor).
bool overDrop(const sim::Scene& scene, const hfsd::SensorModel& model, float cx, float cy, float res, float upper_z) {
  const float h = 0.5F * res + 0.06F;
  for (const float sx : {-h, h}) {
    for (const float sy : {-h, h}) {
      const float x = cx + sx, y = cy + sy;
      if (insideBox(scene, x, y, 0.2F)) return false;
      const float elevation = std::atan2(upper_z - kMount, std::hypot(x, y)) * 180.0F / static_cast<float>(M_PI);
      if (elevation < model.fov_down_deg + 0.5F) return false;
      const float z = scene.groundHeight(x, y);
      if (!(z < upper_z - kDrop)) return false;
      sim::Hit hit;
      if (visible(scene, Eigen::Vector3f(x, y, z + 0.01F), &hit)) return false;
      if (!(hit.ground || hit.label == sim::kOtherStructure)) return false;
    }
  }
  return true;
}

struct Figures {
  std::size_t edge_points = 0, edge_occupied = 0;
  std::size_t drop_cells = 0, drop_free = 0;
};

/// Edge points of `keep` occupied within 0.2 m, and the free cells over the drop within
/// the rectangle [x0, x1] x [y0, y1] (the lower level's part next to the edges).
Figures judge(const DropRun& run, bool (*keep)(const sim::Scene::DropPoint&), float x0, float x1, float y0, float y1,
              float upper_z) {
  Figures f;
  for (const sim::Scene::DropPoint& e : seenEdges(run.scene, run.cloud.model, keep)) {
    ++f.edge_points;
    f.edge_occupied += occupiedNear(run.g(), e.point.x(), e.point.y(), 0.2F);
  }
  const FreeSpaceGrid& g = run.g();
  for (int iy = 0; iy < g.height; ++iy) {
    const float cy = g.origin.y() + (static_cast<float>(iy) + 0.5F) * g.resolution;
    if (cy < y0 || cy > y1) continue;
    for (int ix = 0; ix < g.width; ++ix) {
      const float cx = g.origin.x() + (static_cast<float>(ix) + 0.5F) * g.resolution;
      if (cx < x0 || cx > x1 || !overDrop(run.scene, run.cloud.model, cx, cy, g.resolution, upper_z)) continue;
      ++f.drop_cells;
      f.drop_free +=
          g.data[static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.width) + static_cast<std::size_t>(ix)] ==
          hfsd::kCellFree;
    }
  }
  return f;
}

/// True when the horizontal line from the sensor to (x, y) crosses no box's footprint: the
/// floor there is not seen over an object (the grid leaves that unknown by design).
bool clearOfBoxes(const sim::Scene& scene, float x, float y) {
  const Eigen::Vector2f to(x, y);
  const float n = std::ceil(to.norm() / 0.05F);
  for (float i = 1.0F; i < n; i += 1.0F) {
    const Eigen::Vector2f p = to * (i / n);
    if (insideBox(scene, p.x(), p.y())) return false;
  }
  return true;
}

double share(std::size_t n, std::size_t of) { return of ? static_cast<double>(n) / static_cast<double>(of) : 1.0; }

const char* const kSensors[] = {"os0-128", "hdl64"};

// ---------------------------------------------------------------- the dock

// The dock's front edge (4-8 m ahead) and its side edge (y = -3 to -5 m), both 1.2 m down to
// the yard: seen edge points occupied within 0.2 m along >= 95 % of them, no free cell over
// the yard the edge hides; the 10 % ramp down: >= 95 % of its seen cells free.
TEST(DropsDock, EdgeOccupiedNothingFreeOverTheDropRampFree) {
  for (const char* sensor : kSensors) {
    for (std::uint32_t seed : {1U, 2U, 3U}) {
      SCOPED_TRACE(std::string(sensor) + " seed " + std::to_string(seed));
      const DropRun run("dock", seed, sensor);
      const Figures f = judge(
          run, [](const sim::Scene::DropPoint& e) { return e.depth > 1.0F && e.point.z() > -0.01F; }, -kHalf, kHalf,
          -kHalf, kHalf, 0.0F);
      // The ramp: its patch, 0.3 m in from its borders; a cell counts when its centre's
      // floor is in view and not seen over the ramp's side wall.
      const sim::GroundPatch* ramp = nullptr;
      for (const sim::GroundPatch& p : run.scene.patches()) {
        if (p.slope < 0.0F) ramp = &p;
      }
      ASSERT_NE(ramp, nullptr);
      std::size_t ramp_cells = 0, ramp_free = 0;
      const FreeSpaceGrid& g = run.g();
      for (float y = ramp->y0 + 0.35F; y < ramp->y1 - 0.3F; y += g.resolution) {
        for (float x = ramp->x0 + 0.35F; x < std::min(ramp->x1 - 0.3F, kHalf); x += g.resolution) {
          if (!visible(run.scene, Eigen::Vector3f(x, y, ramp->heightAt(x) + 0.01F)) || !clearOfBoxes(run.scene, x, y))
            continue;
          ++ramp_cells;
          ramp_free += g.at(x, y) == hfsd::kCellFree;
        }
      }
      std::printf(
          "[ INFO     ] dock %s seed %u: edge %zu of %zu seen points occupied (%.1f %%), %zu of %zu cells "
          "over the drop free, ramp %zu of %zu seen cells free (%.1f %%), %zu drop edges listed\n",
          sensor, seed, f.edge_occupied, f.edge_points, 100 * share(f.edge_occupied, f.edge_points), f.drop_free,
          f.drop_cells, ramp_free, ramp_cells, 100 * share(ramp_free, ramp_cells), run.grid.dropEdges().size());
      EXPECT_GE(f.edge_points, 200U) << "hardly an edge in view: the checks below would pass on nothing";
      EXPECT_GE(f.drop_cells, 200U);
      EXPECT_GE(ramp_cells, 500U);
      EXPECT_GE(share(f.edge_occupied, f.edge_points), 0.95);
      EXPECT_EQ(f.drop_free, 0U);
      EXPECT_GE(share(ramp_free, ramp_cells), 0.95);
    }
  }
}

// The grid of earlier releases (drop_height 0) frees the air beyond the edge: the checks above
// see the difference.
TEST(DropsDock, WithoutDropHeightTheAirIsFree) {
  GridParams gp;
  gp.drop_height = 0.0F;
  const DropRun run("dock", 1, "os0-128", gp);
  const Figures f = judge(
      run, [](const sim::Scene::DropPoint& e) { return e.depth > 1.0F && e.point.z() > -0.01F; }, -kHalf, kHalf, -kHalf,
      kHalf, 0.0F);
  std::printf("[ INFO     ] dock os0-128 seed 1, drop_height 0: %zu of %zu cells over the drop free\n", f.drop_free,
              f.drop_cells);
  EXPECT_GT(f.drop_free, f.drop_cells / 2);
  EXPECT_TRUE(run.grid.dropEdges().empty());
}

// The yard seen beyond the dock's edge, 1.2 m below, is ground: far below the dock's ground
// but a level surface facing up, not a reflection (those stay invalid: test_local). Measured:
// 93.8-95.2 % (OS0-128) and 96.3-97.8 % (HDL-64) of its points ground; the rest is the first
// ring beyond the edge, whose stencils reach over it. Before the lower-level test, 7,835 of
// 24,278 yard points (OS0-128, seed 1) were invalid.
TEST(DropsDock, LowerLevelBeyondTheEdgeIsGround) {
  for (const char* sensor : {"os0-128", "hdl64"}) {
    for (std::uint32_t seed = 1; seed <= 3; ++seed) {
      SCOPED_TRACE(std::string(sensor) + " seed " + std::to_string(seed));
      const DropRun run("dock", seed, sensor);
      const Result& res = run.detector.result();
      std::size_t lower = 0, ground = 0, invalid = 0;
      for (std::size_t i = 0; i < run.cloud.points.size(); ++i) {
        const sim::SimPoint& p = run.cloud.points[i];
        if (p.range_mm == 0 || !sim::isGroundLabel(p.label)) continue;
        const Eigen::Vector3f w = run.cloud.sensor_to_base * Eigen::Vector3f(p.x, p.y, p.z);
        if (w.z() > -0.6F) continue;  // the dock, the leveller's upper half
        ++lower;
        ground += hfsd::isGround(res.point_labels[i]);
        invalid += res.point_labels[i] == hfsd::kInvalid;
      }
      std::printf("[ INFO     ] dock %s seed %u: %zu of %zu points of the yard below ground (%.1f %%), %zu invalid\n",
                  sensor, seed, ground, lower, 100.0 * share(ground, lower), invalid);
      ASSERT_GT(lower, 10000U);
      EXPECT_GE(share(ground, lower), 0.90);
      EXPECT_LE(share(invalid, lower), 0.06);
    }
  }
}

// ---------------------------------------------------------------- the pit and the stairs

bool pitEdge(const sim::Scene::DropPoint& e) { return e.point.x() > 0.0F && std::abs(e.depth - 0.5F) < 0.01F; }
bool topStep(const sim::Scene::DropPoint& e) {
  return e.point.x() < 0.0F && std::abs(e.point.z()) < 0.01F && std::abs(e.down.x() + 1.0F) < 1e-3F;
}

// The pit 4-8 m ahead (0.5 m deep) and the stairwell 3-5 m behind in the hall: the pit's near
// rim and the top step's edge occupied within 0.2 m along >= 95 % of their seen length; no
// free cell over the pit or the steps where the rim hides them.
TEST(DropsHallPit, PitRimAndTopStepOccupiedNothingFreeOverTheDrop) {
  for (const char* sensor : kSensors) {
    for (std::uint32_t seed : {1U, 2U, 3U}) {
      SCOPED_TRACE(std::string(sensor) + " seed " + std::to_string(seed));
      const DropRun run("hall_pit", seed, sensor);
      const Figures pit = judge(run, pitEdge, 0.0F, kHalf, -0.5F, 0.5F, 0.0F);
      const Figures stairs = judge(run, topStep, -kHalf, 0.0F, -0.6F, 0.6F, 0.0F);
      std::printf(
          "[ INFO     ] hall_pit %s seed %u: pit rim %zu of %zu seen points occupied (%.1f %%), %zu of %zu "
          "cells over the pit free; top step %zu of %zu occupied (%.1f %%), %zu of %zu cells over the "
          "steps free\n",
          sensor, seed, pit.edge_occupied, pit.edge_points, 100 * share(pit.edge_occupied, pit.edge_points),
          pit.drop_free, pit.drop_cells, stairs.edge_occupied, stairs.edge_points,
          100 * share(stairs.edge_occupied, stairs.edge_points), stairs.drop_free, stairs.drop_cells);
      EXPECT_GE(pit.edge_points, 15U);
      EXPECT_GE(stairs.edge_points, 15U);
      EXPECT_GE(pit.drop_cells, 5U);
      EXPECT_GE(stairs.drop_cells, 5U);
      EXPECT_GE(share(pit.edge_occupied, pit.edge_points), 0.95);
      EXPECT_GE(share(stairs.edge_occupied, stairs.edge_points), 0.95);
      EXPECT_EQ(pit.drop_free, 0U);
      EXPECT_EQ(stairs.drop_free, 0U);
    }
  }
}

// ---------------------------------------------------------------- the trail's ditch

bool ditchEdge(const sim::Scene::DropPoint& e) {
  return e.point.x() > -8.0F && e.point.x() < 10.0F && std::abs(e.point.y() + 1.5F) < 0.1F;
}

// Off-road: the ditch beside the trail's track (0.4 m deep, 1 m wide, rough grass; deeper than
// drop_height 0.15 m): the track's edge over it is a drop, occupied within 0.2 m along >= 90 %
// of its seen points, and no cell over the part of the ditch the edge hides is free.
TEST(DropsTrail, DitchEdgeOccupiedNothingFreeOverTheDitch) {
  for (const char* sensor : kSensors) {
    for (std::uint32_t seed : {1U, 2U}) {
      SCOPED_TRACE(std::string(sensor) + " seed " + std::to_string(seed));
      const DropRun run("trail", seed, sensor);
      const Figures ditch = judge(run, ditchEdge, -8.0F, 10.0F, -2.5F, -1.5F, 0.0F);
      std::printf(
          "[ INFO     ] trail %s seed %u: ditch edge %zu of %zu seen points occupied (%.1f %%), %zu of %zu cells "
          "over the ditch free\n",
          sensor, seed, ditch.edge_occupied, ditch.edge_points, 100 * share(ditch.edge_occupied, ditch.edge_points),
          ditch.drop_free, ditch.drop_cells);
      EXPECT_GE(ditch.edge_points, 15U);
      EXPECT_GE(ditch.drop_cells, 5U);
      EXPECT_GE(share(ditch.edge_occupied, ditch.edge_points), 0.90);
      EXPECT_EQ(ditch.drop_free, 0U);
    }
  }
}

// ---------------------------------------------------------------- no drop, no change

/// Cells whose value differs between two grids of the same geometry, by kind of change.
struct GridDiff {
  std::size_t free_lost = 0, occupied_gained = 0, other = 0;
};
GridDiff diff(const FreeSpaceGrid& before, const FreeSpaceGrid& after, bool (*judged)(float x, float y)) {
  GridDiff d;
  for (std::size_t i = 0; i < before.data.size(); ++i) {
    const float x = before.origin.x() + (static_cast<float>(i % before.width) + 0.5F) * before.resolution;
    const float y = before.origin.y() + (static_cast<float>(i / before.width) + 0.5F) * before.resolution;
    if (!judged(x, y)) continue;
    if (before.data[i] == after.data[i]) continue;
    if (before.data[i] == hfsd::kCellFree) ++d.free_lost;
    if (after.data[i] == hfsd::kCellOccupied) ++d.occupied_gained;
    if (before.data[i] != hfsd::kCellFree && after.data[i] != hfsd::kCellOccupied) ++d.other;
  }
  return d;
}

// Where there is no drop: the hall's level floor (with 1 cm range noise and 2 % dropouts too)
// and, in the yard, the road up to its curbs (|y| < 6 m, x < 10 m; the 2 m sidewalks behind
// them step 0.15 m down to the floor at their far side, a curb down that may become an edge) and
// the road rising 6 % then 12 % ahead away from its sides (|y| < 5 m; beside it the ground
// drops to the floor, a true drop) lose (almost) no free cell and gain (almost) no occupied one.
TEST(DropsNone, LevelFloorSlopesAndCurbsUpKeepTheirFreeCells) {
  for (const char* scene_name : {"hall", "yard"}) {
    for (const char* sensor : kSensors) {
      for (const bool noisy : {false, true}) {
        SCOPED_TRACE(std::string(scene_name) + " " + sensor + (noisy ? " noisy" : ""));
        const sim::Scene scene = sim::makeScene(scene_name, 1);
        sim::SimOptions opt;
        if (noisy) {
          opt.range_noise_sigma = 0.01F;
          opt.dropout_prob = 0.02F;
        }
        const sim::SimCloud cloud = sim::simulate(scene, sim::sensorSpec(sensor), opt);
        const sim::PackedCloud packed =
            sim::pack(cloud, cloud.organized() ? sim::PointLayout::OusterRos48 : sim::PointLayout::Kitti16);
        hfsd::Params p;
        p.sensor = cloud.model;
        hfsd::FreeSpaceDetector det(p);
        const Result& res = det.detect(packed.view(), cloud.sensor_to_base);
        GridParams off;
        off.drop_height = 0.0F;
        hfsd::OccupancyGridBuilder before(off), after;
        before.build(res, cloud.sensor_to_base, Eigen::Vector2f::Zero());
        after.build(res, cloud.sensor_to_base, Eigen::Vector2f::Zero());
        std::size_t free_before = 0;
        const FreeSpaceGrid& gb = before.grid();
        for (std::size_t i = 0; i < gb.data.size(); ++i) {
          const float x = gb.origin.x() + (static_cast<float>(i % gb.width) + 0.5F) * gb.resolution;
          const float y = gb.origin.y() + (static_cast<float>(i / gb.width) + 0.5F) * gb.resolution;
          const bool in = std::string(scene_name) != "yard" || (x < 10.0F ? std::abs(y) < 6.0F : std::abs(y) < 5.0F);
          free_before += in && gb.data[i] == hfsd::kCellFree;
        }
        const bool yard = std::string(scene_name) == "yard";
        const GridDiff d =
            yard ? diff(before.grid(), after.grid(),
                        [](float x, float y) { return x < 10.0F ? std::abs(y) < 6.0F : std::abs(y) < 5.0F; })
                 : diff(before.grid(), after.grid(), [](float, float) { return true; });
        std::printf(
            "[ INFO     ] %s %s%s: %zu free cells, %zu of them no longer free (%.3f %%), %zu became occupied, "
            "%zu drop edges\n",
            scene_name, sensor, noisy ? " noisy" : "", free_before, d.free_lost, 100 * share(d.free_lost, free_before),
            d.occupied_gained, after.dropEdges().size());
        EXPECT_EQ(d.other, 0U) << "unknown or occupied cells became free";
        EXPECT_LE(share(d.free_lost, free_before), 0.005);
        EXPECT_LE(d.occupied_gained, free_before / 1000);
      }
    }
  }
}

// ---------------------------------------------------------------- parameters, bad input

TEST(DropsParams, DropHeightIsChecked) {
  GridParams p;
  EXPECT_FLOAT_EQ(p.drop_height, 0.15F);
  EXPECT_EQ(hfsd::checkGridParams(p), "");
  p.drop_height = 0.0F;
  EXPECT_EQ(hfsd::checkGridParams(p), "");
  for (const float bad : {-0.1F, std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    p.drop_height = bad;
    EXPECT_NE(hfsd::checkGridParams(p).find("grid_drop_height"), std::string::npos) << bad;
    hfsd::OccupancyGridBuilder b;
    EXPECT_THROW(b.setParams(p), hfsd::InvalidInput);
    EXPECT_FLOAT_EQ(b.params().drop_height, 0.15F);  // the old ones kept
  }
}

// A drop edge lists the last ground return before the drop: its pixel, its grid-frame point
// (on the dock, within a beam spacing of the edge) and the depth of the yard below it.
TEST(DropsDock, EdgesListTheLastGroundReturnBeforeTheDrop) {
  const DropRun run("dock", 1, "os0-128");
  const Result& res = run.detector.result();
  ASSERT_FALSE(run.grid.dropEdges().empty());
  std::size_t near_true_edge = 0, judged = 0;
  const std::vector<sim::Scene::DropPoint> truth = run.scene.dropEdges(kDrop);
  for (const hfsd::DropEdge& e : run.grid.dropEdges()) {
    ASSERT_GE(e.row, 0);
    ASSERT_LT(e.row, res.image.rows());
    ASSERT_GE(e.col, 0);
    ASSERT_LT(e.col, res.image.cols());
    EXPECT_EQ(res.labels.at<std::uint8_t>(e.row, e.col), hfsd::kGround);
    const Eigen::Vector3f p = run.cloud.sensor_to_base * Eigen::Vector3f(res.image.x.at<float>(e.row, e.col),
                                                                         res.image.y.at<float>(e.row, e.col),
                                                                         res.image.z.at<float>(e.row, e.col));
    EXPECT_LT((p - e.point).norm(), 1e-3F);
    EXPECT_NEAR(e.point.z(), 0.0F, 0.05F);  // on the dock
    EXPECT_GT(e.depth, kDrop);
    float best = 1e9F;
    for (const sim::Scene::DropPoint& t : truth) best = std::min(best, (t.point.head<2>() - e.point.head<2>()).norm());
    const float range = e.point.head<2>().norm();
    if (range > 15.0F) continue;  // farther, the OS0-128's beams fall over 1.5 m apart
    ++judged;
    near_true_edge += best < 0.1F + 0.1F * range;  // within a beam spacing or so
  }
  std::printf(
      "[ INFO     ] dock os0-128 seed 1: %zu of %zu listed edges within 15 m lie within 0.1 m + 10 %% of their range "
      "of the true edge\n",
      near_true_edge, judged);
  EXPECT_GE(judged, 300U);
  EXPECT_GE(static_cast<double>(near_true_edge), 0.95 * static_cast<double>(judged));
}

// Bad input never crashes: NaN points labelled ground, a grid far from the sensor, a
// non-level grid frame.
TEST(DropsRobustness, NanGroundPixelsAndFarGrids) {
  DropRun run("dock", 1, "os0-128");
  Result res = run.detector.result();
  for (int r = 0; r < res.image.rows(); r += 7) {
    for (int c = 0; c < res.image.cols(); c += 3) {
      res.image.x.at<float>(r, c) = std::numeric_limits<float>::quiet_NaN();
      res.z_target.at<float>(r, c) = std::numeric_limits<float>::quiet_NaN();
      res.labels.at<std::uint8_t>(r, c) = hfsd::kGround;
    }
  }
  hfsd::OccupancyGridBuilder b;
  EXPECT_NO_THROW(b.build(res, run.cloud.sensor_to_base, Eigen::Vector2f::Zero()));
  EXPECT_NO_THROW(b.build(res, run.cloud.sensor_to_base, Eigen::Vector2f(1e4F, -1e4F)));
  Eigen::Isometry3f tilted = run.cloud.sensor_to_base;
  tilted.rotate(Eigen::AngleAxisf(0.5F, Eigen::Vector3f::UnitX()));
  EXPECT_NO_THROW(b.build(res, tilted, Eigen::Vector2f::Zero()));
  for (const hfsd::DropEdge& e : b.dropEdges()) EXPECT_TRUE(e.point.allFinite());
}

// ---------------------------------------------------------------- real scans

/// Road cells (cells holding a point of SemanticKITTI class 40 road or 60 lane marking) of the
/// dev set, and the real Ouster scans' cells holding a point the detector calls ground (they
/// have no labels): how many the drop handling takes from free (to occupied or unknown)
/// compared with the grid without it. Budget: 0.5 % of the road cells free before.
TEST(DropsRealScans, RoadCellsStayFree) {
  const std::string root = hfsd_test::sharedData() + "/semantickitti/sequences";
  std::size_t road_free_before = 0, road_lost = 0, road_occupied = 0, road_cells = 0, scans = 0;
  GridParams off;
  off.drop_height = 0.0F;
  hfsd::OccupancyGridBuilder before(off), after;
  hfsd::FreeSpaceDetector det;  // the defaults: KITTI preset, method local
  // The Ouster recordings see their own vehicle, which blocks every column: see over it.
  GridParams off_over = off, over;
  off_over.see_over_obstacles = over.see_over_obstacles = true;
  hfsd::OccupancyGridBuilder before_over(off_over), after_over(over);
  for (const char* seq : {"00", "02", "03", "04", "06"}) {
    for (int frame = 0; frame < 6; ++frame) {
      const std::string name = hfsd_test::kittiName(frame);
      std::vector<char> bin, lab;
      if (!hfsd_test::readFile(root + "/" + seq + "/velodyne/" + name + ".bin", bin) ||
          !hfsd_test::readFile(root + "/" + seq + "/labels/" + name + ".label", lab))
        continue;
      ASSERT_EQ(lab.size() / 4, bin.size() / 16);
      const Result& res = det.detect(hfsd_test::kittiView(bin), hfsd_test::kittiSensorToBase());
      const FreeSpaceGrid& gb = before.build(res, hfsd_test::kittiSensorToBase(), Eigen::Vector2f::Zero());
      const FreeSpaceGrid& ga = after.build(res, hfsd_test::kittiSensorToBase(), Eigen::Vector2f::Zero());
      std::vector<std::uint8_t> road(gb.data.size(), 0);
      const float* pts = reinterpret_cast<const float*>(bin.data());
      for (std::size_t i = 0; i < bin.size() / 16; ++i) {
        std::uint32_t l;
        std::memcpy(&l, &lab[i * 4], 4);
        l &= 0xFFFFU;
        if (l != 40 && l != 60) continue;
        int ix = 0, iy = 0;
        if (gb.cellOf(pts[4 * i], pts[4 * i + 1], ix, iy)) road[static_cast<std::size_t>(iy) * gb.width + ix] = 1;
      }
      for (std::size_t i = 0; i < road.size(); ++i) {
        if (!road[i]) continue;
        ++road_cells;
        if (gb.data[i] != hfsd::kCellFree) continue;
        ++road_free_before;
        road_lost += ga.data[i] != hfsd::kCellFree;
        road_occupied += ga.data[i] == hfsd::kCellOccupied;
      }
      ++scans;
    }
  }
  if (scans == 0) GTEST_SKIP() << "no SemanticKITTI dev set at " << root << " (../shared/data is absent in this clone)";
  std::printf(
      "[ INFO     ] dev set, %zu scans: %zu road cells, %zu free without drop handling, %zu of them no longer "
      "free (%.3f %%; %zu occupied)\n",
      scans, road_cells, road_free_before, road_lost, 100 * share(road_lost, road_free_before), road_occupied);
  EXPECT_GE(scans, 26U);
  EXPECT_LE(share(road_lost, road_free_before), 0.005);

  // The Ouster scans: no labels, so the cells holding ground points of the detector.
  std::size_t ground_free_before = 0, ground_lost = 0, ouster = 0;
  for (const char* file :
       {"os0-128_1024_outdoor.pcd", "os2-128_1024_outdoor.pcd", "os1-32_1024.pcd", "os0-128_1024_closerange.pcd"}) {
    const std::string path = hfsd_test::sharedData() + "/ouster/" + file;
    std::vector<char> probe;
    if (!hfsd_test::readFile(path, probe)) continue;
    const hfsd::io::PackedPoints points = hfsd::io::readPcd(path);
    hfsd::FreeSpaceDetector od;  // organized: the image is the cloud's own
    const Result& res = od.detect(points.view(), hfsd_test::kittiSensorToBase());
    const FreeSpaceGrid& gb = before_over.build(res, hfsd_test::kittiSensorToBase(), Eigen::Vector2f::Zero());
    const FreeSpaceGrid& ga = after_over.build(res, hfsd_test::kittiSensorToBase(), Eigen::Vector2f::Zero());
    std::vector<std::uint8_t> ground(gb.data.size(), 0);
    for (int r = 0; r < res.image.rows(); ++r) {
      for (int c = 0; c < res.image.cols(); ++c) {
        if (res.labels.at<std::uint8_t>(r, c) != hfsd::kGround) continue;
        int ix = 0, iy = 0;
        if (gb.cellOf(res.image.x.at<float>(r, c), res.image.y.at<float>(r, c), ix, iy))
          ground[static_cast<std::size_t>(iy) * gb.width + ix] = 1;
      }
    }
    std::size_t fb = 0, fl = 0;
    for (std::size_t i = 0; i < ground.size(); ++i) {
      if (!ground[i] || gb.data[i] != hfsd::kCellFree) continue;
      ++fb;
      fl += ga.data[i] != hfsd::kCellFree;
    }
    std::printf(
        "[ INFO     ] %s: %zu cells holding ground points free without drop handling, %zu of them no longer "
        "free (%.3f %%), %zu drop edges\n",
        file, fb, fl, fb ? 100 * share(fl, fb) : 0.0, after_over.dropEdges().size());
    ground_free_before += fb;
    ground_lost += fl;
    ++ouster;
  }
  if (ouster == 0) {
    std::printf("[ INFO     ] no Ouster scans at %s/ouster: only the dev set measured\n",
                hfsd_test::sharedData().c_str());
    return;
  }
  EXPECT_LE(share(ground_lost, ground_free_before), 0.005);
}

}  // namespace
