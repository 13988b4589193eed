// The tf queue of hfsd/FreeSpaceNodelet (tf2_ros::MessageFilter): a cloud waiting for its
// transform holds no thread. This test executable is the manager (nodelet::Loader in-process,
// tf_filter.test sets ~num_worker_threads 1) holding the detector and a ticker nodelet that
// publishes from a wall timer. Clouds wait for a transform that does not exist yet: a detector
// that waited inside its callback (as a blocking lookupTransform does) would hold the worker
// thread and the ticker would stop (with more threads roscpp still runs one callback of a
// subscription at a time, so one free thread would hide the block); with the tf queue it goes on ticking (an
// event counted, not a rate), and every cloud is processed once its transform arrives.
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

TEST(TfFilter, CloudsWaitingForTfHoldNoThread) {
  int threads = 0;
  ros::param::param<int>("~num_worker_threads", threads, 0);
  ASSERT_EQ(threads, 1) << "tf_filter.test must set ~num_worker_threads 1";
  hfsd_test::DiagnosticsCatcher diag;
  // A cloud may wait 120 s for its transform: a nodelet that waited for it on the worker
  // thread would hold it for longer than any wait below.
  hfsd_test::setParams("/t_rate/hfsd", {{"tf_timeout", "120.0"}});
  ASSERT_TRUE(g_loader->load("/t_rate/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
  ASSERT_TRUE(g_loader->load("/t_rate/ticker", "hfsd_test/Ticker", {}, {}));
  boost::shared_ptr<TickerNodelet> ticker = g_ticker.lock();
  ASSERT_TRUE(ticker);
  struct Guard {
    std::function<void()> f;
    ~Guard() { f(); }
  } guard{[&] { ticker.reset(); }};  // the loader must destroy the ticker
  GroundCatcher ground("/t_rate/ground");
  ros::Publisher points = ros::NodeHandle().advertise<PointCloud2>("/t_rate/points", 10);
  ASSERT_TRUE(hfsd_test::waitFor([&] { return points.getNumSubscribers() > 0; }, kHung));

  // Four clouds whose transform does not exist yet.
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_rate";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  std::vector<ros::Time> fed;
  for (int k = 0; k < 4; ++k) {
    auto msg = boost::make_shared<PointCloud2>(cloud);
    msg->header.stamp = ros::Time::now();
    fed.push_back(msg->header.stamp);
    points.publish(msg);
    ASSERT_TRUE(diag.waitEquals("t_rate/hfsd: clouds", "clouds received", std::to_string(k + 1), kHung))
        << "cloud " << k << " was not received";
  }
  // While all four wait, the other nodelet's callbacks keep running on the one worker thread.
  const std::size_t c0 = ticker->published;
  EXPECT_TRUE(hfsd_test::waitFor([&] { return ticker->published >= c0 + 25; }, kHung))
      << "the other nodelet stalled while clouds waited for tf: a waiting cloud held a worker thread";
  EXPECT_EQ(ground.count(), 0U) << "a cloud came out before its transform existed";

  // The transform arrives: every cloud comes out, none is dropped.
  tf2_ros::StaticTransformBroadcaster tf;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0.5, 0.0, 1.8);
  geometry_msgs::TransformStamped ts = tf2::eigenToTransform(t);
  ts.header.stamp = ros::Time::now();
  ts.header.frame_id = "base_link";
  ts.child_frame_id = "sensor_rate";
  tf.sendTransform(ts);
  EXPECT_TRUE(hfsd_test::waitFor(
      [&] {
        for (const ros::Time& f : fed) {
          if (!ground.has(f)) return false;
        }
        return true;
      },
      kHung));
  std::size_t missing = 0;
  for (const ros::Time& f : fed) missing += !ground.has(f);
  EXPECT_EQ(missing, 0U) << "of " << fed.size() << " clouds, " << missing << " never came out";
  std::string value;
  EXPECT_TRUE(diag.waitEquals("t_rate/hfsd: clouds", "clouds processed", std::to_string(fed.size()), kHung, &value))
      << value;
  EXPECT_TRUE(diag.waitEquals("t_rate/hfsd: clouds", "dropped: tf", "0", kHung, &value)) << value;
  EXPECT_TRUE(diag.waitEquals("t_rate/hfsd: clouds", "dropped: tf queue full", "0", kHung, &value)) << value;
  guard.f();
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
