// Recycled output messages, in one process: this test executable is the manager (a
// nodelet::Loader loads hfsd/FreeSpaceNodelet through pluginlib) and the subscriber. In-process
// delivery is zero-copy: a ConstPtr this test keeps is the very object the nodelet published,
// which its pool would write again for a later cloud if it ignored that somebody holds it
// (through another process the holder would keep a deserialized copy and prove nothing, so the
// test first checks it got the nodelet's own objects). It keeps several outputs of some clouds
// while 100 more clouds pass and checks their bytes against deep copies taken on receipt.
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <nodelet/loader.h>
#include <nodelet/nodelet.h>
#include <pcl_msgs/PointIndices.h>
#include <pluginlib/class_loader.hpp>
#include <ros/ros.h>
#include <ros/serialization.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include "ros/published_messages.hpp"
#include "ros_test_util.hpp"
#include "test_clouds.hpp"

namespace {

using sensor_msgs::PointCloud2;

pluginlib::ClassLoader<nodelet::Nodelet>* g_plugins = nullptr;
nodelet::Loader* g_loader = nullptr;
boost::weak_ptr<nodelet::Nodelet> g_detector;  // the loader owns it

boost::shared_ptr<nodelet::Nodelet> createInstance(const std::string& type) {
  boost::shared_ptr<nodelet::Nodelet> n = g_plugins->createInstance(type);
  if (type == "hfsd/FreeSpaceNodelet") g_detector = n;
  return n;
}

template <typename M>
std::vector<std::uint8_t> serialized(const M& m) {
  std::vector<std::uint8_t> b(ros::serialization::serializationLength(m));
  ros::serialization::OStream s(b.data(), static_cast<std::uint32_t>(b.size()));
  ros::serialization::serialize(s, m);
  return b;
}

/// Subscribes to one output; keeps the messages of the clouds `hold` picks (the ConstPtr and
/// a deep copy of its bytes), lets go of the others in its callback. Every message arriving
/// must be a new object or one nobody holds: never one it keeps.
template <typename M>
class Keeper {
 public:
  Keeper(const std::string& topic, std::function<bool(std::size_t)> hold) : hold_(std::move(hold)) {
    sub_ = ros::NodeHandle().subscribe<M>(topic, 200, [this](const boost::shared_ptr<const M>& m) {
      std::lock_guard<std::mutex> l(mutex_);
      if (kept_addresses_.count(m.get())) ++handed_out_held_;
      last_ = m->header.stamp;
      last_ptr_ = m.get();
      if (hold_(count_++)) {
        kept_.push_back({m, serialized(*m)});
        kept_addresses_.insert(m.get());
      }
    });
  }
  bool waitStamp(const ros::Time& stamp, double seconds) {
    return hfsd_test::waitFor(
        [&] {
          std::lock_guard<std::mutex> l(mutex_);
          return last_ == stamp;
        },
        seconds);
  }
  const void* lastAddress() {
    std::lock_guard<std::mutex> l(mutex_);
    return last_ptr_;
  }
  /// Held messages whose bytes differ from their copy on receipt.
  std::size_t changed() {
    std::lock_guard<std::mutex> l(mutex_);
    std::size_t n = 0;
    for (const Kept& k : kept_) n += serialized(*k.msg) != k.bytes;
    return n;
  }
  std::size_t kept() {
    std::lock_guard<std::mutex> l(mutex_);
    return kept_.size();
  }
  /// Publishers this subscriber is linked to.
  std::uint32_t publishers() const { return sub_.getNumPublishers(); }
  std::size_t handedOutHeld() {
    std::lock_guard<std::mutex> l(mutex_);
    return handed_out_held_;
  }

 private:
  struct Kept {
    boost::shared_ptr<const M> msg;
    std::vector<std::uint8_t> bytes;
  };
  std::function<bool(std::size_t)> hold_;
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::vector<Kept> kept_;
  std::set<const void*> kept_addresses_;
  std::size_t count_ = 0, handed_out_held_ = 0;
  ros::Time last_;
  const void* last_ptr_ = nullptr;
};

constexpr double kHung = 60.0;  // only ends a hung test

TEST(OutputPool, MessagesSubscribersHoldAreNeverWrittenAgain) {
  const std::string ns = "/t_pool";
  hfsd_test::setParams(ns + "/hfsd", {});
  ASSERT_TRUE(g_loader->load(ns + "/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
  const boost::shared_ptr<nodelet::Nodelet> detector = g_detector.lock();
  ASSERT_TRUE(detector);
  auto* published = dynamic_cast<hfsd::PublishedMessages*>(detector.get());
  ASSERT_TRUE(published);

  // The first three clouds' messages and every tenth after them are kept.
  const auto hold = [](std::size_t k) { return k < 3 || k % 10 == 0; };
  Keeper<PointCloud2> ground(ns + "/ground", hold), obstacles(ns + "/obstacles", hold);
  Keeper<PointCloud2> labelled(ns + "/labelled", hold);
  Keeper<sensor_msgs::Image> labels(ns + "/labels", hold);
  Keeper<pcl_msgs::PointIndices> indices(ns + "/ground_indices", hold);
  ros::Publisher feed = ros::NodeHandle().advertise<PointCloud2>(ns + "/points", 10);
  ASSERT_TRUE(hfsd_test::waitFor([&] { return feed.getNumSubscribers() > 0; }, kHung))
      << "the nodelet did not subscribe";
  // Clouds that differ (sensor height, size): a held message written with a later cloud
  // would change.
  std::vector<PointCloud2> clouds;
  for (const auto& [height, cols] : {std::pair{1.8F, 360}, std::pair{1.5F, 300}, std::pair{2.1F, 420}}) {
    hfsd_test::ScanOptions o;
    o.frame_id = "sensor_pool";
    o.sensor_height = height;
    o.cols = cols;
    clouds.push_back(hfsd_test::makeScan(o));
  }
  const auto send = [&](std::uint32_t k) {
    auto m = boost::make_shared<PointCloud2>(clouds[k % clouds.size()]);
    m->header.stamp = ros::Time(2000 + k, 0);
    feed.publish(m);
    // One at a time: each cloud's outputs have all arrived before the next goes in.
    return ground.waitStamp(m->header.stamp, kHung) && obstacles.waitStamp(m->header.stamp, kHung) &&
           labelled.waitStamp(m->header.stamp, kHung) && labels.waitStamp(m->header.stamp, kHung) &&
           indices.waitStamp(m->header.stamp, kHung);
  };

  // The holder shares the nodelet's objects (zero-copy), so the test below can catch a
  // message written while held.
  published->keepPublished(true);
  ASSERT_TRUE(send(0)) << "no outputs for the first cloud";
  const auto sent = published->lastPublished();
  published->keepPublished(false);
  ASSERT_EQ(sent.count("ground"), 1U);
  ASSERT_EQ(sent.at("ground").get(), ground.lastAddress()) << "the holder got a copy: it would prove nothing";
  ASSERT_EQ(sent.at("ground_indices").get(), indices.lastAddress()) << "the indices were copied";

  for (std::uint32_t k = 1; k <= 103; ++k) ASSERT_TRUE(send(k)) << "no outputs for cloud " << k;

  EXPECT_EQ(ground.kept(), 13U);
  for (const auto& [name, changed, reissued] :
       {std::tuple{"ground", ground.changed(), ground.handedOutHeld()},
        std::tuple{"obstacles", obstacles.changed(), obstacles.handedOutHeld()},
        std::tuple{"labelled", labelled.changed(), labelled.handedOutHeld()},
        std::tuple{"labels", labels.changed(), labels.handedOutHeld()},
        std::tuple{"ground_indices", indices.changed(), indices.handedOutHeld()}}) {
    EXPECT_EQ(changed, 0U) << name << ": held messages were written again";
    EXPECT_EQ(reissued, 0U) << name << ": a held message was published again";
  }
  // The nodelet stays loaded until main() clears the loader: unloading it while these
  // subscribers live would leave roscpp calling its connection callbacks after it is gone.
}

// A manager unloads the detector (its loader died, `unload_nodelet`) while another nodelet in
// the same process still subscribes to its outputs and holds messages; that subscriber goes
// later. Nothing may crash, and the detector loads again under the same name.
TEST(PoolUnload, UnloadWhileSubscribedInTheSameProcess) {
  const std::string ns = "/t_unload";
  hfsd_test::setParams(ns + "/hfsd", {});
  ros::Publisher feed = ros::NodeHandle().advertise<PointCloud2>(ns + "/points", 10);
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_pool";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  for (int round = 0; round < 2; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    ASSERT_TRUE(g_loader->load(ns + "/hfsd", "hfsd/FreeSpaceNodelet", {}, {}));
    auto ground = std::make_unique<Keeper<PointCloud2>>(ns + "/ground", [](std::size_t) { return true; });
    auto labels = std::make_unique<Keeper<sensor_msgs::Image>>(ns + "/labels", [](std::size_t) { return true; });
    ASSERT_TRUE(hfsd_test::waitFor([&] { return feed.getNumSubscribers() > 0; }, kHung))
        << "the nodelet did not subscribe";
    auto m = boost::make_shared<PointCloud2>(cloud);
    m->header.stamp = ros::Time(3000 + round, 0);
    feed.publish(m);
    ASSERT_TRUE(ground->waitStamp(m->header.stamp, kHung) && labels->waitStamp(m->header.stamp, kHung));
    ASSERT_TRUE(g_loader->unload(ns + "/hfsd"));
    // The unload took the detector's links down: its subscription to points, its publishers'
    // links to the holders (their disconnect callbacks ran by then).
    ASSERT_TRUE(hfsd_test::waitFor(
        [&] { return feed.getNumSubscribers() == 0 && ground->publishers() == 0 && labels->publishers() == 0; }, kHung))
        << "links of the unloaded detector left";
    ASSERT_EQ(ground->kept(), 1U);
    EXPECT_EQ(ground->changed(), 0U) << "a message held past the unload changed";
    ground.reset();
    labels.reset();
  }
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_ros_pool");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);  // the holders' callbacks
  spinner.start();
  int result = 1;
  {
    tf2_ros::StaticTransformBroadcaster tf;
    Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
    mount.translation() = Eigen::Vector3d(0.3, 0.0, 1.8);
    geometry_msgs::TransformStamped ts = tf2::eigenToTransform(mount);
    ts.header.stamp = ros::Time::now();
    ts.header.frame_id = "base_link";
    ts.child_frame_id = "sensor_pool";
    tf.sendTransform(ts);
    pluginlib::ClassLoader<nodelet::Nodelet> plugins("nodelet", "nodelet::Nodelet");
    g_plugins = &plugins;
    nodelet::Loader loader{boost::function<boost::shared_ptr<nodelet::Nodelet>(const std::string&)>(&createInstance)};
    g_loader = &loader;
    result = RUN_ALL_TESTS();
    loader.clear();
    g_loader = nullptr;
    g_plugins = nullptr;
  }
  spinner.stop();
  ros::shutdown();
  return result;
}
