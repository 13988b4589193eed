// Free-space occupancy grid and obstacle clusters (hfsd::OccupancyGridBuilder,
// hfsd::ObstacleClusterer) on hand-made images and on the simulated hall.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "sim/simulator.hpp"

namespace {

namespace sim = hfsd::sim;
using hfsd::FreeSpaceGrid;
using hfsd::Result;

/// Cells of `g` over a grid-frame rectangle.
struct CellCount {
  std::size_t unknown = 0, free = 0, occupied = 0;
  std::size_t all() const { return unknown + free + occupied; }
  void add(std::int8_t v) {
    unknown += v == hfsd::kCellUnknown;
    free += v == hfsd::kCellFree;
    occupied += v == hfsd::kCellOccupied;
  }
};
CellCount countCells(const FreeSpaceGrid& g, float x0, float x1, float y0, float y1) {
  CellCount n;
  for (float y = y0 + 0.5F * g.resolution; y < y1; y += g.resolution) {
    for (float x = x0 + 0.5F * g.resolution; x < x1; x += g.resolution) n.add(g.at(x, y));
  }
  return n;
}

// ------------------------------------------------------------------------ small scenes

/// A sensor 1.8 m above an empty floor with what `add` puts into the scene.
struct SmallScene {
  sim::Scene scene;
  sim::SimCloud cloud;
  sim::PackedCloud packed;
  hfsd::FreeSpaceDetector detector;

  SmallScene(const std::vector<sim::Box>& boxes, const std::string& sensor = "os0-128")
      : scene(sim::makeScene("flat")) {
    for (const sim::Box& b : boxes) scene.add(b);
    cloud = sim::simulate(scene, sim::sensorSpec(sensor), sim::SimOptions());
    packed = sim::pack(cloud, cloud.organized() ? sim::PointLayout::OusterRos48 : sim::PointLayout::Kitti16);
    hfsd::Params p;
    p.sensor = cloud.model;
    detector.setParams(p);
    detector.detect(packed.view(), cloud.sensor_to_base);
  }
  const Result& result() const { return detector.result(); }
};

sim::Box box(float x, float y, float z, float sx, float sy, float sz, std::uint32_t label = sim::kOtherObject) {
  sim::Box b;
  b.centre = Eigen::Vector3f(x, y, z);
  b.size = Eigen::Vector3f(sx, sy, sz);
  b.label = label;
  return b;
}

TEST(OccupancyGrid, ParamsAreChecked) {
  EXPECT_EQ(hfsd::checkGridParams(hfsd::GridParams()), "");
  hfsd::GridParams p;
  p.resolution = 0.0F;
  EXPECT_NE(hfsd::checkGridParams(p).find("grid_resolution"), std::string::npos);
  p = hfsd::GridParams();
  p.size = -1.0F;
  EXPECT_NE(hfsd::checkGridParams(p).find("grid_size"), std::string::npos);
  p = hfsd::GridParams();
  p.size = 1000.0F;
  p.resolution = 0.01F;  // 100000 cells a side
  EXPECT_NE(hfsd::checkGridParams(p).find("cells per side"), std::string::npos);
  p = hfsd::GridParams();
  p.min_height = 2.0F;
  p.max_height = 1.0F;
  EXPECT_NE(hfsd::checkGridParams(p).find("grid_min_height"), std::string::npos);
  hfsd::OccupancyGridBuilder b;
  EXPECT_THROW(b.setParams(p), hfsd::InvalidInput);
  EXPECT_FLOAT_EQ(b.params().max_height, hfsd::GridParams().max_height);  // kept
}

TEST(OccupancyGrid, GeometryIsCentredAndSnappedToTheResolution) {
  hfsd::GridParams p;
  p.size = 4.0F;
  FreeSpaceGrid g;
  hfsd::resetGrid(p, Eigen::Vector2f(0.04F, -0.06F), g);
  EXPECT_EQ(g.width, 40);
  EXPECT_EQ(g.height, 40);
  EXPECT_NEAR(g.origin.x(), -2.0F, 1e-5F);
  EXPECT_NEAR(g.origin.y(), -2.1F, 1e-5F);
  EXPECT_EQ(g.data.size(), 1600U);
  for (std::int8_t v : g.data) ASSERT_EQ(v, hfsd::kCellUnknown);
  int ix = -1, iy = -1;
  ASSERT_TRUE(g.cellOf(-2.0F, -2.1F, ix, iy));
  EXPECT_EQ(ix, 0);
  EXPECT_EQ(iy, 0);
  ASSERT_TRUE(g.cellOf(1.99F, 1.89F, ix, iy));
  EXPECT_EQ(ix, 39);
  EXPECT_EQ(iy, 39);
  EXPECT_FALSE(g.cellOf(2.01F, 0.0F, ix, iy));
  EXPECT_FALSE(g.cellOf(0.0F, -2.11F, ix, iy));
  p.size = 4.05F;  // not a multiple: rounded up
  hfsd::resetGrid(p, Eigen::Vector2f::Zero(), g);
  EXPECT_EQ(g.width, 41);
}

TEST(OccupancyGrid, EmptyResultIsAllUnknown) {
  hfsd::OccupancyGridBuilder b;
  const FreeSpaceGrid& g = b.build(Result(), Eigen::Isometry3f::Identity(), Eigen::Vector2f::Zero());
  EXPECT_EQ(g.width, 400);
  for (std::int8_t v : g.data) ASSERT_EQ(v, hfsd::kCellUnknown);
}

// A 1 m cube 6 m ahead, a beam 3.0-3.2 m above the floor 6 m to the right.
TEST(OccupancyGrid, FreeOccupiedUnknownAndTheHeightBand) {
  const SmallScene s(
      {box(6.0F, 0.0F, 0.5F, 1.0F, 1.0F, 1.0F), box(0.0F, -6.0F, 3.1F, 4.0F, 0.3F, 0.2F, sim::kBuilding)});
  hfsd::OccupancyGridBuilder b;
  const FreeSpaceGrid& g = b.build(s.result(), s.cloud.sensor_to_base, Eigen::Vector2f::Zero());
  EXPECT_EQ(g.at(5.55F, 0.0F), hfsd::kCellOccupied);  // the cube's front face
  EXPECT_GT(countCells(g, 5.5F, 6.5F, -0.5F, 0.5F).occupied, 5U);
  EXPECT_EQ(countCells(g, 1.0F, 5.3F, -0.3F, 0.3F).free, countCells(g, 1.0F, 5.3F, -0.3F, 0.3F).all());  // before it
  const CellCount behind = countCells(g, 7.0F, 12.0F, -0.2F, 0.2F);
  EXPECT_EQ(behind.unknown, behind.all()) << "floor behind the cube is not seen";
  const CellCount beside = countCells(g, 7.0F, 12.0F, 2.0F, 2.4F);
  EXPECT_EQ(beside.free, beside.all());
  // Under the beam (above grid_max_height 2.5 m) the floor is free; the vehicle's own cells too.
  const CellCount under = countCells(g, -1.8F, 1.8F, -6.1F, -5.9F);
  EXPECT_EQ(under.free, under.all());
  EXPECT_EQ(g.at(0.0F, 0.0F), hfsd::kCellFree);
  std::size_t occupied = 0;
  for (std::int8_t v : g.data) occupied += v == hfsd::kCellOccupied;

  // With the band up to 3.5 m, the beam occupies its cells.
  hfsd::GridParams p;
  p.max_height = 3.5F;
  b.setParams(p);
  const FreeSpaceGrid& g2 = b.build(s.result(), s.cloud.sensor_to_base, Eigen::Vector2f::Zero());
  EXPECT_GT(countCells(g2, -1.8F, 1.8F, -6.2F, -5.8F).occupied, 20U);
  std::size_t occupied2 = 0;
  for (std::int8_t v : g2.data) occupied2 += v == hfsd::kCellOccupied;
  EXPECT_GT(occupied2, occupied);
  // With the band starting above the cube, the cube occupies nothing.
  p.min_height = 1.2F;
  p.max_height = 2.5F;
  b.setParams(p);
  const FreeSpaceGrid& g3 = b.build(s.result(), s.cloud.sensor_to_base, Eigen::Vector2f::Zero());
  EXPECT_EQ(countCells(g3, 5.5F, 6.5F, -0.5F, 0.5F).occupied, 0U);
}

// A 0.3 m box 5-6 m ahead: its shadow on the floor ends 6 x 1.8 / 1.5 = 7.2 m ahead; beyond it
// the sensor sees floor over the box.
TEST(OccupancyGrid, FloorSeenOverALowObstacle) {
  const SmallScene s({box(5.5F, 0.0F, 0.15F, 1.0F, 1.0F, 0.3F)});
  hfsd::OccupancyGridBuilder strict;
  const FreeSpaceGrid& a = strict.build(s.result(), s.cloud.sensor_to_base, Eigen::Vector2f::Zero());
  EXPECT_GT(countCells(a, 5.0F, 5.2F, -0.3F, 0.3F).occupied, 0U);
  const CellCount shadow_a = countCells(a, 6.1F, 7.0F, -0.2F, 0.2F), beyond_a = countCells(a, 8.0F, 12.0F, -0.2F, 0.2F);
  EXPECT_EQ(shadow_a.unknown, shadow_a.all());
  EXPECT_EQ(beyond_a.unknown, beyond_a.all()) << "the column walk freed floor beyond its first obstacle";

  hfsd::GridParams p;
  p.see_over_obstacles = true;
  hfsd::OccupancyGridBuilder over(p);
  const FreeSpaceGrid& b = over.build(s.result(), s.cloud.sensor_to_base, Eigen::Vector2f::Zero());
  const CellCount shadow_b = countCells(b, 6.1F, 7.0F, -0.2F, 0.2F), beyond_b = countCells(b, 8.0F, 12.0F, -0.2F, 0.2F);
  EXPECT_EQ(shadow_b.unknown, shadow_b.all()) << "the shadow is never seen";
  EXPECT_EQ(beyond_b.free, beyond_b.all()) << "floor seen over the box is not free";
  EXPECT_EQ(countCells(b, 5.0F, 5.2F, -0.3F, 0.3F).occupied, countCells(a, 5.0F, 5.2F, -0.3F, 0.3F).occupied);
}

// A grid in a world-fixed frame (odom): the vehicle at (100, 50) facing +y.
TEST(OccupancyGrid, GridFrameOtherThanTheTarget) {
  const SmallScene s({box(6.0F, 0.0F, 0.5F, 1.0F, 1.0F, 1.0F)});
  Eigen::Isometry3f odom_from_base = Eigen::Isometry3f::Identity();
  odom_from_base.translate(Eigen::Vector3f(100.0F, 50.0F, 0.0F));
  odom_from_base.rotate(Eigen::AngleAxisf(static_cast<float>(M_PI / 2), Eigen::Vector3f::UnitZ()));
  hfsd::OccupancyGridBuilder b;
  const FreeSpaceGrid& g = b.build(s.result(), odom_from_base * s.cloud.sensor_to_base, Eigen::Vector2f(100.0F, 50.0F));
  EXPECT_NEAR(g.origin.x(), 80.0F, 1e-4F);
  EXPECT_NEAR(g.origin.y(), 30.0F, 1e-4F);
  // base (6, 0) is odom (100, 56); its front face (5.5 ahead) at y = 55.5.
  EXPECT_EQ(g.at(100.0F, 55.55F), hfsd::kCellOccupied);
  EXPECT_EQ(g.at(100.0F, 53.0F), hfsd::kCellFree);
  EXPECT_EQ(g.at(100.0F, 60.0F), hfsd::kCellUnknown);
  EXPECT_EQ(g.at(103.0F, 60.0F), hfsd::kCellFree);
}

TEST(OccupancyGrid, FuseOccupiedWinsOverFreeOverUnknown) {
  hfsd::GridParams p;
  p.size = 1.0F;  // 10 x 10
  FreeSpaceGrid a, b;
  hfsd::resetGrid(p, Eigen::Vector2f::Zero(), a);
  hfsd::resetGrid(p, Eigen::Vector2f::Zero(), b);
  a.data[0] = hfsd::kCellFree;
  a.data[1] = hfsd::kCellOccupied;
  a.data[2] = hfsd::kCellFree;
  b.data[0] = hfsd::kCellOccupied;
  b.data[1] = hfsd::kCellFree;
  b.data[3] = hfsd::kCellFree;
  b.data[4] = 30;  // a probability from elsewhere: free
  b.data[5] = 70;  // occupied
  hfsd::fuseGrid(b, Eigen::Isometry3f::Identity(), a);
  EXPECT_EQ(a.data[0], hfsd::kCellOccupied);
  EXPECT_EQ(a.data[1], hfsd::kCellOccupied);
  EXPECT_EQ(a.data[2], hfsd::kCellFree);
  EXPECT_EQ(a.data[3], hfsd::kCellFree);
  EXPECT_EQ(a.data[4], hfsd::kCellFree);
  EXPECT_EQ(a.data[5], hfsd::kCellOccupied);
  EXPECT_EQ(a.data[6], hfsd::kCellUnknown);
  // Moved: b's frame is 0.3 m along x of a's, so b's cell (0, 0) lands on a's cell (3, 0).
  FreeSpaceGrid c;
  hfsd::resetGrid(p, Eigen::Vector2f::Zero(), c);
  Eigen::Isometry3f b_to_c = Eigen::Isometry3f::Identity();
  b_to_c.translate(Eigen::Vector3f(0.3F, 0.0F, 0.0F));
  hfsd::fuseGrid(b, b_to_c, c);
  EXPECT_EQ(c.data[3], hfsd::kCellOccupied);
  EXPECT_EQ(c.data[4], hfsd::kCellFree);
  EXPECT_EQ(c.data[0], hfsd::kCellUnknown);
  FreeSpaceGrid bad = b;
  bad.data.resize(3);
  EXPECT_THROW(hfsd::fuseGrid(bad, Eigen::Isometry3f::Identity(), c), hfsd::InvalidInput);
}

TEST(ObstacleClusters, ParamsAreChecked) {
  EXPECT_EQ(hfsd::checkClusterParams(hfsd::ClusterParams()), "");
  hfsd::ClusterParams p;
  p.tolerance = 0.0F;
  EXPECT_NE(hfsd::checkClusterParams(p).find("cluster_tolerance"), std::string::npos);
  p = hfsd::ClusterParams();
  p.min_points = 0;
  EXPECT_NE(hfsd::checkClusterParams(p).find("cluster_min_points"), std::string::npos);
  p = hfsd::ClusterParams();
  p.max_points = 5;
  EXPECT_NE(hfsd::checkClusterParams(p).find("cluster_max_points"), std::string::npos);
  p = hfsd::ClusterParams();
  p.min_height = 1.0F;
  p.max_height = 0.5F;
  EXPECT_NE(hfsd::checkClusterParams(p).find("height band"), std::string::npos);
  hfsd::ObstacleClusterer c;
  EXPECT_THROW(c.setParams(p), hfsd::InvalidInput);
  EXPECT_EQ(c.params().max_points, hfsd::ClusterParams().max_points);
}

TEST(ObstacleClusters, BoxGeometryIdsAndMinMaxPoints) {
  // 1.5 m tall, its top only 0.3 m below the sensor: one cluster (a lower box's top, seen at
  // a grazing angle, may be a thin cluster of its own; see ClusterParams::tolerance).
  const SmallScene s({box(5.0F, 3.0F, 0.75F, 1.0F, 1.0F, 1.5F)});
  hfsd::ObstacleClusterer clusterer;
  const hfsd::ClusterResult& r = clusterer.cluster(s.result(), s.cloud.sensor_to_base);
  ASSERT_EQ(r.clusters.size(), 1U);
  const hfsd::ObstacleCluster& c = r.clusters[0];
  EXPECT_EQ(c.id, 0U);
  EXPECT_GT(c.pixels, 200U);
  EXPECT_EQ(c.points, c.pixels);  // organized: one point per pixel
  // The visible faces (front x = 4.5, side y = 2.5) lie in the box, up to its top z = 1.5.
  EXPECT_NEAR(c.min.x(), 4.5F, 0.05F);
  EXPECT_NEAR(c.min.y(), 2.5F, 0.05F);
  EXPECT_NEAR(c.max.z(), 1.5F, 0.05F);
  EXPECT_LE(c.max.x(), 5.55F);
  EXPECT_LE(c.max.y(), 3.55F);
  EXPECT_GE(c.min.z(), 0.0F);
  EXPECT_TRUE((c.centroid.array() >= c.min.array()).all() && (c.centroid.array() <= c.max.array()).all());
  // Per point and per pixel agree; every obstacle pixel is the box's.
  std::size_t members = 0;
  for (std::size_t i = 0; i < r.point_cluster.size(); ++i) {
    const std::int32_t pix = s.result().image.point_pixel[i];
    ASSERT_EQ(r.point_cluster[i], pix < 0 ? -1 : r.pixel_cluster.ptr<std::int32_t>()[pix]);
    if (r.point_cluster[i] == 0) {
      ++members;
      ASSERT_EQ(s.result().point_labels[i], hfsd::kObstacle);
    }
  }
  EXPECT_EQ(members, c.points);

  hfsd::ClusterParams p;
  p.min_points = static_cast<int>(c.pixels) + 1;
  p.max_points = p.min_points + 10;
  clusterer.setParams(p);
  const hfsd::ClusterResult& none = clusterer.cluster(s.result(), s.cloud.sensor_to_base);
  EXPECT_TRUE(none.clusters.empty());
  EXPECT_GE(none.groups, 1U);
  for (std::int32_t id : none.point_cluster) ASSERT_EQ(id, -1);
  p.min_points = 1;
  p.max_points = static_cast<int>(c.pixels) - 1;
  clusterer.setParams(p);
  EXPECT_TRUE(clusterer.cluster(s.result(), s.cloud.sensor_to_base).clusters.empty());
}

// A cube straight behind the sensor lies across the image's seam (columns w-1 and 0).
TEST(ObstacleClusters, SeamWraps) {
  const SmallScene s({box(-5.0F, 0.0F, 0.5F, 1.0F, 1.0F, 1.0F)});
  hfsd::ObstacleClusterer clusterer;
  const hfsd::ClusterResult& r = clusterer.cluster(s.result(), s.cloud.sensor_to_base);
  ASSERT_EQ(r.clusters.size(), 1U);
  bool first = false, last = false;
  const cv::Mat& pc = r.pixel_cluster;
  for (int row = 0; row < pc.rows; ++row) {
    first |= pc.at<std::int32_t>(row, 0) == 0;
    last |= pc.at<std::int32_t>(row, pc.cols - 1) == 0;
  }
  EXPECT_TRUE(first && last) << "the cube does not touch both image edges";
  EXPECT_EQ(clusterer.cluster(s.result(), s.cloud.sensor_to_base, false).clusters.size(), 2U);
}

// A projected (unorganized) cloud: a pixel keeps one of several points, all get its cluster.
TEST(ObstacleClusters, UnorganizedCloudCountsEveryPoint) {
  const SmallScene s({box(5.0F, 3.0F, 0.5F, 1.0F, 1.0F, 1.0F), box(-4.0F, -4.0F, 0.9F, 0.6F, 0.6F, 1.8F)}, "hdl64");
  ASSERT_FALSE(s.cloud.organized());
  hfsd::ObstacleClusterer clusterer;
  const hfsd::ClusterResult& r = clusterer.cluster(s.result(), s.cloud.sensor_to_base);
  ASSERT_EQ(r.clusters.size(), 2U);
  std::size_t labelled = 0, counted = 0;
  for (std::int32_t id : r.point_cluster) labelled += id >= 0;
  for (const hfsd::ObstacleCluster& c : r.clusters) {
    counted += c.points;
    EXPECT_GE(c.points, c.pixels);
  }
  EXPECT_EQ(labelled, counted);
}

// ------------------------------------------------------------------------ the simulated hall

/// A simulated object of the hall: a person (one cylinder), a pallet (its box and the load on
/// it) or the forklift (body, mast, forks).
struct Object {
  std::string kind;
  std::uint32_t label = 0;
  Eigen::Vector2f centre = Eigen::Vector2f::Zero();  ///< world x/y of the footprint centre
  float radius = 0.0F;                               ///< footprint radius around the centre
};

std::vector<Object> hallObjects(const sim::Scene& scene) {
  std::vector<Object> out;
  for (const sim::Cylinder& c : scene.cylinders()) {
    if (c.label == sim::kPerson) out.push_back({"person", c.label, c.base.head<2>(), c.radius});
  }
  Object fork{"forklift", sim::kCar, Eigen::Vector2f::Zero(), 0.0F};
  int fork_parts = 0;
  for (const sim::Box& b : scene.boxes()) {
    const float r = 0.5F * b.size.head<2>().norm();
    if (b.label == sim::kOtherObject) {
      bool load = false;  // a load stands on a pallet at the same x/y
      for (Object& o : out) {
        if (o.label == sim::kOtherObject && (o.centre - b.centre.head<2>()).norm() < 0.05F) load = true;
      }
      if (!load) out.push_back({"pallet", b.label, b.centre.head<2>(), r});
    } else if (b.label == sim::kCar) {
      if (fork_parts++ == 0) fork.centre = b.centre.head<2>();  // the body comes first
      fork.radius = std::max(fork.radius, (b.centre.head<2>() - fork.centre).norm() + r);
    }
  }
  if (fork_parts > 0) out.push_back(fork);
  return out;
}

/// Index into `objects` of the object a simulated point belongs to, -1 for none.
int objectOf(const std::vector<Object>& objects, std::uint32_t label, const Eigen::Vector3f& world) {
  int best = -1;
  float best_d = 1e9F;
  for (std::size_t k = 0; k < objects.size(); ++k) {
    if (objects[k].label != label) continue;
    const float d = (objects[k].centre - world.head<2>()).norm();
    if (d <= objects[k].radius + 0.1F && d < best_d) {
      best = static_cast<int>(k);
      best_d = d;
    }
  }
  return best;
}

/// The smallest distance between a seen point of object k and one of another object.
float nearestOther(const std::vector<std::vector<Eigen::Vector3f>>& seen, std::size_t k) {
  float best = 1e9F;
  for (std::size_t j = 0; j < seen.size(); ++j) {
    if (j == k) continue;
    for (const Eigen::Vector3f& a : seen[k]) {
      for (const Eigen::Vector3f& b : seen[j]) best = std::min(best, (a - b).norm());
    }
  }
  return best;
}

struct HallRun {
  sim::Scene scene;
  sim::SimCloud cloud;
  sim::PackedCloud packed;
  hfsd::FreeSpaceDetector detector;
  hfsd::ObstacleClusterer clusterer;
  hfsd::OccupancyGridBuilder grid;
  std::vector<Object> objects;
  std::vector<std::vector<Eigen::Vector3f>> seen;  ///< per object: its obstacle points, world
  std::vector<std::vector<int>> seen_cluster;      ///< their cluster ids

  HallRun(std::uint32_t seed, const std::string& sensor, const hfsd::ClusterParams& cluster_params = {})
      : scene(sim::makeScene("hall", seed)),
        cloud(sim::simulate(scene, sim::sensorSpec(sensor), sim::SimOptions())),
        packed(sim::pack(cloud, cloud.organized() ? sim::PointLayout::OusterRos48 : sim::PointLayout::Kitti16)) {
    hfsd::Params p;
    p.sensor = cloud.model;
    detector.setParams(p);
    const Result& res = detector.detect(packed.view(), cloud.sensor_to_base);
    clusterer.setParams(cluster_params);
    const hfsd::ClusterResult& cl = clusterer.cluster(res, cloud.sensor_to_base);
    grid.build(res, cloud.sensor_to_base, Eigen::Vector2f::Zero());  // base_link = world here
    objects = hallObjects(scene);
    seen.resize(objects.size());
    seen_cluster.resize(objects.size());
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const sim::SimPoint& q = cloud.points[i];
      if (q.range_mm == 0 || res.point_labels[i] != hfsd::kObstacle) continue;
      const Eigen::Vector3f w = cloud.sensor_to_base * Eigen::Vector3f(q.x, q.y, q.z);
      const int obj = objectOf(objects, q.label, w);
      if (obj < 0) continue;
      seen[static_cast<std::size_t>(obj)].push_back(w);
      seen_cluster[static_cast<std::size_t>(obj)].push_back(cl.point_cluster[i]);
    }
  }
};

// Objects with fewer obstacle points are not judged (hidden behind others, or a bare pallet
// 15 m away that the detector barely sees).
constexpr std::size_t kVisible = 30;
// Objects whose seen points come closer than this to another object's are not expected to
// be told apart: at 23 m the OS0-128's rows are 0.28 m apart (two pallets 0.24 m apart,
// seed 3, are one cluster).
constexpr float kMinSeparation = 0.6F;

/// Checks the hall's objects against the clusters made with `params`; returns (visible objects,
/// those also far enough from the others to be told apart). With a height band some of an
/// object's points are no cluster's by design: the split check then counts clustered points.
std::pair<std::size_t, std::size_t> checkHallClusters(const hfsd::ClusterParams& params) {
  const bool band = std::isfinite(params.max_height);
  std::size_t checked = 0, checked_separate = 0;
  for (const char* sensor : {"os0-128", "hdl64"}) {
    for (std::uint32_t seed : {1U, 2U, 3U}) {
      SCOPED_TRACE(std::string(sensor) + " seed " + std::to_string(seed));
      const HallRun run(seed, sensor, params);
      const hfsd::ClusterResult& cl = run.clusterer.result();
      if (band) {  // nothing above the band: the ceiling (8 m) and the rack tops are no clusters
        for (const hfsd::ObstacleCluster& c : cl.clusters) EXPECT_LE(c.min.z(), params.max_height + 0.3F);
      }
      // points of each cluster that belong to which object (-1: none of them)
      std::map<int, std::size_t> cluster_points;
      for (int id : cl.point_cluster) {
        if (id >= 0) ++cluster_points[id];
      }
      for (std::size_t k = 0; k < run.objects.size(); ++k) {
        std::map<int, std::size_t> by_id;
        for (int id : run.seen_cluster[k]) ++by_id[id];
        std::size_t best = 0;
        int best_id = -1;
        for (const auto& [id, n] : by_id) {
          if (id >= 0 && n > best) {
            best = n;
            best_id = id;
          }
        }
        std::size_t clustered = 0;
        for (int id : run.seen_cluster[k]) clustered += id >= 0;
        const std::size_t total = band ? clustered : run.seen[k].size();
        const std::size_t in_cluster = best_id >= 0 ? cluster_points[best_id] : 0;
        const float gap = nearestOther(run.seen, k);
        std::printf(
            "[ INFO     ] %s seed %u %-8s at (%5.1f, %4.1f): %4zu obstacle points, %4zu in cluster %d of %4zu "
            "points; nearest other object %.2f m\n",
            sensor, seed, run.objects[k].kind.c_str(), run.objects[k].centre.x(), run.objects[k].centre.y(), total,
            best, best_id, in_cluster, gap);
        if (run.seen[k].size() < kVisible) continue;
        if (band) {
          EXPECT_GE(2 * clustered, run.seen[k].size()) << run.objects[k].kind << " mostly outside the band";
        }
        ++checked;
        // Not split: one cluster holds (nearly) all of the object's obstacle points.
        EXPECT_GE(static_cast<double>(best), 0.9 * static_cast<double>(total)) << run.objects[k].kind << " split";
        if (gap < kMinSeparation) continue;
        ++checked_separate;
        // Not merged: that cluster holds (nearly) nothing else, neither rack nor another object.
        EXPECT_LE(static_cast<double>(in_cluster), 1.05 * static_cast<double>(best))
            << run.objects[k].kind << " merged with something else";
        const hfsd::ObstacleCluster& c = cl.clusters[static_cast<std::size_t>(best_id)];
        EXPECT_EQ(c.points, in_cluster);
        // The box lies around the object's footprint.
        EXPECT_LT((c.centroid.head<2>() - run.objects[k].centre).norm(), run.objects[k].radius + 0.1F);
        EXPECT_GE(c.min.z(), -0.05F);
        // (the band is above the column's last ground pixel, which may lie a little above the
        // floor, e.g. on a pallet edge the detector called ground)
        EXPECT_LE(c.max.z(), band ? params.max_height + 0.2F : 3.05F);
      }
    }
  }
  std::printf("[ INFO     ] %zu visible objects, %zu of them at least %.1f m from the others\n", checked,
              checked_separate, kMinSeparation);
  return {checked, checked_separate};
}

TEST(ObstacleClustersHall, EachPersonPalletAndForkliftIsOneCluster) {
  const auto [checked, separate] = checkHallClusters(hfsd::ClusterParams());
  EXPECT_GE(checked, 60U);
  EXPECT_GE(separate, 56U);
}

// The nodelet clusters within the grid's height band (0.05-2.5 m above the local ground).
TEST(ObstacleClustersHall, WithinTheHeightBandToo) {
  hfsd::ClusterParams p;
  p.min_height = 0.05F;
  p.max_height = 2.5F;
  const auto [checked, separate] = checkHallClusters(p);
  EXPECT_GE(checked, 60U);
  EXPECT_GE(separate, 56U);
}

// The central aisle: nothing stands within 1.2 m of the x axis (the sensor's path), so the
// strip |y| < 0.8 m is seen floor over the whole grid.
TEST(OccupancyGridHall, AisleIsFree) {
  for (const char* sensor : {"os0-128", "hdl64"}) {
    for (std::uint32_t seed : {1U, 2U, 3U}) {
      SCOPED_TRACE(std::string(sensor) + " seed " + std::to_string(seed));
      const HallRun run(seed, sensor);
      const FreeSpaceGrid& g = run.grid.grid();
      ASSERT_EQ(g.width, 400);
      ASSERT_EQ(g.height, 400);
      const CellCount aisle = countCells(g, -19.5F, 19.5F, -0.8F, 0.8F);
      EXPECT_EQ(aisle.occupied, 0U);
      EXPECT_GE(static_cast<double>(aisle.free), 0.99 * static_cast<double>(aisle.all()));
      // Every visible object in the grid occupies a cell within its footprint.
      for (std::size_t k = 0; k < run.objects.size(); ++k) {
        const Object& o = run.objects[k];
        if (run.seen[k].size() < kVisible || std::abs(o.centre.x()) + o.radius > 20.0F) continue;
        const CellCount c = countCells(g, o.centre.x() - o.radius, o.centre.x() + o.radius, o.centre.y() - o.radius,
                                       o.centre.y() + o.radius);
        EXPECT_GT(c.occupied, 0U) << o.kind << " at " << o.centre.transpose();
      }
    }
  }
}

// The two inner rack rows (y = +-5.5 m, 1.1 m deep): their front uprights (every 2.7 m at
// |y| = 5.0 m) are occupied, and most of the row's length shows occupied cells (deck edges,
// goods, uprights). The floor under the lowest deck is seen between them and may be free.
/// True when a ray from the sensor (1.8 m above the origin) reaches the upright at (x, y) at
/// some height, i.e. no person, pallet or forklift hides all of it.
bool postVisible(const sim::Scene& scene, float x, float y) {
  const Eigen::Vector3f origin(0.0F, 0.0F, 1.8F);
  for (float z = 0.2F; z < 1.8F; z += 0.1F) {
    const Eigen::Vector3f target(x, y, z);
    const Eigen::Vector3f dir = (target - origin).normalized();
    sim::Hit hit;
    if (scene.raycast(origin, dir, 100.0F, hit) && hit.label == sim::kBuilding &&
        hit.t > (target - origin).norm() - 0.2F) {
      return true;
    }
  }
  return false;
}

TEST(OccupancyGridHall, RacksAreOccupied) {
  for (const char* sensor : {"os0-128", "hdl64"}) {
    for (std::uint32_t seed : {1U, 2U, 3U}) {
      SCOPED_TRACE(std::string(sensor) + " seed " + std::to_string(seed));
      const HallRun run(seed, sensor);
      const FreeSpaceGrid& g = run.grid.grid();
      for (const float yc : {-5.5F, 5.5F}) {
        const float front = yc > 0.0F ? yc - 0.5F : yc + 0.5F;
        std::size_t posts = 0, posts_occupied = 0;
        for (float x = -24.3F; x < 20.0F; x += 2.7F) {
          if (std::abs(x) > 19.0F || !postVisible(run.scene, x, front)) continue;
          ++posts;
          const CellCount c = countCells(g, x - 0.15F, x + 0.15F, front - 0.15F, front + 0.15F);
          posts_occupied += c.occupied > 0;
        }
        std::size_t slices = 0, slices_occupied = 0;
        for (float x = -11.95F; x < 12.0F; x += 0.1F) {
          ++slices;
          slices_occupied += countCells(g, x - 0.05F, x + 0.05F, yc - 0.6F, yc + 0.6F).occupied > 0;
        }
        std::printf(
            "[ INFO     ] %s seed %u rack row y = %.1f: %zu of %zu front uprights occupied, %zu of %zu "
            "0.1 m slices within |x| < 12 m\n",
            sensor, seed, yc, posts_occupied, posts, slices_occupied, slices);
        EXPECT_GE(posts, 5U) << "hardly a front upright in view: the check below would pass on (almost) nothing";
        EXPECT_EQ(posts_occupied, posts);
        EXPECT_GE(static_cast<double>(slices_occupied), 0.75 * static_cast<double>(slices));
      }
    }
  }
}

// Behind each visible object along the sensor's rays the floor stays unknown. A cell is
// "behind" when horizontal rays 0.12 m above the floor, from below the sensor towards each of
// the cell's corners, hit the object first: every part of it taller than what the detector's height
// tolerance may call floor (the forklift's 0.1 m forks are ground to it). That includes floor
// the sensor sees over a bare pallet: the column walk frees nothing beyond the pallet.
TEST(OccupancyGridHall, BehindObstaclesIsUnknown) {
  std::size_t judged_objects = 0, judged_cells = 0;
  for (const char* sensor : {"os0-128", "hdl64"}) {
    for (std::uint32_t seed : {1U, 2U, 3U}) {
      SCOPED_TRACE(std::string(sensor) + " seed " + std::to_string(seed));
      const HallRun run(seed, sensor);
      const FreeSpaceGrid& g = run.grid.grid();
      for (std::size_t k = 0; k < run.objects.size(); ++k) {
        if (run.seen[k].size() < kVisible) continue;
        // The sector the object's points cover (azimuth relative to its centre: no wrap).
        const float a0 = std::atan2(run.objects[k].centre.y(), run.objects[k].centre.x());
        float lo = 1e9F, hi = -1e9F, near = 1e9F, far = 0.0F;
        for (const Eigen::Vector3f& p : run.seen[k]) {
          const float a = std::remainder(std::atan2(p.y(), p.x()) - a0, 2.0F * static_cast<float>(M_PI));
          lo = std::min(lo, a);
          hi = std::max(hi, a);
          near = std::min(near, p.head<2>().norm());
          far = std::max(far, p.head<2>().norm());
        }
        CellCount c;
        for (int iy = 0; iy < g.height; ++iy) {
          for (int ix = 0; ix < g.width; ++ix) {
            const Eigen::Vector2f p =
                g.origin + (Eigen::Vector2f(ix, iy) + Eigen::Vector2f::Constant(0.5F)) * g.resolution;
            const float r = p.norm();
            if (r < near || r > far + 2.0F || std::abs(p.y()) > 4.8F) continue;  // near it, in the aisle
            const float a = std::remainder(std::atan2(p.y(), p.x()) - a0, 2.0F * static_cast<float>(M_PI));
            if (a < lo - 0.05F || a > hi + 0.05F) continue;
            // The whole cell is behind: the rays to its four corners hit the object.
            bool behind = true;
            for (int corner = 0; corner < 4 && behind; ++corner) {
              const Eigen::Vector2f q =
                  p + 0.5F * g.resolution * Eigen::Vector2f(corner & 1 ? 1.0F : -1.0F, corner & 2 ? 1.0F : -1.0F);
              const Eigen::Vector3f origin(0.0F, 0.0F, 0.12F), dir = Eigen::Vector3f(q.x(), q.y(), 0.0F) / q.norm();
              sim::Hit hit;
              behind = run.scene.raycast(origin, dir, q.norm(), hit) &&
                       objectOf(run.objects, hit.label, origin + hit.t * dir) == static_cast<int>(k);
            }
            if (!behind) continue;
            c.add(g.data[static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.width) +
                         static_cast<std::size_t>(ix)]);
          }
        }
        if (c.all() == 0) continue;
        ++judged_objects;
        judged_cells += c.all();
        std::printf("[ INFO     ] %s seed %u behind %-8s at (%5.1f, %4.1f): %4zu cells, %zu free, %zu occupied\n",
                    sensor, seed, run.objects[k].kind.c_str(), run.objects[k].centre.x(), run.objects[k].centre.y(),
                    c.all(), c.free, c.occupied);
        EXPECT_LE(static_cast<double>(c.free), 0.02 * static_cast<double>(c.all())) << run.objects[k].kind;
      }
    }
  }
  std::printf("[ INFO     ] %zu cells behind %zu objects judged\n", judged_cells, judged_objects);
  EXPECT_GE(judged_objects, 40U);
}

// With see_over_obstacles the floor each visible object hides from the sensor (rays from the
// sensor to all four corners of a floor cell hit the object first) still stays unknown, and
// the aisle is free.
TEST(OccupancyGridHall, SeeOverObstaclesKeepsTheirShadowsUnknown) {
  std::size_t judged_objects = 0;
  hfsd::GridParams p;
  p.see_over_obstacles = true;
  for (const char* sensor : {"os0-128", "hdl64"}) {
    for (std::uint32_t seed : {1U, 2U, 3U}) {
      SCOPED_TRACE(std::string(sensor) + " seed " + std::to_string(seed));
      HallRun run(seed, sensor);
      run.grid.setParams(p);
      const FreeSpaceGrid& g = run.grid.build(run.detector.result(), run.cloud.sensor_to_base, Eigen::Vector2f::Zero());
      const CellCount aisle = countCells(g, -19.5F, 19.5F, -0.8F, 0.8F);
      EXPECT_EQ(aisle.occupied, 0U);
      EXPECT_GE(static_cast<double>(aisle.free), 0.99 * static_cast<double>(aisle.all()));
      const Eigen::Vector3f sensor_at = run.cloud.sensor_to_base.translation();
      for (std::size_t k = 0; k < run.objects.size(); ++k) {
        if (run.seen[k].size() < kVisible) continue;
        const Object& o = run.objects[k];
        CellCount c;
        for (int iy = 0; iy < g.height; ++iy) {
          for (int ix = 0; ix < g.width; ++ix) {
            const Eigen::Vector2f q0 = g.origin + Eigen::Vector2f(ix, iy) * g.resolution;
            if ((q0 - o.centre).norm() > o.radius + 4.0F || (q0.norm() < o.centre.norm())) continue;
            bool hidden = true;
            for (int corner = 0; corner < 4 && hidden; ++corner) {
              const Eigen::Vector2f q = q0 + g.resolution * Eigen::Vector2f(corner & 1, (corner >> 1) & 1);
              const Eigen::Vector3f target(q.x(), q.y(), 0.0F);
              const Eigen::Vector3f dir = (target - sensor_at).normalized();
              sim::Hit hit;
              hidden = run.scene.raycast(sensor_at, dir, (target - sensor_at).norm() - 0.02F, hit) &&
                       objectOf(run.objects, hit.label, sensor_at + hit.t * dir) == static_cast<int>(k);
            }
            if (hidden)
              c.add(g.data[static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.width) +
                           static_cast<std::size_t>(ix)]);
          }
        }
        if (c.all() == 0) continue;
        ++judged_objects;
        EXPECT_LE(static_cast<double>(c.free), 0.02 * static_cast<double>(c.all()))
            << o.kind << " at " << o.centre.transpose() << ": " << c.free << " of " << c.all() << " hidden cells free";
      }
    }
  }
  EXPECT_GE(judged_objects, 40U);
}

// ------------------------------------------------------------------------ against plain references

/// A random labelled range image: rows x cols rays over 360 degrees, ranges from a smooth
/// field with jumps (objects in front of a background), blobs of obstacle pixels among ground
/// and invalid ones, heights above a floor; some pixels hold two input points.
// identity: one point per pixel in image order (an organized cloud, RangeImage::identity),
// else some pixels hold a second point (a projected one).
// sparse: obstacles only in the blobs (long stretches of a row without one).
Result randomImage(std::uint32_t seed, int rows, int cols, bool identity = false, bool sparse = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uni(0.0F, 1.0F);
  Result res;
  hfsd::RangeImage& img = res.image;
  for (cv::Mat* m : {&img.x, &img.y, &img.z, &img.range, &res.z_target}) m->create(rows, cols, CV_32F);
  img.valid.create(rows, cols, CV_8U);
  res.labels.create(rows, cols, CV_8U);
  res.ground_height = -1.7F;
  // obstacle blobs: centre (row, col), radius (pixels), range
  struct Blob {
    float r, c, radius, range;
  };
  std::vector<Blob> blobs;
  const int n_blobs = 3 + static_cast<int>(uni(rng) * 8.0F);
  for (int k = 0; k < n_blobs; ++k) {
    blobs.push_back({uni(rng) * static_cast<float>(rows), uni(rng) * static_cast<float>(cols), 1.0F + uni(rng) * 6.0F,
                     2.0F + uni(rng) * 25.0F});
  }
  for (int r = 0; r < rows; ++r) {
    const float el = 0.3F - 0.6F * static_cast<float>(r) / static_cast<float>(rows);
    for (int c = 0; c < cols; ++c) {
      const float az = 6.2831853F * static_cast<float>(c) / static_cast<float>(cols);
      float range = 10.0F + 5.0F * std::sin(0.1F * static_cast<float>(c)) + uni(rng) * 0.3F;
      std::uint8_t label = sparse || uni(rng) < 0.7F ? hfsd::kGround : hfsd::kObstacle;
      for (const Blob& b : blobs) {
        const float dr = static_cast<float>(r) - b.r;
        float dc = std::abs(static_cast<float>(c) - b.c);
        dc = std::min(dc, static_cast<float>(cols) - dc);  // across the seam too
        if (dr * dr + dc * dc < b.radius * b.radius) {
          label = hfsd::kObstacle;
          range = b.range + uni(rng) * 0.2F;
        }
      }
      if (uni(rng) < 0.08F) label = hfsd::kGround;  // holes in the blobs
      const bool valid = uni(rng) > 0.05F;
      if (!valid) label = hfsd::kInvalid;
      const float x = valid ? range * std::cos(el) * std::cos(az) : 0.0F;
      const float y = valid ? range * std::cos(el) * std::sin(az) : 0.0F;
      const float z = valid ? range * std::sin(el) : 0.0F;
      img.x.at<float>(r, c) = x;
      img.y.at<float>(r, c) = y;
      img.z.at<float>(r, c) = z;
      img.range.at<float>(r, c) = valid ? std::sqrt(x * x + y * y + z * z) : 0.0F;
      img.valid.at<std::uint8_t>(r, c) = valid ? 255 : 0;
      res.labels.at<std::uint8_t>(r, c) = label;
      res.z_target.at<float>(r, c) = valid ? z + 1.7F + (label == hfsd::kGround ? uni(rng) * 0.05F : 0.0F) : 0.0F;
    }
  }
  for (int i = 0; i < rows * cols; ++i) {
    const int pixel = img.valid.at<std::uint8_t>(i / cols, i % cols) ? i : -1;
    img.point_pixel.push_back(pixel);
    if (!identity && pixel >= 0 && uni(rng) < 0.1F) img.point_pixel.push_back(pixel);  // a second point on it
  }
  img.identity = identity;
  return res;
}

/// ObstacleClusterer's rule written out plainly: an explicit list of links (right and down,
/// across one pixel that is no member, the seam wrapping), groups by a flood fill from each
/// group's first pixel, the clusters' geometry summed in image order.
hfsd::ClusterResult referenceClusters(const Result& res, const Eigen::Isometry3f& T, const hfsd::ClusterParams& p,
                                      bool wrap) {
  const hfsd::RangeImage& img = res.image;
  const int rows = img.rows(), cols = img.cols(), n = rows * cols;
  const auto X = [&](int i) { return img.x.at<float>(i / cols, i % cols); };
  const auto Y = [&](int i) { return img.y.at<float>(i / cols, i % cols); };
  const auto Z = [&](int i) { return img.z.at<float>(i / cols, i % cols); };
  const auto R = [&](int i) { return img.range.at<float>(i / cols, i % cols); };
  std::vector<bool> member(static_cast<std::size_t>(n), false);
  for (int c = 0; c < cols; ++c) {
    float ground = res.ground_height;
    for (int r = rows - 1; r >= 0; --r) {
      const std::uint8_t l = res.labels.at<std::uint8_t>(r, c);
      const float zt = res.z_target.at<float>(r, c);
      if (l == hfsd::kGround) ground = zt;
      const bool band = std::isfinite(p.min_height) || std::isfinite(p.max_height);
      member[static_cast<std::size_t>(r * cols + c)] =
          l == hfsd::kObstacle && (!band || (zt - ground >= p.min_height && zt - ground <= p.max_height));
    }
  }
  const auto close = [&](int a, int b) {
    const float dx = X(a) - X(b), dy = Y(a) - Y(b), dz = Z(a) - Z(b);
    const float d2 = dx * dx + dy * dy + dz * dz;
    if (d2 <= p.tolerance * p.tolerance) return true;
    const float ux = X(a) / R(a) - X(b) / R(b), uy = Y(a) / R(a) - Y(b) / R(b), uz = Z(a) / R(a) - Z(b) / R(b);
    const float thr = p.tolerance + 2.0F * std::min(R(a), R(b)) * std::sqrt(ux * ux + uy * uy + uz * uz);
    return d2 <= thr * thr;
  };
  std::vector<std::vector<int>> adj(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    if (!member[static_cast<std::size_t>(i)]) continue;
    const int r = i / cols, c = i % cols;
    for (int step = 1; step <= 2; ++step) {  // right
      int cj = c + step;
      if (cj >= cols) {
        if (!wrap || cols <= step) break;
        cj -= cols;
      }
      const int j = r * cols + cj;
      if (member[static_cast<std::size_t>(j)]) {
        if (close(i, j)) {
          adj[static_cast<std::size_t>(i)].push_back(j);
          adj[static_cast<std::size_t>(j)].push_back(i);
        }
        break;
      }
    }
    for (int step = 1; step <= 2 && r + step < rows; ++step) {  // down
      const int j = i + step * cols;
      if (member[static_cast<std::size_t>(j)]) {
        if (close(i, j)) {
          adj[static_cast<std::size_t>(i)].push_back(j);
          adj[static_cast<std::size_t>(j)].push_back(i);
        }
        break;
      }
    }
  }
  std::vector<int> group(static_cast<std::size_t>(n), -1);
  std::vector<std::vector<int>> groups;
  for (int i = 0; i < n; ++i) {
    if (!member[static_cast<std::size_t>(i)] || group[static_cast<std::size_t>(i)] >= 0) continue;
    const int g = static_cast<int>(groups.size());
    groups.emplace_back();
    std::vector<int> todo{i};
    group[static_cast<std::size_t>(i)] = g;
    while (!todo.empty()) {
      const int k = todo.back();
      todo.pop_back();
      groups.back().push_back(k);
      for (int j : adj[static_cast<std::size_t>(k)]) {
        if (group[static_cast<std::size_t>(j)] < 0) {
          group[static_cast<std::size_t>(j)] = g;
          todo.push_back(j);
        }
      }
    }
  }
  hfsd::ClusterResult out;
  out.groups = groups.size();
  std::vector<int> id_of(groups.size(), -1);
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const int s = static_cast<int>(groups[g].size());
    if (s < p.min_points || s > p.max_points) continue;
    id_of[g] = static_cast<int>(out.clusters.size());
    hfsd::ObstacleCluster cl;
    cl.id = static_cast<std::uint32_t>(out.clusters.size());
    cl.min = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
    cl.max = -cl.min;
    out.clusters.push_back(cl);
  }
  out.pixel_cluster = cv::Mat(rows, cols, CV_32S, cv::Scalar(-1));
  std::vector<Eigen::Vector3d> sums(out.clusters.size(), Eigen::Vector3d::Zero());
  for (int i = 0; i < n; ++i) {  // image order
    const int g = group[static_cast<std::size_t>(i)];
    const int id = g >= 0 ? id_of[static_cast<std::size_t>(g)] : -1;
    out.pixel_cluster.at<std::int32_t>(i / cols, i % cols) = id;
    if (id < 0) continue;
    hfsd::ObstacleCluster& cl = out.clusters[static_cast<std::size_t>(id)];
    const Eigen::Vector3f q = T * Eigen::Vector3f(X(i), Y(i), Z(i));
    cl.min = cl.min.cwiseMin(q);
    cl.max = cl.max.cwiseMax(q);
    sums[static_cast<std::size_t>(id)] += q.cast<double>();
    ++cl.pixels;
  }
  for (std::size_t k = 0; k < out.clusters.size(); ++k) {
    out.clusters[k].centroid = (sums[k] / static_cast<double>(out.clusters[k].pixels)).cast<float>();
  }
  for (const std::int32_t px : img.point_pixel) {
    const std::int32_t id = px < 0 ? -1 : out.pixel_cluster.at<std::int32_t>(px / cols, px % cols);
    out.point_cluster.push_back(id);
    if (id >= 0) ++out.clusters[static_cast<std::size_t>(id)].points;
  }
  return out;
}

// The clusterer's scan (labels joined as they meet, links computed a row at a time) against
// the rule written out plainly, on random images: the same groups, ids, boxes and counts (every
// other image organized, one point per pixel: the per-point ids and counts taken as the pixels').
TEST(ObstacleClusters, EqualAPlainReferenceOnRandomImages) {
  hfsd::ObstacleClusterer clusterer;  // one for all images: its buffers are reused
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.rotate(Eigen::AngleAxisf(0.3F, Eigen::Vector3f::UnitZ()));
  T.translation() = Eigen::Vector3f(0.2F, -0.1F, 1.7F);
  std::size_t clusters = 0, groups = 0;
  for (std::uint32_t seed = 1; seed <= 60; ++seed) {
    // Seeds 41-60: wide images with obstacles only in a few blobs, so that many 64-column
    // stretches of a row hold no member (the clusterer skips those) beside ones that do.
    const bool wide = seed > 40;
    const int rows = wide ? 4 + static_cast<int>(seed % 5) * 5 : 1 + static_cast<int>(seed % 7) * 6;
    const int cols = wide            ? 200 + 97 * static_cast<int>(seed % 7)
                     : seed % 5 == 0 ? 1 + static_cast<int>(seed % 4)
                                     : 16 + 24 * static_cast<int>(seed % 4);
    const Result res = randomImage(seed, rows, cols, seed % 2 == 0, wide);
    hfsd::ClusterParams p;
    p.min_points = 1 + static_cast<int>(seed % 3) * 4;
    p.max_points = seed % 4 == 0 ? 40 : 100000;
    p.tolerance = seed % 2 ? 0.4F : 0.15F;
    if (seed % 3 == 1) {
      p.min_height = 0.3F;
      p.max_height = 2.0F;
    }
    for (const bool wrap : {true, false}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " " + std::to_string(rows) + "x" + std::to_string(cols) +
                   (wrap ? " wrap" : " no wrap"));
      clusterer.setParams(p);
      const hfsd::ClusterResult& got = clusterer.cluster(res, T, wrap);
      const hfsd::ClusterResult want = referenceClusters(res, T, p, wrap);
      ASSERT_EQ(got.groups, want.groups);
      ASSERT_EQ(got.clusters.size(), want.clusters.size());
      EXPECT_EQ(cv::countNonZero(got.pixel_cluster != want.pixel_cluster), 0);
      EXPECT_EQ(got.point_cluster, want.point_cluster);
      for (std::size_t k = 0; k < want.clusters.size(); ++k) {
        const hfsd::ObstacleCluster &a = got.clusters[k], &b = want.clusters[k];
        EXPECT_EQ(a.id, b.id);
        EXPECT_EQ(a.pixels, b.pixels);
        EXPECT_EQ(a.points, b.points);
        EXPECT_EQ(a.min, b.min);
        EXPECT_EQ(a.max, b.max);
        EXPECT_EQ(a.centroid, b.centroid);
      }
      clusters += want.clusters.size();
      groups += want.groups;
    }
  }
  EXPECT_GT(clusters, 100U);  // the images hold real work
  EXPECT_GT(groups, clusters);
}

// The grid's buffers are reused: a grid built after other clouds (other sensors, parameters,
// geometry) equals one a fresh builder makes, cell for cell, drop edges too.
TEST(OccupancyGrid, BuiltAfterOtherCloudsEqualsAFreshBuild) {
  struct Run {
    sim::SimCloud cloud;
    sim::PackedCloud packed;
    hfsd::FreeSpaceDetector detector;
  };
  std::vector<std::unique_ptr<Run>> runs;
  for (const auto& [scene, sensor] : std::vector<std::pair<std::string, std::string>>{
           {"dock", "os0-128"}, {"hall", "hdl64"}, {"hall_pit", "os0-128"}, {"yard", "hdl64"}}) {
    auto run = std::make_unique<Run>();
    run->cloud = sim::simulate(sim::makeScene(scene, 2), sim::sensorSpec(sensor), sim::SimOptions());
    run->packed =
        sim::pack(run->cloud, run->cloud.organized() ? sim::PointLayout::OusterRos48 : sim::PointLayout::Kitti16);
    hfsd::Params p;
    p.sensor = run->cloud.model;
    run->detector.setParams(p);
    run->detector.detect(run->packed.view(), run->cloud.sensor_to_base);
    runs.push_back(std::move(run));
  }
  std::vector<hfsd::GridParams> params(4);
  params[1].see_over_obstacles = true;
  params[2].drop_height = 0.0F;
  params[3].resolution = 0.2F;
  params[3].size = 30.0F;
  hfsd::OccupancyGridBuilder reused;
  std::size_t free_cells = 0, edges = 0;
  for (int k = 0; k < 12; ++k) {
    const Run& run = *runs[static_cast<std::size_t>(k % 4)];
    const hfsd::GridParams& gp = params[static_cast<std::size_t>((k / 2) % 4)];
    const Eigen::Vector2f centre(0.1F * static_cast<float>(k), -0.3F);
    SCOPED_TRACE("build " + std::to_string(k));
    reused.setParams(gp);
    const FreeSpaceGrid& a = reused.build(run.detector.result(), run.cloud.sensor_to_base, centre);
    hfsd::OccupancyGridBuilder fresh(gp);
    const FreeSpaceGrid& b = fresh.build(run.detector.result(), run.cloud.sensor_to_base, centre);
    ASSERT_EQ(a.width, b.width);
    ASSERT_EQ(a.origin, b.origin);
    EXPECT_TRUE(a.data == b.data);
    ASSERT_EQ(reused.dropEdges().size(), fresh.dropEdges().size());
    for (std::size_t i = 0; i < fresh.dropEdges().size(); ++i) {
      EXPECT_EQ(reused.dropEdges()[i].row, fresh.dropEdges()[i].row);
      EXPECT_EQ(reused.dropEdges()[i].col, fresh.dropEdges()[i].col);
      EXPECT_EQ(reused.dropEdges()[i].point, fresh.dropEdges()[i].point);
    }
    for (std::int8_t v : b.data) free_cells += v == hfsd::kCellFree;
    edges += fresh.dropEdges().size();
  }
  EXPECT_GT(free_cells, 100000U);
  EXPECT_GT(edges, 100U);
}

}  // namespace
