// A looping rosbag with use_sim_time (time_jump.test sets /use_sim_time): this process plays
// the bag itself, publishing /clock, a dynamic base_link -> sensor transform on /tf stamped
// with the simulated time, and clouds stamped likewise, into hfsd/FreeSpaceNodelet loaded
// in-process. Half-way the clock jumps back 1000 s (the bag loops). The nodelet must warn
// once, keep its diagnostics going and process the clouds of the new loop. The jump is
// driven, not timed: no cloud is in flight when the clock jumps, and clouds go in again once
// tf2_ros's listener has cleared its buffer ("Detected jump back in time"); from then on no
// cloud may be lost.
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
  /// Stops /tf (the clock goes on); returns the stamp of the last transform sent.
  ros::Time pauseTf() {
    std::lock_guard<std::mutex> l(mutex_);
    tf_paused_ = true;
    return last_tf_;
  }
  /// Sets the clock to `t` and sends /tf again.
  void jumpTo(double t) {
    std::lock_guard<std::mutex> l(mutex_);
    t_ = t;
    tf_paused_ = false;
  }

 private:
  void run() {
    tf2_ros::TransformBroadcaster tf;
    int tick = 0;
    while (!stop_ && ros::ok()) {
      {
        std::lock_guard<std::mutex> l(mutex_);  // held while publishing: pauseTf() means paused
        t_ += 0.01;
        const ros::Time now(t_);
        rosgraph_msgs::Clock c;
        c.clock = now;
        clock_.publish(c);
        if (tick++ % 2 == 0 && !tf_paused_) {
          Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
          t.translation() = Eigen::Vector3d(0.5, 0.0, 1.8);
          geometry_msgs::TransformStamped ts = tf2::eigenToTransform(t);
          ts.header.stamp = now;
          ts.header.frame_id = "base_link";
          ts.child_frame_id = "sensor_loop";
          tf.sendTransform(ts);
          last_tf_ = now;
        }
      }
      ros::WallDuration(0.01).sleep();  // the simulated clock's tick (it is the clock source), not a wait
    }
  }

  ros::Publisher clock_;
  std::mutex mutex_;
  double t_;
  bool tf_paused_ = false;
  ros::Time last_tf_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(TimeJump, LoopingBagWarnsOnceAndRecovers) {
  ASSERT_TRUE(ros::Time::isSimTime()) << "time_jump.test must set /use_sim_time";
  hfsd_test::DiagnosticsCatcher diag;
  hfsd_test::LogCatcher log;
  Player player(2000.0);
  constexpr double kHung = 60.0;  // wall seconds: ends a hung test only
  ASSERT_TRUE(hfsd_test::waitFor([] { return ros::Time::now().toSec() > 2000.0; }, kHung)) << "no /clock";

  nodelet::Loader loader;
  // Generous (simulated seconds): a cloud waits for its transform however slowly tf comes.
  hfsd_test::setParams("/t_time/hfsd", {{"tf_timeout", "30.0"}});
  ASSERT_TRUE(loader.load("/t_time/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
  std::mutex m;
  std::vector<ros::Time> stamps;  // of the ground outputs
  ros::Subscriber sub =
      ros::NodeHandle().subscribe<PointCloud2>("/t_time/ground", 100, [&](const sensor_msgs::PointCloud2ConstPtr& g) {
        std::lock_guard<std::mutex> l(m);
        stamps.push_back(g->header.stamp);
      });
  ros::Publisher points = ros::NodeHandle().advertise<PointCloud2>("/t_time/points", 1);
  ASSERT_TRUE(hfsd_test::waitFor([&] { return points.getNumSubscribers() > 0; }, kHung));
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_loop";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  // Publishes a cloud stamped `stamp` and waits for its output: one output per cloud, in order,
  // so the cloud came out when the outputs number the clouds published.
  std::size_t published = 0;
  const auto roundTrip = [&](const ros::Time& stamp) {
    auto msg = boost::make_shared<PointCloud2>(cloud);
    msg->header.stamp = stamp;
    points.publish(msg);
    ++published;
    return hfsd_test::waitFor(
        [&] {
          std::lock_guard<std::mutex> l(m);
          return stamps.size() >= published && stamps.back() == stamp;
        },
        kHung);
  };
  // `n` clouds stamped with the bag's time, in lockstep; true when all came out in [lo, hi).
  const auto play = [&](double lo, double hi, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k) {
      const ros::Time stamp = ros::Time::now();
      if (stamp.toSec() < lo || stamp.toSec() >= hi || !roundTrip(stamp)) return false;
    }
    return true;
  };
  ASSERT_TRUE(play(2000.0, 3000.0, 10)) << "no output before the jump";
  // No transform of the old loop may reach the nodelet's listener after the jump (it would
  // keep the new loop's out of its cache): /tf stops, and a cloud stamped with the last one
  // sent comes out only once the listener has that one (and, in order, all before it).
  ASSERT_TRUE(roundTrip(player.pauseTf())) << "no output for the cloud stamped with the last transform";

  player.jumpTo(1000.0);  // the bag loops; no cloud is in flight
  EXPECT_TRUE(hfsd_test::waitFor([] { return ros::Time::now().toSec() < 1500.0; }, kHung)) << "/clock did not jump";
  ASSERT_TRUE(log.waitFor(rosgraph_msgs::Log::WARN, "Detected jump back in time", kHung))
      << "tf2_ros's listener did not clear its buffer";
  ASSERT_TRUE(play(1000.0, 1500.0, 10)) << "the nodelet did not recover after ros::Time jumped back";
  EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::WARN, "ros::Time jumped back", kHung));
  EXPECT_EQ(log.count(rosgraph_msgs::Log::WARN, "ros::Time jumped back"), 1U) << "one jump, one warning";
  // Diagnostics go on after the jump (and count it); every cloud was processed, none dropped.
  std::string value;
  EXPECT_TRUE(diag.waitEquals("t_time/hfsd: clouds", "time jumps back", "1", kHung, &value)) << value;
  EXPECT_TRUE(diag.waitEquals("t_time/hfsd: clouds", "clouds processed", std::to_string(published), kHung, &value))
      << value << " of " << published << " clouds processed";
  EXPECT_TRUE(diag.waitEquals("t_time/hfsd: clouds", "dropped: tf", "0", kHung, &value)) << value;
  EXPECT_TRUE(diag.waitEquals("t_time/hfsd: clouds", "dropped: malformed", "0", kHung, &value)) << value;
  {
    std::lock_guard<std::mutex> l(m);
    EXPECT_EQ(stamps.size(), published) << "outputs for the clouds published";
  }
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
