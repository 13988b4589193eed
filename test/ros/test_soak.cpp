// Soak (issue 7): the manager is this test process (nodelet::Loader in-process, so VmRSS of
// /proc/self/status is the manager's resident memory). soak.test sets ~num_worker_threads 4.
//  1. 10,000 clouds (a 32 x 512 scan) through one instance, each published as soon as the
//     previous one came out, every output subscribed: no drop, no error, RSS growth < 2 MiB
//     after warm-up.
//  2. 100 load / unload cycles of the nodelet, each one processing a cloud: no crash, no leak.
//  3. Two instances in the 4-thread manager, fed concurrently while one of them is
//     reconfigured 20 times (each acknowledged and checked on the next cloud): every cloud
//     processed right, none dropped.
// Counts are parameters (~clouds, ~cycles, ~mt_clouds; soak.test takes them from
// $HFSD_SOAK_CLOUDS etc.) so a slow build (the sanitize pass) can run fewer.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include <dynamic_reconfigure/Reconfigure.h>
#include <gtest/gtest.h>
#include <nodelet/loader.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include "hfsd/free_space_detector.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros_test_util.hpp"
#include "test_clouds.hpp"

namespace {

using sensor_msgs::PointCloud2;
using sensor_msgs::PointCloud2ConstPtr;

#if defined(__SANITIZE_ADDRESS__)
// ASan keeps freed memory in quarantine (up to 256 MB) and maps shadow memory as it goes:
// resident memory grows by design. LeakSanitizer checks for leaks at exit instead.
constexpr bool kRssMeaningful = false;
#else
constexpr bool kRssMeaningful = true;
#endif

/// Resident memory must not grow by 2 MiB or more (not checked under ASan, see above).
void expectBoundedGrowth(long kib, const char* what) {
  if (kRssMeaningful) {
    EXPECT_LT(kib, 2048) << what << ": resident memory grew by " << kib << " KiB";
  } else {
    std::printf("%s: RSS growth %ld KiB not checked under ASan (quarantine)\n", what, kib);
  }
}

nodelet::Loader* g_loader = nullptr;
int g_clouds = 10000, g_cycles = 100, g_mt_clouds = 1000;

/// Counts the messages of a topic and remembers the newest stamp and width; stores nothing.
template <typename M>
class Counter {
 public:
  explicit Counter(const std::string& topic) {
    sub_ = ros::NodeHandle().subscribe<M>(topic, 10, [this](const boost::shared_ptr<const M>& m) {
      {
        std::lock_guard<std::mutex> l(mutex_);
        ++count_;
        last_ = m->header.stamp;
        width_ = m->width;
      }
      cv_.notify_all();
    });
  }
  /// Waits until the message stamped `stamp` came (wall seconds).
  bool waitStamp(const ros::Time& stamp, double seconds) {
    std::unique_lock<std::mutex> l(mutex_);
    return cv_.wait_for(l, std::chrono::duration<double>(seconds), [&] { return last_ == stamp; });
  }
  std::size_t count() {
    std::lock_guard<std::mutex> l(mutex_);
    return count_;
  }
  std::uint32_t width() {
    std::lock_guard<std::mutex> l(mutex_);
    return width_;
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::size_t count_ = 0;
  ros::Time last_;
  std::uint32_t width_ = 0;
};

ros::Time stampOf(std::uint32_t k) { return ros::Time(100000 + k / 1000, (k % 1000) * 1000000U); }

/// Wall seconds a wait may last before the test counts as hung: a failure guard only, nothing
/// measures speed by it (a cloud takes milliseconds, under ASan tens of them).
constexpr double kHung = 120.0;

/// Publishes `cloud` stamped k and waits for its ground output.
bool roundTrip(ros::Publisher& pub, const PointCloud2& cloud, Counter<PointCloud2>& ground, std::uint32_t k,
               double seconds = kHung) {
  auto m = boost::make_shared<PointCloud2>(cloud);
  m->header.stamp = stampOf(k);
  pub.publish(m);
  return ground.waitStamp(m->header.stamp, seconds);
}

std::size_t coreGround(const PointCloud2& cloud, const Eigen::Isometry3d& t, float max_range = 300.0F) {
  hfsd::Params p;
  p.max_range = max_range;
  hfsd::FreeSpaceDetector d(p);
  return d.detect(hfsd::ros_conversion::viewOf(cloud), t.cast<float>()).n_ground;
}

Eigen::Isometry3d mount(double height) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0.3, 0.0, height);
  return t;
}

void expectNoDrops(hfsd_test::DiagnosticsCatcher& diag, const std::string& status, std::size_t processed) {
  std::string v;
  EXPECT_TRUE(diag.waitEquals(status, "clouds processed", std::to_string(processed), 30.0, &v)) << status << ": " << v;
  for (const char* key : {"dropped: tf", "dropped: malformed", "dropped: exception"}) {
    EXPECT_TRUE(diag.waitEquals(status, key, "0", 30.0, &v)) << status << " " << key << ": " << v;
  }
}

TEST(Soak, CloudsInLockstepNoDropNoGrowth) {
  hfsd_test::DiagnosticsCatcher diag;
  hfsd_test::setParams("/soak/hfsd", {{"tf_timeout", "1.0"}});
  ASSERT_TRUE(g_loader->load("/soak/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
  Counter<PointCloud2> ground("/soak/ground"), obstacles("/soak/obstacles");
  Counter<sensor_msgs::Image> labels("/soak/labels"), color("/soak/labels_color"), normals("/soak/normals");
  ros::Publisher pub = ros::NodeHandle().advertise<PointCloud2>("/soak/points", 1);
  ASSERT_TRUE(hfsd_test::waitFor([&] { return pub.getNumSubscribers() > 0; }, 30.0));
  hfsd_test::ScanOptions o;
  o.rows = 32;
  o.cols = 512;
  o.frame_id = "sensor_soak";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  const std::size_t expected_ground = coreGround(cloud, mount(1.8));

  const std::uint32_t warmup = kRssMeaningful ? 2000 : 100, n = static_cast<std::uint32_t>(g_clouds);
  std::uint32_t k = 0;
  for (; k < warmup; ++k) ASSERT_TRUE(roundTrip(pub, cloud, ground, k)) << "cloud " << k;
  const long rss_warm = hfsd_test::residentKiB();
  long rss_max = rss_warm;
  const ros::WallTime t0 = ros::WallTime::now();
  std::string trajectory;  // VmRSS every 2000 clouds
  for (; k < warmup + n; ++k) {
    ASSERT_TRUE(roundTrip(pub, cloud, ground, k)) << "cloud " << k << " did not come out";
    if (k % 500 == 0) rss_max = std::max(rss_max, hfsd_test::residentKiB());
    if ((k - warmup) % 2000 == 1999) trajectory += " " + std::to_string(hfsd_test::residentKiB());
  }
  const double seconds = (ros::WallTime::now() - t0).toSec();
  const long rss_end = hfsd_test::residentKiB();
  rss_max = std::max(rss_max, rss_end);
  ASSERT_TRUE(hfsd_test::waitFor([&] { return normals.count() == warmup + n && color.count() == warmup + n; }, 30.0));
  std::printf(
      "soak: %u clouds (%u x %u) after %u warm-up in %.1f s (%.0f clouds/s); VmRSS %ld KiB after warm-up, "
      "%ld KiB at the end (growth %ld KiB, peak %ld KiB)\n",
      n, cloud.height, cloud.width, warmup, seconds, n / seconds, rss_warm, rss_end, rss_end - rss_warm, rss_max);
  std::printf("soak: VmRSS (KiB) every 2000 clouds:%s\n", trajectory.c_str());
  expectBoundedGrowth(rss_end - rss_warm, "soak");
  EXPECT_EQ(ground.count(), warmup + n);
  EXPECT_EQ(obstacles.count(), warmup + n);
  EXPECT_EQ(labels.count(), warmup + n);
  EXPECT_EQ(ground.width(), expected_ground);
  expectNoDrops(diag, "soak/hfsd: clouds", warmup + n);
  std::string v;
  EXPECT_TRUE(diag.waitEquals("soak/hfsd: clouds", "clouds received", std::to_string(warmup + n), 30.0, &v)) << v;
  EXPECT_TRUE(g_loader->unload("/soak/hfsd"));
}

TEST(Soak, HundredLoadUnloadCyclesInOneManager) {
  Counter<PointCloud2> ground("/cycle/ground");
  ros::Publisher pub = ros::NodeHandle().advertise<PointCloud2>("/cycle/points", 1);
  hfsd_test::ScanOptions o;
  o.rows = 32;
  o.cols = 512;
  o.frame_id = "sensor_soak";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  const std::size_t expected_ground = coreGround(cloud, mount(1.8));
  long rss_10 = 0;
  const int n = g_cycles;
  for (int c = 0; c < n; ++c) {
    SCOPED_TRACE("cycle " + std::to_string(c));
    hfsd_test::setParams("/cycle/hfsd", {{"tf_timeout", "1.0"}, {"method", c % 2 ? "paper" : "local"}});
    ASSERT_TRUE(g_loader->load("/cycle/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
    ASSERT_TRUE(hfsd_test::waitFor([&] { return pub.getNumSubscribers() > 0; }, 30.0)) << "not subscribed";
    // Published until it comes out: the first may go out before the link is up.
    const std::uint32_t k = static_cast<std::uint32_t>(c);
    // Retried every 0.5 s (not a limit on the cloud): the first may go out before the link is up.
    ASSERT_TRUE(hfsd_test::waitFor([&] { return roundTrip(pub, cloud, ground, k, 0.5); }, kHung));
    if (c % 2 == 0) {
      EXPECT_EQ(ground.width(), expected_ground);
    }
    ASSERT_TRUE(g_loader->unload("/cycle/hfsd"));
    EXPECT_TRUE(g_loader->listLoadedNodelets().empty());
    ASSERT_TRUE(hfsd_test::waitFor([&] { return pub.getNumSubscribers() == 0; }, 30.0)) << "still subscribed";
    if (c == 9) rss_10 = hfsd_test::residentKiB();
  }
  const long rss_end = hfsd_test::residentKiB();
  std::printf(
      "cycles: %d load/unload cycles, each processing a cloud; VmRSS %ld KiB after 10, %ld KiB after %d "
      "(growth %ld KiB)\n",
      n, rss_10, rss_end, n, rss_end - rss_10);
  expectBoundedGrowth(rss_end - rss_10, "cycles");
}

/// Sets max_range of `node` and returns whether the server acknowledged exactly that value.
bool reconfigureMaxRange(const std::string& node, double max_range) {
  dynamic_reconfigure::Reconfigure srv;
  dynamic_reconfigure::DoubleParameter p;
  p.name = "max_range";
  p.value = max_range;
  srv.request.config.doubles.push_back(p);
  if (!ros::service::call(node + "/set_parameters", srv)) return false;
  for (const auto& d : srv.response.config.doubles) {
    if (d.name == "max_range") return d.value == max_range;
  }
  return false;
}

// Reconfiguration is driven, not timed: a fixed number of reconfigurations, each one
// acknowledged by the server and each one followed by outputs of clouds published after the
// acknowledgement, while both instances are fed all along (the feeders stop only after the
// last reconfiguration). Nothing depends on how many of either fit into some time.
TEST(Soak, FourThreadManagerTwoInstancesUnderReconfiguration) {
  int threads = 0;
  ros::param::param<int>("~num_worker_threads", threads, 0);
  ASSERT_EQ(threads, 4) << "soak.test must set ~num_worker_threads 4";
  hfsd_test::DiagnosticsCatcher diag;
  for (const char* ns : {"/mt/a", "/mt/b"}) {
    hfsd_test::setParams(std::string(ns) + "/hfsd", {{"tf_timeout", "1.0"}});
    ASSERT_TRUE(g_loader->load(std::string(ns) + "/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
  }
  hfsd_test::ScanOptions o;
  o.rows = 32;
  o.cols = 512;
  o.frame_id = "sensor_soak";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  // a is reconfigured between max_range 20 m and 10 m all along: its outputs must be one of the two.
  const std::size_t a20 = coreGround(cloud, mount(1.8), 20.0F), a10 = coreGround(cloud, mount(1.8), 10.0F);
  const std::size_t b_expected = coreGround(cloud, mount(1.8));
  ASSERT_NE(a20, a10) << "the scene does not tell the two settings apart";
  ASSERT_NE(a20, b_expected) << "the scene does not tell 20 m from the default";
  ASSERT_NE(a10, b_expected) << "the scene does not tell 10 m from the default";
  // The first setting is in place before a single cloud goes in: no output at the default.
  ASSERT_TRUE(ros::service::waitForService("/mt/a/hfsd/set_parameters", 30000));
  ASSERT_TRUE(reconfigureMaxRange("/mt/a/hfsd", 20.0)) << "the first reconfiguration was not acknowledged";

  constexpr int kReconfigurations = 20;
  std::atomic<bool> done{false};
  std::mutex m;
  std::condition_variable cv;
  std::map<ros::Time, std::uint32_t> a_width;  // a's ground width by stamp
  std::atomic<std::size_t> wrong{0}, lost{0};
  std::atomic<std::uint32_t> started_a{0}, fed_a{0}, fed_b{0};  // started: publishing began
  ros::Subscriber check_a =
      ros::NodeHandle().subscribe<PointCloud2>("/mt/a/ground", 10, [&](const PointCloud2ConstPtr& g) {
        if (g->width != a20 && g->width != a10) ++wrong;
        {
          std::lock_guard<std::mutex> l(m);
          a_width[g->header.stamp] = g->width;
        }
        cv.notify_all();
      });
  ros::Subscriber check_b =
      ros::NodeHandle().subscribe<PointCloud2>("/mt/b/ground", 10, [&](const PointCloud2ConstPtr& g) {
        if (g->width != b_expected) ++wrong;
      });
  const auto feed = [&](const std::string& ns, std::atomic<std::uint32_t>* started, std::atomic<std::uint32_t>& fed) {
    Counter<PointCloud2> ground(ns + "/ground");
    ros::Publisher pub = ros::NodeHandle().advertise<PointCloud2>(ns + "/points", 1);
    if (!hfsd_test::waitFor([&] { return pub.getNumSubscribers() > 0; }, kHung)) {
      ++lost;
      cv.notify_all();
      return;
    }
    // Each cloud in lockstep (published when the previous one came out), at least mt_clouds of
    // them and on until the reconfigurations are over.
    for (std::uint32_t k = 0; !done || k < static_cast<std::uint32_t>(g_mt_clouds); ++k) {
      if (started) ++*started;  // before the publish: a cloud counted after an ack went out after it
      if (!roundTrip(pub, cloud, ground, k, kHung)) {
        ++lost;
        cv.notify_all();
        return;
      }
      ++fed;
    }
  };
  int acknowledged = 1;  // the first one above
  std::size_t checked_at10 = 0, checked_at20 = 0;
  std::thread ta(feed, "/mt/a", &started_a, std::ref(fed_a)), tb(feed, "/mt/b", nullptr, std::ref(fed_b));
  for (int k = 1; k <= kReconfigurations && lost == 0; ++k) {
    const bool at10 = k % 2 == 1;
    if (!reconfigureMaxRange("/mt/a/hfsd", at10 ? 10.0 : 20.0)) break;
    ++acknowledged;
    // Cloud number `first` of a was published after the acknowledgement: it must show the new value.
    const std::uint32_t first = started_a.load();
    const ros::Time stamp = stampOf(first);
    std::unique_lock<std::mutex> l(m);
    if (!cv.wait_for(l, std::chrono::duration<double>(kHung), [&] { return a_width.count(stamp) > 0 || lost > 0; }) ||
        lost > 0) {
      ADD_FAILURE() << "no output of a after reconfiguration " << k;
      break;
    }
    EXPECT_EQ(a_width[stamp], at10 ? a10 : a20)
        << "reconfiguration " << k << " (max_range " << (at10 ? 10 : 20) << ") did not take effect on the next cloud";
    ++(at10 ? checked_at10 : checked_at20);
  }
  done = true;
  ta.join();
  tb.join();
  std::printf(
      "mt: %u clouds into a, %u into b, in a %d-thread manager; %d acknowledged reconfigurations of a "
      "meanwhile, %zu + %zu of them checked on the next cloud\n",
      fed_a.load(), fed_b.load(), threads, acknowledged, checked_at10, checked_at20);
  EXPECT_EQ(acknowledged, kReconfigurations + 1) << "reconfigurations acknowledged";
  EXPECT_EQ(checked_at10 + checked_at20, static_cast<std::size_t>(kReconfigurations));
  EXPECT_EQ(lost, 0U) << "clouds without output";
  EXPECT_EQ(wrong, 0U) << "outputs that match neither setting";
  EXPECT_GE(fed_a.load(), static_cast<std::uint32_t>(g_mt_clouds));
  EXPECT_GE(fed_b.load(), static_cast<std::uint32_t>(g_mt_clouds));
  expectNoDrops(diag, "mt/a/hfsd: clouds", fed_a.load());
  expectNoDrops(diag, "mt/b/hfsd: clouds", fed_b.load());
  EXPECT_TRUE(g_loader->unload("/mt/a/hfsd"));
  EXPECT_TRUE(g_loader->unload("/mt/b/hfsd"));
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_soak");
  ros::NodeHandle nh, pnh("~");
  pnh.param("clouds", g_clouds, g_clouds);
  pnh.param("cycles", g_cycles, g_cycles);
  pnh.param("mt_clouds", g_mt_clouds, g_mt_clouds);
  ros::AsyncSpinner spinner(2);  // test subscribers
  spinner.start();
  int result = 1;
  {
    tf2_ros::StaticTransformBroadcaster tf;
    geometry_msgs::TransformStamped ts = tf2::eigenToTransform(mount(1.8));
    ts.header.stamp = ros::Time::now();
    ts.header.frame_id = "base_link";
    ts.child_frame_id = "sensor_soak";
    tf.sendTransform(ts);
    nodelet::Loader loader;  // reads ~num_worker_threads
    g_loader = &loader;
    result = RUN_ALL_TESTS();
    loader.clear();
    g_loader = nullptr;
  }
  spinner.stop();
  ros::shutdown();
  return result;
}
