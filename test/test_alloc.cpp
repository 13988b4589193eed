// The core allocates nothing per cloud once its buffers are sized: global operator new is
// counted while detect() runs again on clouds of the same size (both methods, organized and
// unorganized input). A cloud over max_points is refused before anything sized by it is
// allocated.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "sim/simulator.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<std::size_t> g_largest{0};  // the largest allocation while counting
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
    std::size_t seen = g_largest.load(std::memory_order_relaxed);
    while (n > seen && !g_largest.compare_exchange_weak(seen, n, std::memory_order_relaxed)) {
    }
  }
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

long allocationsDuring(hfsd::FreeSpaceDetector& det, const hfsd::CloudView& view, const Eigen::Isometry3f& tf) {
  g_allocations = 0;
  g_counting = true;
  det.detect(view, tf);
  g_counting = false;
  return g_allocations.load();
}

TEST(Allocations, NoneOncePerCloudBuffersAreSized) {
  namespace sim = hfsd::sim;
  for (const char* sensor : {"os0-128", "hdl64", "pandar64"}) {
    for (hfsd::Method method : {hfsd::Method::Local, hfsd::Method::Paper}) {
      const sim::SensorSpec spec = sim::sensorSpec(sensor);
      const sim::Scene scene = sim::makeScene("hall", 1);
      sim::SimOptions a, b;
      b.seed = 2;
      b.range_noise_sigma = 0.01F;
      b.mount_x = 0.5F;  // a different cloud of the same sensor
      const sim::PackedCloud first = sim::pack(sim::simulate(scene, spec, a), sim::PointLayout::OusterRos48);
      const sim::SimCloud second_cloud = sim::simulate(scene, spec, b);
      const sim::PackedCloud second = sim::pack(second_cloud, sim::PointLayout::OusterRos48);
      hfsd::Params p;
      p.method = method;
      p.sensor = spec.model;
      // The beam table's rows (the packed ring field would give them otherwise).
      if (!spec.model.beam_elevation_deg.empty()) p.row_source = hfsd::RowSource::Inclination;
      hfsd::FreeSpaceDetector det(p);
      // The first two clouds size the buffers (an unorganized cloud's point count varies:
      // the larger one sets the capacity); after that, no cloud allocates.
      const long sizing = allocationsDuring(det, first.view(), second_cloud.sensor_to_base) +
                          allocationsDuring(det, second.view(), second_cloud.sensor_to_base);
      EXPECT_GT(sizing, 0) << "the counter counts";
      for (const sim::PackedCloud* c : {&first, &second, &first}) {
        EXPECT_EQ(allocationsDuring(det, c->view(), second_cloud.sensor_to_base), 0)
            << sensor << " " << hfsd::toString(method);
      }
      EXPECT_GT(det.result().n_ground, 1000U);
    }
  }
}

// The grid too, with its drop edges: a dock over a yard, two different clouds of one sensor.
TEST(Allocations, GridNoneOnceSized) {
  namespace sim = hfsd::sim;
  for (const char* sensor : {"os0-128", "hdl64"}) {
    const sim::SensorSpec spec = sim::sensorSpec(sensor);
    const sim::Scene scene = sim::makeScene("dock", 1);
    sim::SimOptions a, b;
    b.seed = 2;
    b.range_noise_sigma = 0.01F;
    b.mount_x = 0.5F;
    const sim::PackedCloud first = sim::pack(sim::simulate(scene, spec, a), sim::PointLayout::OusterRos48);
    const sim::SimCloud second_cloud = sim::simulate(scene, spec, b);
    const sim::PackedCloud second = sim::pack(second_cloud, sim::PointLayout::OusterRos48);
    hfsd::Params p;
    p.sensor = spec.model;
    hfsd::FreeSpaceDetector d1(p), d2(p);
    const hfsd::Result& r1 = d1.detect(first.view(), second_cloud.sensor_to_base);
    const hfsd::Result& r2 = d2.detect(second.view(), second_cloud.sensor_to_base);
    hfsd::OccupancyGridBuilder grid;
    const Eigen::Vector2f centre(0.3F, -0.2F);
    grid.build(r1, second_cloud.sensor_to_base, centre);
    grid.build(r2, second_cloud.sensor_to_base, centre);
    EXPECT_GT(grid.dropEdges().size(), 100U) << "the dock's edges are found";
    for (const hfsd::Result* r : {&r1, &r2, &r1}) {
      g_allocations = 0;
      g_counting = true;
      grid.build(*r, second_cloud.sensor_to_base, centre);
      g_counting = false;
      EXPECT_EQ(g_allocations.load(), 0) << sensor;
    }
  }
}

// The clusters too: the hall (many clusters) and a dock, two clouds each, in the nodelet's band.
TEST(Allocations, ClustersNoneOnceSized) {
  namespace sim = hfsd::sim;
  for (const char* sensor : {"os0-128", "hdl64"}) {
    const sim::SensorSpec spec = sim::sensorSpec(sensor);
    const sim::SimCloud a = sim::simulate(sim::makeScene("hall", 1), spec, sim::SimOptions());
    const sim::SimCloud b = sim::simulate(sim::makeScene("dock", 1), spec, sim::SimOptions());
    const sim::PackedCloud pa = sim::pack(a, sim::PointLayout::OusterRos48),
                           pb = sim::pack(b, sim::PointLayout::OusterRos48);
    hfsd::Params p;
    p.sensor = spec.model;
    hfsd::FreeSpaceDetector d1(p), d2(p);
    const hfsd::Result& r1 = d1.detect(pa.view(), a.sensor_to_base);
    const hfsd::Result& r2 = d2.detect(pb.view(), b.sensor_to_base);
    hfsd::ClusterParams cp;
    cp.min_height = 0.05F;
    cp.max_height = 2.5F;
    hfsd::ObstacleClusterer clusterer(cp);
    clusterer.cluster(r1, a.sensor_to_base);
    clusterer.cluster(r2, b.sensor_to_base);
    EXPECT_GT(clusterer.cluster(r1, a.sensor_to_base).clusters.size(), 20U) << "the hall's objects";
    for (const hfsd::Result* r : {&r1, &r2, &r1}) {
      g_allocations = 0;
      g_counting = true;
      clusterer.cluster(*r, a.sensor_to_base);
      g_counting = false;
      EXPECT_EQ(g_allocations.load(), 0) << sensor;
    }
  }
}

// A cloud of more than max_points points is refused before anything is allocated for it: the
// only allocations during the refused detect() are the error's text (a few short strings),
// none the size of a per-point buffer. A fresh detector, so no buffer of an earlier cloud is
// there to reuse.
TEST(Allocations, CloudOverMaxPointsIsRefusedBeforeAnythingIsAllocated) {
  const std::uint32_t width = 1024, height = 64;  // 65,536 points, 768 KiB
  std::vector<float> xyz(3U * width * height);
  for (std::size_t i = 0; i < width * height; ++i) {
    xyz[3 * i] = 5.0F + static_cast<float>(i % 7);
    xyz[3 * i + 1] = static_cast<float>(i % 11) - 5.0F;
    xyz[3 * i + 2] = -1.8F;
  }
  for (const bool organized : {true, false}) {
    SCOPED_TRACE(organized ? "organized" : "unorganized");
    const hfsd::CloudView c = hfsd::packedFloatView(xyz.data(), std::size_t{width} * height, 3, organized ? height : 1);
    hfsd::Params p;
    p.max_points = 1000;
    hfsd::FreeSpaceDetector det(p);
    std::string error;
    g_allocations = 0;
    g_largest = 0;
    g_counting = true;
    try {
      det.detect(c);
    } catch (const hfsd::InvalidInput& e) {
      g_counting = false;
      error = e.what();
    }
    g_counting = false;
    EXPECT_EQ(error, std::string("cloud of ") + std::to_string(c.width) + " x " + std::to_string(c.height) +
                         " = 65536 points exceeds max_points 1000");
    // The error's text: strings of under 100 bytes. One byte per point would be 65,536.
    EXPECT_LT(g_largest.load(), 256U) << "an allocation of " << g_largest.load() << " bytes before the refusal";
    EXPECT_LT(g_allocations.load(), 16) << "allocations before the refusal";
    // The same cloud with the limit raised allocates its buffers: the counter sees them.
    p.max_points = static_cast<int>(width * height);
    det.setParams(p);
    g_largest = 0;
    g_counting = true;
    det.detect(c);
    g_counting = false;
    EXPECT_GE(g_largest.load(), static_cast<std::size_t>(width) * height) << "the counter counts";
  }
}

}  // namespace
