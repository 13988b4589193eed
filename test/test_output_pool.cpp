// The detector nodelet's recycled output messages (src/ros/message_pool.hpp) through its own
// per-cloud function, detectAndBuild: a message nobody holds is written again, a held one never;
// once the pools and buffers are sized, a cloud allocates nothing for its outputs. The
// index outputs (ground_indices, obstacle_indices) name exactly the points of ground/obstacles.
// Its own executable: it replaces the global operator new (and, outside ASan, the malloc
// family, which OpenCV uses) to count allocations in a window, as test_alloc does.
#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <new>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <ros/serialization.h>

#include "hfsd/free_space_detector.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros/message_pool.hpp"
#include "ros/nodelet_cloud.hpp"
#include "ros/nodelet_outputs.hpp"
#include "ros/nodelet_settings.hpp"
#include "sim/simulator.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
void count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

void* operator new(std::size_t n) {
  count();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

#if !defined(__SANITIZE_ADDRESS__)
// glibc's own entry points behind the interposed ones (ASan interposes these itself).
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* malloc(std::size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  count();
  return __libc_realloc(p, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  count();
  void* p = __libc_memalign(alignment, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
}
constexpr bool kCountsMalloc = true;
#else
constexpr bool kCountsMalloc = false;
#endif

namespace {

namespace sim = hfsd::sim;
using sensor_msgs::PointCloud2;

// ------------------------------------------------------------------------ the pool itself

struct Msg {
  std::vector<int> data;
};

TEST(MessagePool, ReusesAMessageNobodyElseHolds) {
  hfsd::MessagePool<Msg> pool;
  boost::shared_ptr<Msg> m = pool.acquire();
  m->data.assign(1000, 7);
  const Msg* first = m.get();
  m.reset();
  const boost::shared_ptr<Msg> again = pool.acquire();
  EXPECT_EQ(again.get(), first) << "a message nobody held was not reused";
  EXPECT_EQ(again->data.size(), 1000U) << "its memory is kept for the builder to overwrite";
  EXPECT_EQ(pool.made(), 1U);
  EXPECT_EQ(pool.reused(), 1U);
}

TEST(MessagePool, NeverHandsOutAMessageSomebodyHolds) {
  hfsd::MessagePool<Msg> pool;
  // More holders than slots: each acquire makes a new message; the ones the pool let go of
  // live on with their holders.
  std::vector<boost::shared_ptr<Msg>> held;
  std::set<const Msg*> addresses;
  for (int i = 0; i < 3 * static_cast<int>(hfsd::MessagePool<Msg>::kSlots); ++i) {
    held.push_back(pool.acquire());
    held.back()->data.assign(10, i);
    addresses.insert(held.back().get());
  }
  EXPECT_EQ(addresses.size(), held.size()) << "a held message was handed out again";
  EXPECT_EQ(pool.made(), held.size());
  for (std::size_t i = 0; i < held.size(); ++i) {
    EXPECT_EQ(held[i]->data, std::vector<int>(10, static_cast<int>(i))) << "held message " << i << " was written";
  }
  // A copy of the pointer held elsewhere counts as a holder too.
  boost::shared_ptr<Msg> last = held.back();
  held.clear();
  const boost::shared_ptr<Msg> next = pool.acquire();
  EXPECT_NE(next.get(), last.get()) << "handed out while `last` still held it";
  last.reset();
  pool.clear();  // and after clear() the pool holds none: a new one
  EXPECT_EQ(pool.acquire().use_count(), 2);
}

// ------------------------------------------------------------------------ detectAndBuild

PointCloud2 toMsg(const sim::PackedCloud& c, const std::string& frame) {
  PointCloud2 m;
  hfsd::ros_conversion::toCloudMsg(c, m);
  m.header.frame_id = frame;
  m.header.stamp = ros::Time(100, 5);
  return m;
}

/// Two different clouds of one sensor (the second shifted, with range noise), as messages.
struct Clouds {
  PointCloud2 first, second;
  Eigen::Isometry3d sensor_to_base;
};
Clouds makeClouds(const char* sensor, const std::string& frame) {
  const sim::SensorSpec spec = sim::sensorSpec(sensor);
  const sim::Scene scene = sim::makeScene("hall", 1);
  sim::SimOptions a, b;
  b.seed = 2;
  b.range_noise_sigma = 0.01F;
  b.mount_x = 0.5F;
  const sim::SimCloud second = sim::simulate(scene, spec, b);
  Clouds c;
  c.first = toMsg(sim::pack(sim::simulate(scene, spec, a), sim::PointLayout::OusterRos48), frame);
  c.second = toMsg(sim::pack(second, sim::PointLayout::OusterRos48), frame);
  c.second.header.stamp = ros::Time(101, 5);
  c.sensor_to_base = second.sensor_to_base.cast<double>();
  return c;
}

/// Every output but obstacle_clusters: the MarkerArray (nested vectors of strings, one marker
/// pair per cluster) is made anew per cloud, as README and docs/ros.md say.
hfsd::WantedOutputs allButMarkers() {
  hfsd::WantedOutputs w;
  w.ground = w.obstacles = w.labels = w.labels_color = w.normals = true;
  w.grid = w.drop_edges = w.labelled = true;
  w.clusters_cloud = true;
  w.ground_indices = w.obstacle_indices = true;
  return w;
}

struct Path {
  hfsd::FreeSpaceDetector detector;
  hfsd::OutputBuilders builders;
  hfsd::Outputs out;
  explicit Path(const hfsd::Params& p) : detector(p) {}
  long run(const PointCloud2& msg, const hfsd::Settings& s, const Eigen::Isometry3d& T, const hfsd::WantedOutputs& w) {
    const hfsd::CloudView view = hfsd::ros_conversion::viewOf(msg);
    const std::optional<Eigen::Isometry3d> grid_tf = Eigen::Isometry3d::Identity();
    g_allocations = 0;
    g_counting = true;
    hfsd::detectAndBuild(detector, msg, view, s, T, grid_tf, w, builders, out);
    g_counting = false;
    return g_allocations.load();
  }
};

std::vector<std::uint8_t> serialized(const PointCloud2& m) {
  std::vector<std::uint8_t> b(ros::serialization::serializationLength(m));
  ros::serialization::OStream s(b.data(), static_cast<std::uint32_t>(b.size()));
  ros::serialization::serialize(s, m);
  return b;
}

TEST(OutputPool, NoAllocationPerCloudOnceSizedWhileNobodyHoldsTheOutputs) {
  if (!kCountsMalloc) std::printf("note: ASan build, only operator new is counted (ASan owns malloc)\n");
  // A frame name longer than std::string's inline buffer: copied headers would allocate.
  const std::string frame = "vehicle/front_left_lidar_sensor";
  for (const char* sensor : {"os0-128", "hdl64"}) {
    const Clouds c = makeClouds(sensor, frame);
    for (const bool organized : {false, true}) {
      for (const bool in_sensor_frame : {false, true}) {
        SCOPED_TRACE(std::string(sensor) + (organized ? " organized" : " dense") +
                     (in_sensor_frame ? " sensor frame" : " target frame"));
        hfsd::Settings s = hfsd::settingsFrom(hfsd::NodeletParams());
        s.target_frame = "vehicle/base_link_of_the_test_robot";
        s.organized_output = organized;
        s.output_in_sensor_frame = in_sensor_frame;
        hfsd::Params p = s.params;
        p.sensor = sim::sensorSpec(sensor).model;
        Path path(p);
        const hfsd::WantedOutputs want = allButMarkers();
        // The first two clouds size the buffers and the pools' messages (a dense output's
        // size varies: the larger cloud sets the capacity).
        const long sizing =
            path.run(c.first, s, c.sensor_to_base, want) + path.run(c.second, s, c.sensor_to_base, want);
        EXPECT_GT(sizing, 0) << "the counter counts";
        for (const PointCloud2* m : {&c.first, &c.second, &c.first, &c.second}) {
          EXPECT_EQ(path.run(*m, s, c.sensor_to_base, want), 0) << "cloud at " << m->header.stamp;
          const hfsd::Outputs& o = path.out;
          ASSERT_TRUE(o.ground && o.obstacles && o.labels && o.labels_color && o.normals && o.grid && o.drop_edges &&
                      o.labelled && o.clusters_cloud && o.ground_indices && o.obstacle_indices)
              << "an output was not built";
          EXPECT_GT(o.clusters_cloud->width, 0U) << "the hall's objects are clustered";
          EXPECT_EQ(o.ground->header.stamp, m->header.stamp) << "a recycled message kept an old header";
          EXPECT_EQ(o.ground->header.frame_id, in_sensor_frame ? frame : s.target_frame);
        }
        // Each output's pool made one message and recycled it ever since.
        const hfsd::OutputPools& pools = path.builders.pools;
        for (const std::size_t made :
             {pools.ground.made(), pools.obstacles.made(), pools.labels.made(), pools.labels_color.made(),
              pools.normals.made(), pools.grid.made(), pools.drop_edges.made(), pools.labelled.made(),
              pools.clusters_cloud.made(), pools.ground_indices.made(), pools.obstacle_indices.made()}) {
          EXPECT_EQ(made, 1U);
        }
        EXPECT_EQ(pools.ground.reused(), 5U);
        // The one exception the docs name: obstacle_clusters allocates its MarkerArray per
        // cloud. (Should this fail, the markers are recycled too: README and docs/ros.md then
        // say too little.)
        hfsd::WantedOutputs with_markers = want;
        with_markers.markers = true;
        path.run(c.first, s, c.sensor_to_base, with_markers);
        EXPECT_GT(path.run(c.second, s, c.sensor_to_base, with_markers), 0) << "obstacle_clusters allocated nothing";
        ASSERT_TRUE(path.out.markers);
        EXPECT_GT(path.out.markers->markers.size(), 1U);
        // A recycled message holds what a fresh one would: the same bytes on the wire.
        Path fresh(p);
        fresh.run(c.first, s, c.sensor_to_base, want);
        path.run(c.first, s, c.sensor_to_base, want);
        EXPECT_EQ(serialized(*path.out.ground), serialized(*fresh.out.ground));
        EXPECT_EQ(serialized(*path.out.obstacles), serialized(*fresh.out.obstacles));
        EXPECT_EQ(serialized(*path.out.labelled), serialized(*fresh.out.labelled));
        EXPECT_EQ(path.out.ground_indices->indices, fresh.out.ground_indices->indices);
      }
    }
  }
}

TEST(OutputPool, HeldMessagesAreNeverWrittenAgain) {
  const Clouds c = makeClouds("os0-128", "os_sensor");
  hfsd::Settings s = hfsd::settingsFrom(hfsd::NodeletParams());
  hfsd::Params p = s.params;
  p.sensor = sim::sensorSpec("os0-128").model;
  Path path(p);
  const hfsd::WantedOutputs want = allButMarkers();
  path.run(c.first, s, c.sensor_to_base, want);
  // A subscriber keeps the first cloud's messages (and deep copies to compare with).
  const hfsd::Outputs held = path.out;
  const PointCloud2 ground = *held.ground, obstacles = *held.obstacles, labelled = *held.labelled;
  const sensor_msgs::Image labels = *held.labels;
  const pcl_msgs::PointIndices indices = *held.ground_indices;
  std::set<const void*> later;
  for (int i = 0; i < 3 * static_cast<int>(hfsd::MessagePool<PointCloud2>::kSlots); ++i) {
    path.run(i % 2 ? c.second : c.first, s, c.sensor_to_base, want);  // ends on the second
    later.insert(path.out.ground.get());
    EXPECT_NE(path.out.ground.get(), held.ground.get());
    EXPECT_NE(path.out.obstacles.get(), held.obstacles.get());
    EXPECT_NE(path.out.labels.get(), held.labels.get());
    EXPECT_NE(path.out.labelled.get(), held.labelled.get());
    EXPECT_NE(path.out.ground_indices.get(), held.ground_indices.get());
  }
  EXPECT_EQ(later.size(), 1U) << "the messages nobody held were not recycled";
  EXPECT_NE(ground.width, path.out.ground->width) << "the clouds differ (else the check below proves nothing)";
  EXPECT_EQ(serialized(*held.ground), serialized(ground)) << "a held ground cloud was written";
  EXPECT_EQ(serialized(*held.obstacles), serialized(obstacles));
  EXPECT_EQ(serialized(*held.labelled), serialized(labelled));
  EXPECT_EQ(held.labels->data, labels.data);
  EXPECT_EQ(held.labels->header.stamp, labels.header.stamp);
  EXPECT_EQ(held.ground_indices->indices, indices.indices);
}

// The indices name the very points of ground/obstacles, in cloud order (row-major).
TEST(OutputPool, IndexOutputsNameTheGroundAndObstaclePoints) {
  for (const bool organized_input : {true, false}) {
    sim::SensorSpec spec = sim::sensorSpec("os0-128");
    spec.layout = organized_input ? sim::Layout::Organized : sim::Layout::Unorganized;
    PointCloud2 in = toMsg(
        sim::pack(sim::simulate(sim::makeScene("hall", 1), spec, sim::SimOptions()), sim::PointLayout::OusterRos48),
        "/os_sensor");
    hfsd::Settings s = hfsd::settingsFrom(hfsd::NodeletParams());
    s.output_in_sensor_frame = true;  // the outputs' bytes are the input's
    hfsd::Params p = s.params;
    p.sensor = spec.model;
    Path path(p);
    hfsd::WantedOutputs want;
    want.ground = want.obstacles = want.ground_indices = want.obstacle_indices = true;
    path.run(in, s, Eigen::Isometry3d::Identity(), want);
    const hfsd::Outputs& o = path.out;
    ASSERT_TRUE(o.ground_indices && o.obstacle_indices);
    EXPECT_FALSE(o.labels) << "built without a subscriber";
    EXPECT_EQ(o.ground_indices->header.frame_id, "/os_sensor") << "the input's header, as it came";
    EXPECT_EQ(o.ground_indices->header.stamp, in.header.stamp);
    EXPECT_EQ(o.obstacle_indices->header.seq, in.header.seq);
    const std::vector<std::uint8_t>& labels = path.detector.result().point_labels;
    for (const auto& [msg, cloud, label] : {std::tuple{o.ground_indices.get(), o.ground.get(), hfsd::kGround},
                                            std::tuple{o.obstacle_indices.get(), o.obstacles.get(), hfsd::kObstacle}}) {
      ASSERT_EQ(msg->indices.size(), cloud->width);
      ASSERT_GT(msg->indices.size(), 1000U);
      std::size_t k = 0;
      for (std::size_t i = 0; i < labels.size(); ++i) {
        if (label == hfsd::kGround ? !hfsd::isGround(labels[i]) : labels[i] != label) continue;  // ground: 1 and 3
        ASSERT_EQ(msg->indices[k], static_cast<std::int32_t>(i));
        const std::size_t r = i / in.width, col = i % in.width;
        ASSERT_EQ(0, std::memcmp(cloud->data.data() + k * cloud->point_step,
                                 in.data.data() + r * in.row_step + col * in.point_step, in.point_step))
            << "index " << i << " is not the output's point " << k;
        ++k;
      }
      EXPECT_EQ(k, msg->indices.size());
    }
    // Lazy: without a subscriber no index message is built.
    want.ground_indices = want.obstacle_indices = false;
    path.run(in, s, Eigen::Isometry3d::Identity(), want);
    EXPECT_TRUE(path.out.ground && !path.out.ground_indices && !path.out.obstacle_indices);
  }
}

}  // namespace
