// A looping rosbag with use_sim_time (time_jump.test sets /use_sim_time): this process plays
// the bag itself, publishing /clock, a dynamic base_link -> sensor transform on /tf stamped
// with the simulated time, and clouds stamped likewise, into hfsd/FreeSpaceNodelet loaded
// in-process. Half-way the clock jumps back 1000 s (the bag loops). The nodelet must warn
// once, keep its diagnostics going and process the clouds of the new loop.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <nodelet/loader.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/transform_broadcaster.h>

#include "ros_test_util.hpp"
#include "test_clouds.hpp"

namespace {

using sensor_msgs::PointCloud2;

/// The bag: /clock advancing at real speed in 10 ms steps, /tf at 50 Hz.
class Player {
 public:
  explicit Player(double start) : t_(start) {
    ros::NodeHandle nh;
    clock_ = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
    thread_ = std::thread([this] { run(); });
  }
  ~Player() {
    stop_ = true;
    thread_.join();
  }
  void jumpTo(double t) {
    std::lock_guard<std::mutex> l(mutex_);
    t_ = t;
  }

 private:
  void run() {
    tf2_ros::TransformBroadcaster tf;
    int tick = 0;
    while (!stop_ && ros::ok()) {
      ros::Time now;
      {
        std::lock_guard<std::mutex> l(mutex_);
        t_ += 0.01;
        now = ros::Time(t_);
      }
      rosgraph_msgs::Clock c;
      c.clock = now;
      clock_.publish(c);
      if (tick++ % 2 == 0) {
        Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
        t.translation() = Eigen::Vector3d(0.5, 0.0, 1.8);
        geometry_msgs::TransformStamped ts = tf2::eigenToTransform(t);
        ts.header.stamp = now;
        ts.header.frame_id = "base_link";
        ts.child_frame_id = "sensor_loop";
        tf.sendTransform(ts);
      }
      ros::WallDuration(0.01).sleep();
    }
  }

  ros::Publisher clock_;
  std::mutex mutex_;
  double t_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(TimeJump, LoopingBagWarnsOnceAndRecovers) {
  ASSERT_TRUE(ros::Time::isSimTime()) << "time_jump.test must set /use_sim_time";
  hfsd_test::DiagnosticsCatcher diag;
  hfsd_test::LogCatcher log;
  Player player(2000.0);
  ASSERT_TRUE(hfsd_test::waitFor([] { return ros::Time::now().toSec() > 2000.0; }, 5.0)) << "no /clock";

  nodelet::Loader loader;
  hfsd_test::setParams("/t_time/hfsd", {{"tf_timeout", "0.5"}});
  ASSERT_TRUE(loader.load("/t_time/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
  std::mutex m;
  std::vector<ros::Time> stamps;  // of the ground outputs
  ros::Subscriber sub = ros::NodeHandle().subscribe<PointCloud2>(
      "/t_time/ground", 100, [&](const sensor_msgs::PointCloud2ConstPtr& g) {
        std::lock_guard<std::mutex> l(m);
        stamps.push_back(g->header.stamp);
      });
  ros::Publisher points = ros::NodeHandle().advertise<PointCloud2>("/t_time/points", 1);
  ASSERT_TRUE(hfsd_test::waitFor([&] { return points.getNumSubscribers() > 0; }, 5.0));
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_loop";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  // Clouds at 20 Hz stamped with the bag's time until `n` outputs stamped in [lo, hi) came.
  const auto play = [&](double lo, double hi, std::size_t n) {
    return hfsd_test::waitFor(
        [&] {
          auto msg = boost::make_shared<PointCloud2>(cloud);
          msg->header.stamp = ros::Time::now();
          points.publish(msg);
          ros::WallDuration(0.05).sleep();
          std::lock_guard<std::mutex> l(m);
          return static_cast<std::size_t>(std::count_if(stamps.begin(), stamps.end(), [&](const ros::Time& t) {
                   return t.toSec() >= lo && t.toSec() < hi;
                 })) >= n;
        },
        20.0);
  };
  ASSERT_TRUE(play(2000.0, 3000.0, 10)) << "no output before the jump";

  player.jumpTo(1000.0);  // the bag loops
  ASSERT_TRUE(play(1000.0, 1500.0, 10)) << "the nodelet did not recover after ros::Time jumped back";
  EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::WARN, "jumped back"));
  EXPECT_EQ(log.count(rosgraph_msgs::Log::WARN, "ros::Time jumped back"), 1U) << "one jump, one warning";
  // Diagnostics go on after the jump (and count it); the loop cost at most a cloud or two.
  // The waits are generous: under ASan on a busy machine a diagnostics period can take long.
  constexpr double kDiagWait = 20.0;
  std::string value;
  EXPECT_TRUE(diag.waitEquals("t_time/hfsd: clouds", "time jumps back", "1", kDiagWait, &value)) << value;
  EXPECT_TRUE(diag.waitValue("t_time/hfsd: clouds", "dropped: tf", [](const std::string& v) { return std::stoi(v) <= 2; },
                             kDiagWait, &value))
      << value << " clouds dropped for tf";
  std::printf("time jump: %s clouds dropped for tf around the jump\n", value.c_str());
  EXPECT_TRUE(diag.waitEquals("t_time/hfsd: clouds", "dropped: malformed", "0", kDiagWait, &value)) << value;
  loader.unload("/t_time/hfsd");
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_time_jump");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);  // /clock and the test subscribers
  spinner.start();
  const int result = RUN_ALL_TESTS();
  spinner.stop();
  ros::shutdown();
  return result;
}
