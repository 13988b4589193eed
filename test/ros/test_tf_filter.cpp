// The tf queue of hfsd/FreeSpaceNodelet (tf2_ros::MessageFilter): a cloud waiting for its
// transform holds no thread. This test executable is the manager (nodelet::Loader in-process,
// tf_filter.test sets ~num_worker_threads 2) holding the detector and a ticker nodelet that
// publishes at 50 Hz from a wall timer. tf comes 0.3 s late: every cloud waits 0.3 s for it.
// A detector that waits inside its callback (as a blocking lookupTransform does) takes a
// worker thread for that long and the ticker loses ticks; with the tf queue the ticker keeps
// its rate and every cloud is processed once its transform is there.
#include <atomic>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nodelet/loader.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_loader.hpp>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>

#include "ros_test_util.hpp"
#include "test_clouds.hpp"

namespace {

using sensor_msgs::PointCloud2;
constexpr double kHung = 60.0;  // wall seconds: ends a hung test only

/// Publishes a std_msgs/Header on `ticks` at 50 Hz from a wall timer on its own callback
/// queue, counting what it published.
class TickerNodelet : public nodelet::Nodelet {
 public:
  std::atomic<std::size_t> published{0};

 private:
  void onInit() override {
    pub_ = getNodeHandle().advertise<std_msgs::Header>("ticks", 100);
    timer_ = getNodeHandle().createWallTimer(ros::WallDuration(0.02), [this](const ros::WallTimerEvent&) {
      std_msgs::Header h;
      h.seq = static_cast<std::uint32_t>(published.load());
      pub_.publish(h);
      ++published;
    });
  }
  ros::Publisher pub_;
  ros::WallTimer timer_;
};

pluginlib::ClassLoader<nodelet::Nodelet>* g_plugins = nullptr;
boost::weak_ptr<TickerNodelet> g_ticker;

boost::shared_ptr<nodelet::Nodelet> createInstance(const std::string& type) {
  if (type == "hfsd_test/Ticker") {
    auto t = boost::make_shared<TickerNodelet>();
    g_ticker = t;
    return t;
  }
  return g_plugins->createInstance(type);
}

/// Ground outputs by stamp.
class GroundCatcher {
 public:
  explicit GroundCatcher(const std::string& topic) {
    sub_ = ros::NodeHandle().subscribe<PointCloud2>(topic, 1000, [this](const sensor_msgs::PointCloud2ConstPtr& m) {
      std::lock_guard<std::mutex> l(mutex_);
      stamps_.insert(m->header.stamp);
    });
  }
  bool has(const ros::Time& t) {
    std::lock_guard<std::mutex> l(mutex_);
    return stamps_.count(t) > 0;
  }
  std::size_t count() {
    std::lock_guard<std::mutex> l(mutex_);
    return stamps_.size();
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::set<ros::Time> stamps_;
};

nodelet::Loader* g_loader = nullptr;

TEST(TfFilter, LateTfBlocksNoThreadOtherNodeletKeepsItsRate) {
  int threads = 0;
  ros::param::param<int>("~num_worker_threads", threads, 0);
  ASSERT_EQ(threads, 2) << "tf_filter.test must set ~num_worker_threads 2";
  hfsd_test::DiagnosticsCatcher diag;
  // Generous: a cloud may wait 5 s; its transform comes after 0.3 s.
  hfsd_test::setParams("/t_rate/hfsd", {{"tf_timeout", "5.0"}});
  ASSERT_TRUE(g_loader->load("/t_rate/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
  ASSERT_TRUE(g_loader->load("/t_rate/ticker", "hfsd_test/Ticker", {}, {}));
  boost::shared_ptr<TickerNodelet> ticker = g_ticker.lock();
  ASSERT_TRUE(ticker);
  GroundCatcher ground("/t_rate/ground");
  ros::Publisher points = ros::NodeHandle().advertise<PointCloud2>("/t_rate/points", 10);
  ASSERT_TRUE(hfsd_test::waitFor([&] { return points.getNumSubscribers() > 0; }, kHung));

  // tf, 0.3 s late: at 50 Hz, base_link -> sensor_rate stamped 0.3 s ago.
  std::atomic<bool> stop{false};
  std::thread tf_thread([&] {
    tf2_ros::TransformBroadcaster tf;
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(0.5, 0.0, 1.8);
    while (!stop && ros::ok()) {
      geometry_msgs::TransformStamped ts = tf2::eigenToTransform(t);
      ts.header.stamp = ros::Time::now() - ros::Duration(0.3);
      ts.header.frame_id = "base_link";
      ts.child_frame_id = "sensor_rate";
      tf.sendTransform(ts);
      ros::WallDuration(0.02).sleep();
    }
  });
  // Clouds at 10 Hz stamped now: each waits 0.3 s for its transform.
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_rate";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  std::mutex m;
  std::vector<ros::Time> fed;
  std::atomic<bool> feeding{true};
  std::thread feeder([&] {
    while (feeding && ros::ok()) {
      auto msg = boost::make_shared<PointCloud2>(cloud);
      msg->header.stamp = ros::Time::now();
      {
        std::lock_guard<std::mutex> l(m);
        fed.push_back(msg->header.stamp);
      }
      points.publish(msg);
      ros::WallDuration(0.1).sleep();
    }
  });
  // Threads end (and the ticker is let go) however the test leaves.
  struct Guard {
    std::function<void()> f;
    ~Guard() { f(); }
  } guard{[&] {
    feeding = false;
    stop = true;
    if (feeder.joinable()) feeder.join();
    if (tf_thread.joinable()) tf_thread.join();
    ticker.reset();
  }};
  // Steady state first: the first cloud came out (after its transform).
  ASSERT_TRUE(hfsd_test::waitFor([&] { return ground.count() > 0; }, kHung)) << "no cloud was processed";
  const std::size_t c0 = ticker->published;
  const ros::WallTime t0 = ros::WallTime::now();
  ros::WallDuration(4.0).sleep();
  const std::size_t c1 = ticker->published;
  const double dt = (ros::WallTime::now() - t0).toSec();
  feeding = false;
  if (feeder.joinable()) feeder.join();
  ros::WallDuration(0.5).sleep();  // the last cloud's transform comes 0.3 s after it
  const double rate = static_cast<double>(c1 - c0) / dt;
  std::printf("ticker: %zu ticks in %.2f s = %.1f Hz while clouds waited 0.3 s for tf\n", c1 - c0, dt, rate);
  EXPECT_GE(rate, 45.0) << "the other nodelet lost its rate: a waiting cloud held a worker thread";

  // Every cloud fed comes out once its transform is there (tf goes on), none is dropped.
  std::vector<ros::Time> all;
  {
    std::lock_guard<std::mutex> l(m);
    all = fed;
  }
  ASSERT_GE(all.size(), 30U) << "the feeder did not run";
  EXPECT_TRUE(hfsd_test::waitFor(
      [&] {
        for (const ros::Time& t : all) {
          if (!ground.has(t)) return false;
        }
        return true;
      },
      kHung));
  std::size_t missing = 0;
  for (const ros::Time& t : all) missing += !ground.has(t);
  EXPECT_EQ(missing, 0U) << "of " << all.size() << " clouds, " << missing << " never came out";
  std::string value;
  EXPECT_TRUE(diag.waitEquals("t_rate/hfsd: clouds", "clouds processed", std::to_string(all.size()), kHung, &value))
      << value;
  EXPECT_TRUE(diag.waitEquals("t_rate/hfsd: clouds", "dropped: tf", "0", kHung, &value)) << value;
  EXPECT_TRUE(diag.waitEquals("t_rate/hfsd: clouds", "dropped: tf queue full", "0", kHung, &value)) << value;
  guard.f();  // the loader must destroy the ticker (its timer lives on the loader's queues)
  EXPECT_TRUE(g_loader->unload("/t_rate/ticker"));
  EXPECT_TRUE(g_loader->unload("/t_rate/hfsd"));
}

// The queue is bounded: with tf_queue_size 3, eight clouds waiting for a transform leave the
// newest three; the five oldest are dropped (counted as "tf queue full", warned) and the
// three come out once the transform arrives.
TEST(TfFilter, FullQueueDropsTheOldestCountedAndKeepsTheNewest) {
  hfsd_test::DiagnosticsCatcher diag;
  hfsd_test::LogCatcher log;
  hfsd_test::setParams("/t_full/hfsd", {{"tf_timeout", "60.0"}, {"tf_queue_size", "3"}, {"queue_size", "100"}});
  ASSERT_TRUE(g_loader->load("/t_full/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
  GroundCatcher ground("/t_full/ground");
  ros::Publisher points = ros::NodeHandle().advertise<PointCloud2>("/t_full/points", 100);
  ASSERT_TRUE(hfsd_test::waitFor([&] { return points.getNumSubscribers() > 0; }, kHung));
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_full";  // no transform yet
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  std::vector<ros::Time> stamps;
  for (int k = 0; k < 8; ++k) {
    auto msg = boost::make_shared<PointCloud2>(cloud);
    msg->header.stamp = ros::Time(3000 + k, 0);
    stamps.push_back(msg->header.stamp);
    points.publish(msg);
  }
  std::string value;
  ASSERT_TRUE(diag.waitEquals("t_full/hfsd: clouds", "clouds received", "8", kHung, &value)) << value;
  EXPECT_TRUE(diag.waitEquals("t_full/hfsd: clouds", "dropped: tf queue full", "5", kHung, &value)) << value;
  EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::WARN, "the tf queue is full (tf_queue_size 3", kHung));
  EXPECT_EQ(ground.count(), 0U) << "a cloud came out without its transform";

  tf2_ros::StaticTransformBroadcaster tf;
  geometry_msgs::TransformStamped ts = tf2::eigenToTransform(Eigen::Isometry3d(Eigen::Translation3d(0.5, 0.0, 1.8)));
  ts.header.stamp = ros::Time::now();
  ts.header.frame_id = "base_link";
  ts.child_frame_id = "sensor_full";
  tf.sendTransform(ts);
  for (int k = 5; k < 8; ++k) EXPECT_TRUE(hfsd_test::waitFor([&] { return ground.has(stamps[k]); }, kHung)) << k;
  // One more cloud (its transform is there now): processed after the three were released.
  auto next = boost::make_shared<PointCloud2>(cloud);
  next->header.stamp = ros::Time(3100, 0);
  points.publish(next);
  EXPECT_TRUE(hfsd_test::waitFor([&] { return ground.has(next->header.stamp); }, kHung));
  for (int k = 0; k < 5; ++k) EXPECT_FALSE(ground.has(stamps[k])) << "cloud " << k << " was dropped, yet came out";
  EXPECT_TRUE(diag.waitEquals("t_full/hfsd: clouds", "clouds processed", "4", kHung, &value)) << value;
  EXPECT_TRUE(diag.waitEquals("t_full/hfsd: clouds", "dropped: tf", "0", kHung, &value)) << value;
  EXPECT_TRUE(g_loader->unload("/t_full/hfsd"));
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_tf_filter");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);  // test subscribers' callbacks
  spinner.start();
  int result = 1;
  {
    pluginlib::ClassLoader<nodelet::Nodelet> plugins("nodelet", "nodelet::Nodelet");
    g_plugins = &plugins;
    const boost::function<boost::shared_ptr<nodelet::Nodelet>(const std::string&)> create(&createInstance);
    nodelet::Loader loader(create);  // reads ~num_worker_threads
    g_loader = &loader;
    result = RUN_ALL_TESTS();
    loader.clear();
    g_loader = nullptr;
  }
  spinner.stop();
  ros::shutdown();
  return result;
}
