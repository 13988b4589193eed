// hfsd/FreeSpaceNodelet in one process: a nodelet::Loader inside this test executable (run
// under rostest for its own master) loads the plugin through pluginlib, plus a recording test
// nodelet, so zero-copy delivery can be checked by object address. Each test uses its own
// namespace (/t_<name>) so instances never see each other's topics.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <dynamic_reconfigure/ConfigDescription.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nodelet/loader.h>
#include <nodelet/nodelet.h>
#include <pcl_msgs/PointIndices.h>
#include <pluginlib/class_loader.hpp>
#include <ros/master.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <visualization_msgs/MarkerArray.h>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros/grid_conversion.hpp"
#include "ros/nodelet_params.hpp"
#include "ros/published_messages.hpp"
#include "ros_test_util.hpp"
#include "sim/simulator.hpp"
#include "test_clouds.hpp"

using sensor_msgs::PointCloud2;
using sensor_msgs::PointCloud2ConstPtr;

namespace {

// ------------------------------------------------------------------------ the process

/// A nodelet that records the address of every `ground` message it receives.
class RecorderNodelet : public nodelet::Nodelet {
 public:
  std::vector<const void*> addresses() {
    std::lock_guard<std::mutex> l(mutex_);
    return addresses_;
  }

 private:
  void onInit() override {
    sub_ = getNodeHandle().subscribe<PointCloud2>("ground", 5, [this](const PointCloud2ConstPtr& m) {
      std::lock_guard<std::mutex> l(mutex_);
      addresses_.push_back(m.get());
    });
  }
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::vector<const void*> addresses_;
};

struct Process {
  pluginlib::ClassLoader<nodelet::Nodelet> plugins{"nodelet", "nodelet::Nodelet"};
  // by type name; weak: the loader owns nodelets (and their callback queues) alone
  std::map<std::string, boost::weak_ptr<RecorderNodelet>> recorders;
  boost::weak_ptr<nodelet::Nodelet> last_detector;  // the hfsd/FreeSpaceNodelet created last
  std::unique_ptr<nodelet::Loader> loader;
  std::unique_ptr<tf2_ros::StaticTransformBroadcaster> tf;
  std::vector<geometry_msgs::TransformStamped> transforms;  // the static broadcaster keeps all
};
Process* g_process = nullptr;

boost::shared_ptr<nodelet::Nodelet> createInstance(const std::string& type) {
  if (type == "hfsd_test/Recorder") {
    auto r = boost::make_shared<RecorderNodelet>();
    g_process->recorders[type] = r;
    return r;
  }
  boost::shared_ptr<nodelet::Nodelet> n = g_process->plugins.createInstance(type);
  if (type == "hfsd/FreeSpaceNodelet") g_process->last_detector = n;
  return n;
}

/// Loads hfsd/FreeSpaceNodelet as `name` (e.g. /t_known/hfsd) after setting its parameters.
void loadDetector(const std::string& name, const std::map<std::string, std::string>& params = {},
                  const nodelet::M_string& remappings = {}) {
  hfsd_test::setParams(name, params);
  ASSERT_TRUE(g_process->loader->load(name, "hfsd/FreeSpaceNodelet", remappings, {})) << name;
}

/// base_link -> frame, sensor `height` m above base_link, optionally yawed.
void sendStaticTf(const std::string& frame, double height, double yaw = 0.0) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(0.5, -0.2, height));
  t.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  geometry_msgs::TransformStamped ts = tf2::eigenToTransform(t);
  ts.header.stamp = ros::Time::now();
  ts.header.frame_id = "base_link";
  ts.child_frame_id = frame;
  g_process->transforms.push_back(ts);
  g_process->tf->sendTransform(g_process->transforms);
}

/// parent -> child, a pure translation.
void sendStaticTranslation(const std::string& parent, const std::string& child, const Eigen::Vector3d& t) {
  geometry_msgs::TransformStamped ts = tf2::eigenToTransform(Eigen::Isometry3d(Eigen::Translation3d(t)));
  ts.header.stamp = ros::Time::now();
  ts.header.frame_id = parent;
  ts.child_frame_id = child;
  g_process->transforms.push_back(ts);
  g_process->tf->sendTransform(g_process->transforms);
}

Eigen::Isometry3d sensorToBase(double height, double yaw = 0.0) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(0.5, -0.2, height));
  t.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  return t;
}

using hfsd_test::waitFor;

template <typename M>
ros::Time stampOf(const M& m) {
  return m.header.stamp;
}
/// A MarkerArray has no header: its first marker's stamp.
ros::Time stampOf(const visualization_msgs::MarkerArray& m) {
  return m.markers.empty() ? ros::Time() : m.markers.front().header.stamp;
}

/// Latest messages of one topic, by stamp.
template <typename M>
class Catcher {
 public:
  Catcher(const std::string& topic, std::uint32_t queue = 10) {
    sub_ = ros::NodeHandle().subscribe<M>(topic, queue, [this](const boost::shared_ptr<const M>& m) {
      std::lock_guard<std::mutex> l(mutex_);
      by_stamp_[stampOf(*m)] = m;
      ++count_;
    });
  }
  boost::shared_ptr<const M> get(const ros::Time& stamp) {
    std::lock_guard<std::mutex> l(mutex_);
    auto it = by_stamp_.find(stamp);
    return it == by_stamp_.end() ? nullptr : it->second;
  }
  boost::shared_ptr<const M> waitFor(const ros::Time& stamp, double seconds = 60.0) {
    boost::shared_ptr<const M> m;
    ::waitFor([&] { return (m = get(stamp)) != nullptr; }, seconds);
    return m;
  }
  std::size_t count() {
    std::lock_guard<std::mutex> l(mutex_);
    return count_;
  }
  void shutdown() { sub_.shutdown(); }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::map<ros::Time, boost::shared_ptr<const M>> by_stamp_;
  std::size_t count_ = 0;
};

/// Publishes input clouds on `topic` as shared_ptr (zero-copy into the nodelet).
class Feeder {
 public:
  explicit Feeder(const std::string& topic) : pub_(ros::NodeHandle().advertise<PointCloud2>(topic, 10)) {}
  /// Waits until the (lazy) nodelet subscribed.
  bool waitSubscribed(double seconds = 60.0) {
    return ::waitFor([&] { return pub_.getNumSubscribers() > 0; }, seconds);
  }
  ros::Time publish(const PointCloud2& cloud) {
    auto m = boost::make_shared<PointCloud2>(cloud);
    m->header.stamp = ros::Time(1000 + next_++, 250000000);
    pub_.publish(m);
    return m->header.stamp;
  }
  std::uint32_t subscribers() const { return pub_.getNumSubscribers(); }

 private:
  ros::Publisher pub_;
  std::uint32_t next_ = 0;
};

using hfsd_test::DiagnosticsCatcher;
using hfsd_test::LogCatcher;

/// Generous waits: they only end a hung test, nothing is measured by them.
constexpr double kHung = 60.0;

/// Nodes the master lists as subscribers of `topic`. Registration is synchronous (subscribe()
/// returns after the master has it), so right after a nodelet was loaded this shows whether
/// it subscribed in onInit, with nothing to wait for.
std::size_t masterSubscribers(const std::string& topic) {
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  if (!ros::master::execute("getSystemState", request, response, payload, true)) {
    ADD_FAILURE() << "getSystemState failed";
    return 0;
  }
  XmlRpc::XmlRpcValue& subscribers = payload[1];  // [[topic, [node, ...]], ...]
  for (int i = 0; i < subscribers.size(); ++i) {
    if (static_cast<std::string>(subscribers[i][0]) == topic) return static_cast<std::size_t>(subscribers[i][1].size());
  }
  return 0;
}

/// Everything logged in this process before the call has reached `log` when it returns: rosout
/// delivers in order, so a marker logged now comes after it.
void flushLog(LogCatcher& log) {
  static std::atomic<int> n{0};
  const std::string marker = "test log marker " + std::to_string(++n);
  ROS_INFO("%s", marker.c_str());
  ASSERT_TRUE(log.waitFor(rosgraph_msgs::Log::INFO, marker, kHung)) << "rosout did not deliver " << marker;
}

/// Runs the core on `cloud` the way the nodelet must have done.
hfsd::Result coreResult(const PointCloud2& cloud, const Eigen::Isometry3d& sensor_to_target,
                        const hfsd::Params& params = hfsd::Params()) {
  hfsd::FreeSpaceDetector d(params);
  return d.detect(hfsd::ros_conversion::viewOf(cloud), sensor_to_target.cast<float>());
}

/// Input point index -> output column, read from the `index` field.
std::map<std::uint32_t, std::uint32_t> indexOf(const PointCloud2& out) {
  std::map<std::uint32_t, std::uint32_t> m;
  for (std::uint32_t c = 0; c < out.width; ++c) {
    m[static_cast<std::uint32_t>(hfsd_test::readAs(out, 0, c, "index"))] = c;
  }
  return m;
}

void expectSameFields(const PointCloud2& in, const PointCloud2& out) {
  ASSERT_EQ(in.fields.size(), out.fields.size());
  for (std::size_t k = 0; k < in.fields.size(); ++k) {
    EXPECT_EQ(in.fields[k].name, out.fields[k].name);
    EXPECT_EQ(in.fields[k].offset, out.fields[k].offset);
    EXPECT_EQ(in.fields[k].datatype, out.fields[k].datatype);
    EXPECT_EQ(in.fields[k].count, out.fields[k].count);
  }
  EXPECT_EQ(in.point_step, out.point_step);
  EXPECT_EQ(in.is_bigendian, out.is_bigendian);
}

/// Checks a dense output against the input: members are exactly the points of `label`, every
/// byte but x/y/z kept, x/y/z = T * input.
void expectDenseClass(const PointCloud2& in, const PointCloud2& out, const hfsd::Result& core, std::uint8_t label,
                      const Eigen::Isometry3d& T, double tol) {
  expectSameFields(in, out);
  EXPECT_EQ(out.height, 1U);
  EXPECT_TRUE(out.is_dense);
  EXPECT_EQ(out.row_step, out.width * out.point_step);
  ASSERT_EQ(out.data.size(), static_cast<std::size_t>(out.row_step));
  const std::size_t expected = label == hfsd::kGround ? core.n_ground : core.n_obstacle;
  ASSERT_EQ(out.width, expected);
  const auto idx = indexOf(out);
  ASSERT_EQ(idx.size(), out.width) << "an input point appears twice";
  const int x_off = hfsd_test::fieldOffset(in, "x");
  const std::uint32_t xyz_bytes = in.fields[0].datatype == sensor_msgs::PointField::FLOAT64 ? 24 : 12;
  std::size_t checked = 0;
  for (std::size_t i = 0; i < core.point_labels.size(); ++i) {
    const std::uint32_t r = static_cast<std::uint32_t>(i / in.width), c = static_cast<std::uint32_t>(i % in.width);
    const auto it = idx.find(static_cast<std::uint32_t>(hfsd_test::readAs(in, r, c, "index")));
    const bool member = label == hfsd::kGround ? hfsd::isGround(core.point_labels[i]) : core.point_labels[i] == label;
    ASSERT_EQ(member, it != idx.end()) << "point " << i;
    if (it == idx.end()) continue;
    const Eigen::Vector3d p(hfsd_test::readAs(in, r, c, "x"), hfsd_test::readAs(in, r, c, "y"),
                            hfsd_test::readAs(in, r, c, "z"));
    const Eigen::Vector3d q(hfsd_test::readAs(out, 0, it->second, "x"), hfsd_test::readAs(out, 0, it->second, "y"),
                            hfsd_test::readAs(out, 0, it->second, "z"));
    ASSERT_LT((T * p - q).norm(), tol) << "point " << i;
    // All bytes after x/y/z (padding, intensity, index, trailing padding) are the input's.
    const std::uint8_t* a = in.data.data() + static_cast<std::size_t>(r) * in.row_step + c * in.point_step;
    const std::uint8_t* b = out.data.data() + static_cast<std::size_t>(it->second) * out.point_step;
    ASSERT_EQ(0, std::memcmp(a + x_off + xyz_bytes, b + x_off + xyz_bytes, in.point_step - xyz_bytes)) << i;
    ++checked;
  }
  EXPECT_EQ(checked, expected);
}

// ------------------------------------------------------------------------ tests

TEST(FreeSpaceNodelet, KnownSceneCountsFramesFieldsStamps) {
  sendStaticTf("sensor_known", 1.8);
  loadDetector("/t_known/hfsd", {{"tf_timeout", "0.5"}});
  Catcher<PointCloud2> ground("/t_known/ground"), obstacles("/t_known/obstacles");
  Catcher<sensor_msgs::Image> labels("/t_known/labels"), normals("/t_known/normals");
  Feeder feed("/t_known/points");
  ASSERT_TRUE(feed.waitSubscribed());

  for (const bool f64 : {false, true}) {
    SCOPED_TRACE(f64 ? "FLOAT64 x/y/z, padded rows" : "FLOAT32 x/y/z");
    hfsd_test::ScanOptions o;
    o.frame_id = "sensor_known";
    o.float64 = f64;
    o.row_padding = f64 ? 24 : 0;
    const PointCloud2 cloud = hfsd_test::makeScan(o);
    const ros::Time stamp = feed.publish(cloud);
    auto g = ground.waitFor(stamp), ob = obstacles.waitFor(stamp);
    auto lab = labels.waitFor(stamp), nor = normals.waitFor(stamp);
    ASSERT_TRUE(g && ob && lab && nor) << "no output for the cloud";

    const Eigen::Isometry3d T = sensorToBase(1.8);
    const hfsd::Result core = coreResult(cloud, T);
    EXPECT_GT(core.n_ground, 1000U);
    EXPECT_GT(core.n_obstacle, 100U);
    // Every point with a return is in one of the two outputs: counted from the input itself
    // (NaN or (0, 0, 0) x/y/z; the scan has no point beyond max_range), not from the core.
    std::size_t no_return = 0;
    for (std::uint32_t r = 0; r < cloud.height; ++r) {
      for (std::uint32_t c = 0; c < cloud.width; ++c) {
        const double x = hfsd_test::readAs(cloud, r, c, "x"), y = hfsd_test::readAs(cloud, r, c, "y"),
                     z = hfsd_test::readAs(cloud, r, c, "z");
        no_return += std::isnan(x + y + z) || (x == 0.0 && y == 0.0 && z == 0.0);
      }
    }
    EXPECT_GT(no_return, 0U);
    EXPECT_EQ(g->width + ob->width + no_return, cloud.width * cloud.height);
    EXPECT_EQ(g->header.frame_id, "base_link");
    EXPECT_EQ(ob->header.frame_id, "base_link");
    EXPECT_EQ(g->header.stamp, stamp);
    EXPECT_EQ(ob->header.stamp, stamp);
    expectDenseClass(cloud, *g, core, hfsd::kGround, T, f64 ? 1e-9 : 1e-4);
    expectDenseClass(cloud, *ob, core, hfsd::kObstacle, T, f64 ? 1e-9 : 1e-4);

    // In base_link the floor is near z = 0 (in the sensor frame it is at -1.8).
    double zsum = 0.0;
    for (std::uint32_t c = 0; c < g->width; ++c) zsum += hfsd_test::readAs(*g, 0, c, "z");
    EXPECT_NEAR(zsum / g->width, 0.0, 0.1);

    EXPECT_EQ(lab->encoding, "mono8");
    EXPECT_EQ(lab->header.frame_id, "sensor_known");
    EXPECT_EQ(lab->header.stamp, stamp);
    ASSERT_EQ(lab->height, static_cast<std::uint32_t>(o.rows));
    ASSERT_EQ(lab->width, static_cast<std::uint32_t>(o.cols));
    EXPECT_EQ(0, std::memcmp(lab->data.data(), core.labels.ptr(), lab->data.size()));
    EXPECT_EQ(nor->encoding, "32FC3");
    EXPECT_EQ(nor->header.frame_id, "base_link");
    EXPECT_EQ(nor->step, static_cast<std::uint32_t>(o.cols) * 12U);
  }

  // An unorganized cloud goes through the spherical projection; counts still add up.
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_known";
  o.organized = false;
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  const ros::Time stamp = feed.publish(cloud);
  auto g = ground.waitFor(stamp), ob = obstacles.waitFor(stamp);
  ASSERT_TRUE(g && ob);
  const hfsd::Result core = coreResult(cloud, sensorToBase(1.8));
  EXPECT_EQ(g->width, core.n_ground);
  EXPECT_EQ(ob->width, core.n_obstacle);
  EXPECT_EQ(g->width + ob->width, cloud.width);  // all points are valid returns
  auto lab = labels.waitFor(stamp);
  ASSERT_TRUE(lab);
  EXPECT_EQ(lab->height, 64U);  // kitti preset image
  EXPECT_EQ(lab->width, 2048U);
}

// The nodelet keeps (test hook) the messages it handed to publish(); an in-process
// subscriber and an in-process nodelet must have received those very objects. Publishing by
// value (or a copy) hands them other objects: serialised and deserialised, or copied.
TEST(FreeSpaceNodelet, ZeroCopyToSubscribersAndNodeletsInTheSameProcess) {
  sendStaticTf("sensor_zc", 1.8);
  loadDetector("/t_zc/hfsd");
  const boost::shared_ptr<nodelet::Nodelet> detector = g_process->last_detector.lock();
  ASSERT_TRUE(detector);
  auto* published = dynamic_cast<hfsd::PublishedMessages*>(detector.get());
  ASSERT_TRUE(published) << "hfsd/FreeSpaceNodelet does not implement hfsd::PublishedMessages";
  published->keepPublished(true);
  ASSERT_TRUE(g_process->loader->load("/t_zc/recorder", "hfsd_test/Recorder", {}, {}));
  Catcher<PointCloud2> ground("/t_zc/ground"), obstacles("/t_zc/obstacles");
  Catcher<sensor_msgs::Image> labels("/t_zc/labels");
  Feeder feed("/t_zc/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_zc";
  const ros::Time stamp = feed.publish(hfsd_test::makeScan(o));
  auto g = ground.waitFor(stamp, 60.0), ob = obstacles.waitFor(stamp, 60.0);
  auto lab = labels.waitFor(stamp, 60.0);
  ASSERT_TRUE(g && ob && lab) << "no output for the cloud";
  auto rec = g_process->recorders["hfsd_test/Recorder"].lock();
  ASSERT_TRUE(rec);
  ASSERT_TRUE(waitFor([&] { return !rec->addresses().empty(); }, 60.0)) << "the recorder nodelet got nothing";
  // One cloud went in: what the nodelet kept is what it published for it (and stays alive, so
  // no other object can have taken its address).
  const auto sent = published->lastPublished();
  ASSERT_EQ(sent.count("ground"), 1U);
  ASSERT_EQ(sent.count("obstacles"), 1U);
  ASSERT_EQ(sent.count("labels"), 1U);
  EXPECT_EQ(sent.at("ground").get(), static_cast<const void*>(g.get()))
      << "the subscriber got another object than the nodelet published: the ground cloud was copied";
  EXPECT_EQ(sent.at("obstacles").get(), static_cast<const void*>(ob.get())) << "the obstacles cloud was copied";
  EXPECT_EQ(sent.at("labels").get(), static_cast<const void*>(lab.get())) << "the labels image was copied";
  EXPECT_EQ(sent.at("ground").get(), rec->addresses()[0]) << "the recorder nodelet got a copy of the ground cloud";
  published->keepPublished(false);
}

/// Loads the detector as `name` and makes it keep the messages it publishes (the test hook);
/// `published` is that hook. The loader owns the detector: the pointer lives as long as it.
void loadKeepingDetector(const std::string& name, hfsd::PublishedMessages*& published) {
  loadDetector(name);
  const boost::shared_ptr<nodelet::Nodelet> detector = g_process->last_detector.lock();
  ASSERT_TRUE(detector);
  published = dynamic_cast<hfsd::PublishedMessages*>(detector.get());
  ASSERT_TRUE(published) << "hfsd/FreeSpaceNodelet does not implement hfsd::PublishedMessages";
  published->keepPublished(true);
}

/// Every output topic of the detector, relative to its namespace.
const std::vector<std::string> kOutputs = {"ground",          "obstacles",         "drivable",
                                           "labels",          "labels_color",      "normals",
                                           "free_space_grid", "obstacle_clusters", "obstacle_clusters_cloud",
                                           "labelled",        "drop_edges",        "ground_indices",
                                           "obstacle_indices"};

// Every output, not only the clouds: with a subscriber on each of the thirteen topics, each one
// receives the very object the nodelet handed to publish() (a copy, e.g. publishing
// *grid by value, hands it another object).
TEST(FreeSpaceNodelet, EveryOutputIsZeroCopy) {
  sendStaticTf("sensor_zca", 1.8);
  hfsd::PublishedMessages* published = nullptr;
  ASSERT_NO_FATAL_FAILURE(loadKeepingDetector("/t_zca/hfsd", published));
  // Typed catchers: the subscriber's message type decides what roscpp hands over in-process.
  Catcher<PointCloud2> ground("/t_zca/ground"), obstacles("/t_zca/obstacles"), drivable("/t_zca/drivable"),
      clusters_cloud("/t_zca/obstacle_clusters_cloud"), labelled("/t_zca/labelled"), edges("/t_zca/drop_edges");
  Catcher<sensor_msgs::Image> labels("/t_zca/labels"), color("/t_zca/labels_color"), normals("/t_zca/normals");
  Catcher<nav_msgs::OccupancyGrid> grid("/t_zca/free_space_grid");
  Catcher<visualization_msgs::MarkerArray> markers("/t_zca/obstacle_clusters");
  std::map<std::string, boost::shared_ptr<const pcl_msgs::PointIndices>> indices;
  std::mutex indices_mutex;
  std::vector<ros::Subscriber> index_subs;
  for (const std::string topic : {"ground_indices", "obstacle_indices"}) {
    index_subs.push_back(ros::NodeHandle().subscribe<pcl_msgs::PointIndices>(
        "/t_zca/" + topic, 5, [&, topic](const boost::shared_ptr<const pcl_msgs::PointIndices>& m) {
          std::lock_guard<std::mutex> l(indices_mutex);
          indices[topic] = m;
        }));
  }
  Feeder feed("/t_zca/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_zca";
  const ros::Time stamp = feed.publish(hfsd_test::makeScan(o));
  std::map<std::string, const void*> got;
  got["ground"] = ground.waitFor(stamp).get();
  got["obstacles"] = obstacles.waitFor(stamp).get();
  got["drivable"] = drivable.waitFor(stamp).get();
  got["obstacle_clusters_cloud"] = clusters_cloud.waitFor(stamp).get();
  got["labelled"] = labelled.waitFor(stamp).get();
  got["drop_edges"] = edges.waitFor(stamp).get();
  got["labels"] = labels.waitFor(stamp).get();
  got["labels_color"] = color.waitFor(stamp).get();
  got["normals"] = normals.waitFor(stamp).get();
  got["free_space_grid"] = grid.waitFor(stamp).get();
  got["obstacle_clusters"] = markers.waitFor(stamp).get();
  ASSERT_TRUE(waitFor(
      [&] {
        std::lock_guard<std::mutex> l(indices_mutex);
        return indices.size() == 2 && indices["ground_indices"]->header.stamp == stamp &&
               indices["obstacle_indices"]->header.stamp == stamp;
      },
      kHung))
      << "no index messages for the cloud";
  {
    std::lock_guard<std::mutex> l(indices_mutex);
    got["ground_indices"] = indices["ground_indices"].get();
    got["obstacle_indices"] = indices["obstacle_indices"].get();
  }
  ASSERT_FALSE(markers.get(stamp)->markers.empty()) << "the scan's box makes a cluster";
  // One cloud went in, and every output has a subscriber: the nodelet kept each message.
  const auto sent = published->lastPublished();
  for (const std::string& topic : kOutputs) {
    SCOPED_TRACE(topic);
    ASSERT_NE(got[topic], nullptr) << "no " << topic << " for the cloud";
    ASSERT_EQ(sent.count(topic), 1U) << "not published";
    EXPECT_EQ(sent.at(topic).get(), got[topic])
        << "the subscriber got another object than the nodelet published: " << topic << " was copied";
  }
  published->keepPublished(false);
}

// "Each output is built only while it has a subscriber": with only ground and labels
// subscribed, the nodelet publishes those two and builds none of the other ten (what it hands
// to publish() is what it built).
TEST(FreeSpaceNodelet, AnOutputWithoutASubscriberIsNotBuilt) {
  sendStaticTf("sensor_only", 1.8);
  hfsd::PublishedMessages* published = nullptr;
  ASSERT_NO_FATAL_FAILURE(loadKeepingDetector("/t_only/hfsd", published));
  Catcher<PointCloud2> ground("/t_only/ground");
  Catcher<sensor_msgs::Image> labels("/t_only/labels");
  Feeder feed("/t_only/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_only";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  for (int k = 0; k < 2; ++k) {  // the second cloud after the first one's outputs came
    const ros::Time stamp = feed.publish(cloud);
    ASSERT_TRUE(ground.waitFor(stamp) && labels.waitFor(stamp)) << "no output for the cloud";
    std::set<std::string> built;
    for (const auto& [topic, m] : published->lastPublished()) built.insert(topic);
    EXPECT_EQ(built, (std::set<std::string>{"ground", "labels"})) << "an output nobody subscribes to was built";
  }
  published->keepPublished(false);
}

TEST(FreeSpaceNodelet, LazySubscription) {
  sendStaticTf("sensor_lazy", 1.8);
  loadDetector("/t_lazy/hfsd");
  Feeder feed("/t_lazy/points");
  EXPECT_EQ(masterSubscribers("/t_lazy/points"), 0U) << "subscribed to points with nobody listening";
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_lazy";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  {
    Catcher<sensor_msgs::Image> labels("/t_lazy/labels");
    ASSERT_TRUE(waitFor([&] { return feed.subscribers() == 1; }, kHung)) << "did not subscribe for a listener";
    EXPECT_EQ(masterSubscribers("/t_lazy/points"), 1U);
    ASSERT_TRUE(labels.waitFor(feed.publish(cloud), kHung)) << "subscribed but processed nothing";
    {
      Catcher<PointCloud2> ground("/t_lazy/ground");  // a second listener
      // Its connection reached the nodelet before this cloud did (one queue, in order).
      const ros::Time stamp = feed.publish(cloud);
      ASSERT_TRUE(ground.waitFor(stamp, kHung) && labels.waitFor(stamp, kHung));
      labels.shutdown();  // the first listener leaves, the second one stays: still processed
      ASSERT_TRUE(ground.waitFor(feed.publish(cloud), kHung)) << "unsubscribed while a listener was left";
    }
  }
  EXPECT_TRUE(waitFor([&] { return feed.subscribers() == 0; }, kHung)) << "kept the subscription after all left";
  EXPECT_EQ(masterSubscribers("/t_lazy/points"), 0U);
}

TEST(FreeSpaceNodelet, MissingTfDropsThenRecovers) {
  DiagnosticsCatcher diag;
  loadDetector("/t_tf/hfsd", {{"tf_timeout", "0.02"}});
  Catcher<PointCloud2> ground("/t_tf/ground");
  Feeder feed("/t_tf/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_tf";  // nobody publishes base_link -> sensor_tf yet
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  // Each cloud is waited for until diagnostics count it dropped: all five were dealt with.
  std::string counted;
  for (int k = 0; k < 5; ++k) {
    feed.publish(cloud);
    ASSERT_TRUE(diag.waitEquals("t_tf/hfsd: clouds", "dropped: tf", std::to_string(k + 1), kHung, &counted))
        << "cloud " << k << " without its transform not counted as a tf drop (count " << counted << ")";
  }
  EXPECT_EQ(ground.count(), 0U) << "published a cloud without its transform";
  EXPECT_TRUE(diag.waitEquals("t_tf/hfsd: clouds", "clouds processed", "0", kHung, &counted)) << counted;

  sendStaticTf("sensor_tf", 2.0, 0.3);
  ros::Time stamp;
  ASSERT_TRUE(waitFor(
      [&] {
        stamp = feed.publish(cloud);
        return ground.waitFor(stamp, 0.3) != nullptr;
      },
      kHung))
      << "no output after the transform appeared";
  auto g = ground.get(stamp);
  EXPECT_EQ(g->header.frame_id, "base_link");
  EXPECT_EQ(g->width, coreResult(cloud, sensorToBase(2.0, 0.3)).n_ground);
}

/// A diagnostics value as a number (NaN when absent or not a number).
double numberOf(const std::map<std::string, std::string>& values, const std::string& key) {
  const auto it = values.find(key);
  if (it == values.end()) return std::nan("");
  try {
    return std::stod(it->second);
  } catch (const std::exception&) {
    return std::nan("");
  }
}

// A cloud of more than max_points points is refused with an error naming its size, counted as
// malformed and shown as the last problem; the diagnostics' rate and processing times are
// those of the clouds sent: above zero while clouds come (the mean within the maximum), the
// rate back at zero once none comes. Each report is read whole (one message's values).
TEST(FreeSpaceNodelet, CloudOverMaxPointsIsRefusedAndDiagnosticsShowWhatCame) {
  DiagnosticsCatcher diag;
  LogCatcher log;
  loadDetector("/t_diag/hfsd", {{"max_points", "5000"}, {"queue_size", "50"}});
  Catcher<PointCloud2> ground("/t_diag/ground");
  Feeder feed("/t_diag/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "base_link";  // identity: only the cloud's size matters
  o.cols = 300;              // 16 x 300 = 4800 points: within max_points
  const PointCloud2 small = hfsd_test::makeScan(o);
  o.cols = 360;  // 16 x 360 = 5760 points: over it
  const PointCloud2 large = hfsd_test::makeScan(o);
  const std::string status = "t_diag/hfsd: clouds";

  // Clouds one after the other (each waited for) until a report covers some of them.
  std::map<std::string, std::string> v;
  const auto busy = [](const std::map<std::string, std::string>& s) {
    return numberOf(s, "input rate (Hz)") > 0.0 && numberOf(s, "processing time max (ms)") > 0.0;
  };
  std::size_t sent = 0;
  ASSERT_TRUE(waitFor(
      [&] {
        ++sent;
        if (!ground.waitFor(feed.publish(small), kHung)) return false;
        return diag.waitStatus(status, busy, 0.0, &v);
      },
      kHung))
      << "no report with clouds in it: input rate " << v["input rate (Hz)"] << ", processing time max "
      << v["processing time max (ms)"];
  EXPECT_GT(numberOf(v, "processing time last (ms)"), 0.0);
  EXPECT_GT(numberOf(v, "processing time mean (ms)"), 0.0);
  EXPECT_LE(numberOf(v, "processing time mean (ms)"), numberOf(v, "processing time max (ms)"));
  EXPECT_GE(numberOf(v, "clouds processed"), 1.0);
  EXPECT_LE(numberOf(v, "clouds processed"), static_cast<double>(sent));
  EXPECT_EQ(v["last problem"], "");
  // No cloud comes: a later report's rate is zero, the totals stay.
  ASSERT_TRUE(diag.waitStatus(
      status, [](const auto& s) { return numberOf(s, "input rate (Hz)") == 0.0; }, kHung, &v))
      << "the input rate does not follow the input: " << v["input rate (Hz)"];
  EXPECT_EQ(numberOf(v, "clouds received"), static_cast<double>(sent));

  // Over max_points: refused, named, counted; the next cloud is processed.
  const std::string text = "cloud of 360 x 16 = 5760 points exceeds max_points 5000";
  const ros::Time bad = feed.publish(large);
  ASSERT_TRUE(ground.waitFor(feed.publish(small), kHung));
  EXPECT_FALSE(ground.get(bad)) << "a cloud over max_points was processed";
  EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::ERROR, text, kHung)) << "no error naming the cloud's size";
  EXPECT_TRUE(diag.waitStatus(
      status, [&](const auto& s) { return s.at("last problem") == text && s.at("dropped: malformed") == "1"; }, kHung,
      &v))
      << "last problem '" << v["last problem"] << "', dropped: malformed " << v["dropped: malformed"];
}

// A cloud older than the transforms tf keeps (tf2's 10 s behind the newest) can never be
// transformed: dropped at once, counted, warned with the reason.
TEST(FreeSpaceNodelet, CloudOlderThanTheTfBufferIsDropped) {
  DiagnosticsCatcher diag;
  LogCatcher log;
  loadDetector("/t_old/hfsd", {{"tf_timeout", "60.0"}});  // a wait would only end a hung test
  Catcher<PointCloud2> ground("/t_old/ground");
  ros::Publisher pub = ros::NodeHandle().advertise<PointCloud2>("/t_old/points", 10);
  ASSERT_TRUE(waitFor([&] { return pub.getNumSubscribers() > 0; }, kHung));
  tf2_ros::TransformBroadcaster tf;
  for (const double t : {3000.0, 3001.0}) {  // a moving transform, known for [3000, 3001]
    geometry_msgs::TransformStamped ts = tf2::eigenToTransform(sensorToBase(1.8));
    ts.header.stamp = ros::Time(t);
    ts.header.frame_id = "base_link";
    ts.child_frame_id = "sensor_old";
    tf.sendTransform(ts);
  }
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_old";
  const auto send = [&](const ros::Time& stamp) {
    auto m = boost::make_shared<PointCloud2>(hfsd_test::makeScan(o));
    m->header.stamp = stamp;
    pub.publish(m);
  };
  // Within the transforms: processed (and so tf has them).
  send(ros::Time(3000.5));
  ASSERT_TRUE(ground.waitFor(ros::Time(3000.5), kHung)) << "a cloud within the transforms was not processed";
  // 20 s before the newest transform: tf keeps 10 s.
  send(ros::Time(2981.0));
  std::string counted;
  EXPECT_TRUE(diag.waitEquals("t_old/hfsd: clouds", "dropped: tf", "1", kHung, &counted)) << counted;
  EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::WARN,
                          "no transform from 'sensor_old' to 'base_link' at t = 2981.000: its stamp is older than the "
                          "transforms tf keeps",
                          kHung));
  EXPECT_TRUE(diag.waitEquals("t_old/hfsd: clouds", "last problem", "its stamp is older than the transforms tf keeps",
                              kHung, &counted))
      << counted;
  EXPECT_FALSE(ground.get(ros::Time(2981.0)));
}

// A frame id from the wire reaches the tf warning and the diagnostics escaped: tf2's own error
// text quotes the frame too, so both the name and the error go through printable.
TEST(FreeSpaceNodelet, TfWarningShowsAWireFrameIdEscaped) {
  DiagnosticsCatcher diag;
  LogCatcher log;
  loadDetector("/t_tfesc/hfsd", {{"tf_timeout", "0.02"}});
  Catcher<PointCloud2> ground("/t_tfesc/ground");
  Feeder feed("/t_tfesc/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = std::string("sensor\x1b[2J\nx", 12);  // a terminal escape and a line break; no transform
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  std::string counted;
  feed.publish(cloud);
  ASSERT_TRUE(diag.waitEquals("t_tfesc/hfsd: clouds", "dropped: tf", "1", kHung, &counted)) << counted;
  ASSERT_TRUE(log.waitFor(rosgraph_msgs::Log::WARN, "no transform from 'sensor\\x1b[2J\\x0ax' to 'base_link'", kHung))
      << "the tf warning does not show the frame id escaped";
  EXPECT_EQ(log.count(rosgraph_msgs::Log::WARN, "\x1b"), 0U) << "a raw escape byte reached the log";
  EXPECT_EQ(log.count(rosgraph_msgs::Log::WARN, "sensor\x1b"), 0U);
  EXPECT_EQ(ground.count(), 0U);
}

/// The part of a problem's text the nodelet throttles by (before the first digit).
std::string causeOf(const std::string& problem) { return problem.substr(0, problem.find_first_of("0123456789")); }

TEST(FreeSpaceNodelet, BadCloudsAreDroppedAndTheNextGoodOneIsProcessed) {
  DiagnosticsCatcher diag;
  LogCatcher log;
  // Count every bad cloud, drop none; a cause logged once is not logged again within the test.
  loadDetector("/t_bad/hfsd", {{"queue_size", "50"}, {"error_log_period", "3600.0"}});
  Catcher<PointCloud2> ground("/t_bad/ground");
  Feeder feed("/t_bad/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "base_link";  // identity: only the cloud can be wrong
  const PointCloud2 good = hfsd_test::makeScan(o);
  const std::size_t good_ground = coreResult(good, Eigen::Isometry3d::Identity()).n_ground;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const auto setXyz = [](PointCloud2& c, const std::function<float(std::size_t)>& value) {
    for (std::size_t i = 0; i < static_cast<std::size_t>(c.width) * c.height; ++i) {
      const float v = value(i);
      for (int k = 0; k < 3; ++k) std::memcpy(c.data.data() + i * c.point_step + 4 * k, &v, 4);
    }
  };

  // Refused clouds: the error must contain the text the README promises for it (this cloud is
  // 16 x 360 points of 32 bytes, fields x y z intensity index), written out here.
  struct Bad {
    std::string what;
    PointCloud2 cloud;
    std::string cause;
  };
  std::vector<Bad> bad;
  ASSERT_EQ(good.width, 360U);
  ASSERT_EQ(good.height, 16U);
  ASSERT_EQ(good.point_step, 32U);
  ASSERT_EQ(good.fields.size(), 5U);
  const auto variant = [&](const std::string& what, const std::function<void(PointCloud2&)>& f,
                           const std::string& cause) {
    PointCloud2 c = good;
    f(c);
    if (cause.rfind("header.", 0) != 0) EXPECT_EQ(hfsd::ros_conversion::checkCloudMsg(c), cause) << what;
    bad.push_back({what, c, cause});
  };
  variant(
      "missing z", [](PointCloud2& c) { c.fields.erase(c.fields.begin() + 2); },
      "field 'z' missing (fields: x y intensity index)");
  variant(
      "no fields", [](PointCloud2& c) { c.fields.clear(); }, "field 'x' missing (fields: none)");
  // Names from the wire reach the log escaped: no terminal escape, line break or NUL, at most
  // 64 bytes of a name and 16 names.
  variant(
      "control bytes in a field name", [](PointCloud2& c) { c.fields[2].name = std::string("z\x1b[2J\n\0b\\", 9); },
      "field 'z' missing (fields: x y z\\x1b[2J\\x0a\\x00b\\x5c intensity index)");
  variant(
      "a long field name, many fields",
      [](PointCloud2& c) {
        c.fields.erase(c.fields.begin());
        c.fields[0].name = std::string(300, 'y');
        for (int k = 0; k < 20; ++k) c.fields.push_back(c.fields.back());
      },
      "field 'x' missing (fields: " + std::string(64, 'y') +
          "...(300 bytes) z intensity index index index index "
          "index index index index index index index index index ... (24 fields))");
  variant(
      "duplicate x", [](PointCloud2& c) { c.fields.push_back(c.fields[0]); },
      "field 'x' appears twice (offsets 0 and 0)");
  variant(
      "duplicate z at another offset",
      [](PointCloud2& c) {
        c.fields.push_back(c.fields[2]);
        c.fields.back().offset = 16;
      },
      "field 'z' appears twice (offsets 8 and 16)");
  variant(
      "x count 3", [](PointCloud2& c) { c.fields[0].count = 3; }, "field 'x' has count 3, 1 needed");
  variant(
      "x INT16", [](PointCloud2& c) { c.fields[0].datatype = sensor_msgs::PointField::INT16; },
      "field 'x' has datatype INT16, FLOAT32 or FLOAT64 needed");
  variant(
      "y UINT32", [](PointCloud2& c) { c.fields[1].datatype = sensor_msgs::PointField::UINT32; },
      "field 'y' has datatype UINT32, FLOAT32 or FLOAT64 needed");
  variant(
      "z unknown datatype 9", [](PointCloud2& c) { c.fields[2].datatype = 9; }, "field 'z' has unknown (9) datatype");
  variant(
      "point_step 8", [](PointCloud2& c) { c.point_step = 8; },
      "field 'z' at offset 8 (1 x 4 bytes) does not fit in point_step 8");
  variant(
      "field past point_step", [](PointCloud2& c) { c.fields[4].offset = c.point_step; },
      "field 'index' at offset 32 (1 x 4 bytes) does not fit in point_step 32");
  variant(
      "row_step < width * point_step", [](PointCloud2& c) { c.row_step = c.point_step; },
      "row_step 32 < width 360 * point_step 32");
  variant(
      "short buffer", [](PointCloud2& c) { c.data.resize(c.data.size() / 2); },
      "data holds 92160 bytes < row_step 11520 * height 16 = 184320");
  variant(
      "height 1, width 10 million, small buffer",
      [](PointCloud2& c) {
        c.height = 1;
        c.width = 10000000;
        c.row_step = c.width * c.point_step;
      },
      "data holds 184320 bytes < row_step 320000000 * height 1 = 320000000");
  variant(
      "big-endian", [](PointCloud2& c) { c.is_bigendian = true; }, "big-endian point data is not supported");
  variant(
      "width * height == 0",
      [](PointCloud2& c) {
        c.width = c.height = 0;
        c.row_step = 0;
        c.data.clear();
      },
      "empty cloud (width 0, height 0)");
  variant(
      "height 0 with data", [](PointCloud2& c) { c.height = 0; }, "empty cloud (width 360, height 0)");
  variant(
      "empty frame_id", [](PointCloud2& c) { c.header.frame_id.clear(); },
      "header.frame_id is empty: no sensor frame to transform from");
  variant(
      "frame_id '/'", [](PointCloud2& c) { c.header.frame_id = "/"; },
      "header.frame_id is empty: no sensor frame to transform from");

  std::set<std::string> logged_causes;
  for (const auto& b : bad) {
    SCOPED_TRACE(b.what + ": " + b.cause);
    const std::size_t logged_before = log.count(rosgraph_msgs::Log::ERROR, b.cause);
    const ros::Time bad_stamp = feed.publish(b.cloud);
    const ros::Time good_stamp = feed.publish(good);
    auto g = ground.waitFor(good_stamp, kHung);
    ASSERT_TRUE(g) << "the good cloud after the bad one was not processed";
    EXPECT_EQ(g->width, good_ground);
    // Outputs of one topic come in order: had the bad cloud produced one, it would be here.
    EXPECT_FALSE(ground.get(bad_stamp)) << "the bad cloud produced output";
    // The bad cloud's error (if any) was logged before the good cloud was processed.
    flushLog(log);
    // A new cause is logged at once; a repeated one is throttled (error_log_period 1 h).
    const bool first = logged_causes.insert(causeOf(b.cause)).second;
    EXPECT_EQ(log.count(rosgraph_msgs::Log::ERROR, b.cause), logged_before + (first ? 1 : 0))
        << (first ? "no error with the README's text" : "a repeated cause was not throttled");
  }
  // More data than row_step * height is not an error: the extra bytes are ignored.
  {
    PointCloud2 longer = good;
    longer.data.resize(longer.data.size() + 100, 0xCD);
    EXPECT_EQ(hfsd::ros_conversion::checkCloudMsg(longer), "");
    auto g = ground.waitFor(feed.publish(longer));
    ASSERT_TRUE(g) << "a cloud with trailing bytes was not processed";
    EXPECT_EQ(g->width, good_ground);
  }
  // Zero stamp: the feeder stamps every cloud, so publish this one directly.
  {
    auto zero = boost::make_shared<PointCloud2>(good);
    zero->header.stamp = ros::Time(0);
    ros::Publisher pub = ros::NodeHandle().advertise<PointCloud2>("/t_bad/points", 10);
    ASSERT_TRUE(waitFor([&] { return pub.getNumSubscribers() > 0; }, kHung));
    pub.publish(zero);
    EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::ERROR,
                            "header.stamp is zero: no acquisition time to look the transform up at", kHung));
    EXPECT_FALSE(ground.get(ros::Time(0)));
  }
  const std::size_t n_malformed = bad.size() + 1;
  std::string counted;
  EXPECT_TRUE(diag.waitEquals("t_bad/hfsd: clouds", "dropped: malformed", std::to_string(n_malformed), kHung, &counted))
      << "diagnostics count " << counted << " malformed clouds, not " << n_malformed;

  // Well-formed clouds without a valid return are processed: empty outputs, one warning.
  std::vector<std::pair<std::string, PointCloud2>> empty;
  for (const auto& [what, v] : std::vector<std::pair<std::string, float>>{
           {"all NaN", nan}, {"all zero", 0.0F}, {"all +Inf", inf}, {"all -Inf", -inf}}) {
    PointCloud2 c = good;
    const float value = v;
    setXyz(c, [&](std::size_t) { return value; });
    empty.emplace_back(what, c);
  }
  for (const auto& [what, c] : empty) {
    auto g = ground.waitFor(feed.publish(c));
    ASSERT_TRUE(g) << what << " was not processed";
    EXPECT_EQ(g->width, 0U) << what;
  }
  flushLog(log);  // the four warnings (if four) were logged before the last output came
  EXPECT_EQ(log.count(rosgraph_msgs::Log::WARN, "has no valid return"), 1U) << "not throttled";
  EXPECT_TRUE(diag.waitEquals("t_bad/hfsd: clouds", "clouds with no valid return", std::to_string(empty.size()), kHung,
                              &counted))
      << counted;

  // Inf coordinates among good points: those points are invalid, the rest is processed.
  PointCloud2 some_inf = good;
  std::size_t n_inf = 0;
  for (std::size_t i = 0; i < static_cast<std::size_t>(some_inf.width) * some_inf.height; i += 3) {
    const float v = (i / 3) % 2 ? inf : -inf;
    std::memcpy(some_inf.data.data() + i * some_inf.point_step + 4 * (i % 3), &v, 4);
    ++n_inf;
  }
  const hfsd::Result core = coreResult(some_inf, Eigen::Isometry3d::Identity());
  EXPECT_GE(core.n_invalid, n_inf);
  auto g = ground.waitFor(feed.publish(some_inf));
  ASSERT_TRUE(g);
  EXPECT_EQ(g->width, core.n_ground);
  for (std::uint32_t c = 0; c < g->width; ++c) {
    ASSERT_TRUE(std::isfinite(hfsd_test::readAs(*g, 0, c, "x") + hfsd_test::readAs(*g, 0, c, "y") +
                              hfsd_test::readAs(*g, 0, c, "z")))
        << "a non-finite point in the ground output";
  }
  EXPECT_TRUE(diag.waitEquals("t_bad/hfsd: clouds", "dropped: exception", "0", kHung, &counted)) << counted;
}

// Twenty identical bad clouds: counted 20 times, logged once within error_log_period, and
// every time with error_log_period 0. No time window: the period is 1 h or 0.
TEST(FreeSpaceNodelet, RepeatedBadCloudsAreCountedAndTheErrorThrottled) {
  for (const bool throttled : {true, false}) {
    SCOPED_TRACE(throttled ? "error_log_period 3600" : "error_log_period 0");
    const std::string ns = throttled ? "/t_thr" : "/t_thr0";
    DiagnosticsCatcher diag;
    LogCatcher log;
    loadDetector(ns + "/hfsd", {{"queue_size", "50"}, {"error_log_period", throttled ? "3600.0" : "0.0"}});
    Catcher<PointCloud2> ground(ns + "/ground");
    Feeder feed(ns + "/points");
    ASSERT_TRUE(feed.waitSubscribed(kHung));
    hfsd_test::ScanOptions o;
    o.frame_id = "base_link";
    const PointCloud2 good = hfsd_test::makeScan(o);
    PointCloud2 bad = good;
    bad.data.resize(bad.data.size() - 7);
    const std::string text = "data holds 184313 bytes < row_step 11520 * height 16 = 184320";
    for (int k = 0; k < 20; ++k) feed.publish(bad);
    ASSERT_TRUE(ground.waitFor(feed.publish(good), kHung));
    std::string counted;
    EXPECT_TRUE(diag.waitEquals(ns.substr(1) + "/hfsd: clouds", "dropped: malformed", "20", kHung, &counted))
        << counted;
    flushLog(log);  // all twenty were dealt with before the good cloud came out
    EXPECT_EQ(log.count(rosgraph_msgs::Log::ERROR, text), throttled ? 1U : 20U);
  }
}

TEST(FreeSpaceNodelet, TfArrivingLateIsWaitedForWithinTheTimeout) {
  DiagnosticsCatcher diag;
  loadDetector("/t_late/hfsd", {{"tf_timeout", "60.0"}});  // only ends a hung test
  Catcher<PointCloud2> ground("/t_late/ground");
  Feeder feed("/t_late/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_late";  // no transform yet
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  const ros::Time stamp = feed.publish(cloud);
  // Received, and neither processed nor dropped: the nodelet is waiting in the lookup now.
  std::string counted;
  ASSERT_TRUE(diag.waitEquals("t_late/hfsd: clouds", "clouds received", "1", kHung, &counted)) << counted;
  EXPECT_TRUE(diag.waitEquals("t_late/hfsd: clouds", "dropped: tf", "0", kHung, &counted)) << counted;
  EXPECT_FALSE(ground.get(stamp));
  // A dynamic transform around the cloud's stamp, as a tf publisher that started late sends it.
  tf2_ros::TransformBroadcaster tf;
  for (const double dt : {-0.05, 0.05}) {
    geometry_msgs::TransformStamped ts = tf2::eigenToTransform(sensorToBase(1.5));
    ts.header.stamp = stamp + ros::Duration(dt);
    ts.header.frame_id = "base_link";
    ts.child_frame_id = "sensor_late";
    tf.sendTransform(ts);
  }
  auto g = ground.waitFor(stamp, kHung);
  ASSERT_TRUE(g) << "the cloud was dropped although its transform arrived within tf_timeout";
  EXPECT_EQ(g->width, coreResult(cloud, sensorToBase(1.5)).n_ground);
  EXPECT_TRUE(diag.waitEquals("t_late/hfsd: clouds", "dropped: tf", "0", kHung, &counted)) << counted;

  // Later than the timeout: dropped (counted), and the next cloud with its tf is processed.
  loadDetector("/t_late2/hfsd", {{"tf_timeout", "0.05"}});
  Catcher<PointCloud2> ground2("/t_late2/ground");
  Feeder feed2("/t_late2/points");
  ASSERT_TRUE(feed2.waitSubscribed());
  o.frame_id = "sensor_late2";
  const PointCloud2 cloud2 = hfsd_test::makeScan(o);
  const ros::Time s1 = feed2.publish(cloud2);
  EXPECT_TRUE(diag.waitEquals("t_late2/hfsd: clouds", "dropped: tf", "1", kHung, &counted)) << counted;
  sendStaticTf("sensor_late2", 1.5);
  ros::Time s2;
  ASSERT_TRUE(waitFor([&] { return ground2.waitFor(s2 = feed2.publish(cloud2), 0.3) != nullptr; }, kHung));
  EXPECT_FALSE(ground2.get(s1));
}

// A cloud waiting for its transform holds nothing up (it waits in the tf queue, not in a
// callback): with queue_size 1, a burst of 200 clouds whose transform is there goes in
// meanwhile, and the newest of it comes out while the held cloud still waits; the held one
// comes out once its transform does. Nothing depends on how fast anything runs.
TEST(FreeSpaceNodelet, CloudWaitingForTfHoldsNothingUpQueue1NewestWins) {
  sendStaticTf("sensor_burst", 1.8);
  DiagnosticsCatcher diag;
  loadDetector("/t_burst/hfsd", {{"tf_timeout", "60.0"}});  // queue_size 1 (the default)
  Catcher<PointCloud2> ground("/t_burst/ground", 1000);
  Feeder feed("/t_burst/points");
  ASSERT_TRUE(feed.waitSubscribed(kHung));
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_burst_held";  // no transform yet
  const PointCloud2 held = hfsd_test::makeScan(o);
  o.frame_id = "sensor_burst";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  const ros::Time held_stamp = feed.publish(held);  // index 0
  std::string counted;
  ASSERT_TRUE(diag.waitEquals("t_burst/hfsd: clouds", "clouds received", "1", kHung, &counted))
      << "the held cloud did not reach the callback: " << counted;
  const std::uint32_t n = 200;
  ros::Time last;
  for (std::uint32_t k = 0; k < n; ++k) last = feed.publish(cloud);
  ASSERT_TRUE(ground.waitFor(last, kHung)) << "the newest cloud of the burst waited behind the held one";
  EXPECT_FALSE(ground.get(held_stamp)) << "the held cloud came out without its transform";
  EXPECT_TRUE(diag.waitEquals("t_burst/hfsd: clouds", "dropped: tf", "0", kHung, &counted)) << counted;
  sendStaticTf("sensor_burst_held", 1.8);
  ASSERT_TRUE(ground.waitFor(held_stamp, kHung)) << "the held cloud was not processed once its transform came";
  EXPECT_EQ(ground.get(held_stamp)->width, coreResult(held, sensorToBase(1.8)).n_ground);
  EXPECT_TRUE(diag.waitEquals("t_burst/hfsd: clouds", "dropped: tf", "0", kHung, &counted)) << counted;
}

dynamic_reconfigure::Config reconfigure(const std::string& node, const std::vector<std::pair<std::string, double>>& d,
                                        const std::vector<std::pair<std::string, std::string>>& s = {},
                                        const std::vector<std::pair<std::string, bool>>& b = {}) {
  dynamic_reconfigure::Reconfigure srv;
  for (const auto& [k, v] : d) {
    dynamic_reconfigure::DoubleParameter p;
    p.name = k;
    p.value = v;
    srv.request.config.doubles.push_back(p);
  }
  for (const auto& [k, v] : s) {
    dynamic_reconfigure::StrParameter p;
    p.name = k;
    p.value = v;
    srv.request.config.strs.push_back(p);
  }
  for (const auto& [k, v] : b) {
    dynamic_reconfigure::BoolParameter p;
    p.name = k;
    p.value = v;
    srv.request.config.bools.push_back(p);
  }
  EXPECT_TRUE(ros::service::waitForService(node + "/set_parameters", 60000));
  EXPECT_TRUE(ros::service::call(node + "/set_parameters", srv));
  return srv.response.config;
}

double doubleOf(const dynamic_reconfigure::Config& c, const std::string& name) {
  for (const auto& p : c.doubles) {
    if (p.name == name) return p.value;
  }
  return std::nan("");
}

TEST(FreeSpaceNodelet, DynamicReconfigureTakesEffectOnTheNextCloud) {
  sendStaticTf("sensor_dr", 1.8);
  loadDetector("/t_dr/hfsd");
  Catcher<PointCloud2> ground("/t_dr/ground"), obstacles("/t_dr/obstacles");
  Feeder feed("/t_dr/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_dr";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  const Eigen::Isometry3d T = sensorToBase(1.8);

  auto g0 = ground.waitFor(feed.publish(cloud));
  ASSERT_TRUE(g0);
  EXPECT_EQ(g0->width, coreResult(cloud, T).n_ground);

  // max_range 6 m: everything farther becomes invalid.
  auto cfg = reconfigure("/t_dr/hfsd", {{"max_range", 6.0}});
  EXPECT_DOUBLE_EQ(doubleOf(cfg, "max_range"), 6.0);
  hfsd::Params p;
  p.max_range = 6.0F;
  const hfsd::Result near = coreResult(cloud, T, p);
  ros::Time stamp = feed.publish(cloud);
  auto g1 = ground.waitFor(stamp), o1 = obstacles.waitFor(stamp);
  ASSERT_TRUE(g1 && o1);
  EXPECT_EQ(g1->width, near.n_ground);
  EXPECT_EQ(o1->width, near.n_obstacle);
  EXPECT_LT(g1->width + o1->width, g0->width + coreResult(cloud, T).n_obstacle);

  // Invalid changes are refused and the previous values stay (and are reported back).
  cfg = reconfigure("/t_dr/hfsd", {{"min_range", 10.0}, {"max_range", 5.0}});
  EXPECT_DOUBLE_EQ(doubleOf(cfg, "max_range"), 6.0);
  EXPECT_DOUBLE_EQ(doubleOf(cfg, "min_range"), 0.0);
  reconfigure("/t_dr/hfsd", {}, {{"sensor", "no-such-lidar"}});
  reconfigure("/t_dr/hfsd", {}, {{"output_frame", "elsewhere"}});
  stamp = feed.publish(cloud);
  auto g2 = ground.waitFor(stamp);
  ASSERT_TRUE(g2);
  EXPECT_EQ(g2->width, near.n_ground) << "a refused change altered the detector";

  // organized_output and output_frame: sensor.
  reconfigure("/t_dr/hfsd", {{"max_range", 300.0}}, {{"output_frame", "sensor"}}, {{"organized_output", true}});
  stamp = feed.publish(cloud);
  auto g3 = ground.waitFor(stamp);
  ASSERT_TRUE(g3);
  EXPECT_EQ(g3->header.frame_id, "sensor_dr");
  ASSERT_EQ(g3->height, cloud.height);
  ASSERT_EQ(g3->width, cloud.width);
  EXPECT_FALSE(g3->is_dense);
  const hfsd::Result full = coreResult(cloud, T);
  std::size_t members = 0;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    for (std::uint32_t c = 0; c < cloud.width; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * cloud.width + c;
      const std::uint8_t* a = cloud.data.data() + r * cloud.row_step + c * cloud.point_step;
      const std::uint8_t* b = g3->data.data() + r * g3->row_step + c * g3->point_step;
      if (hfsd::isGround(full.point_labels[i])) {
        ++members;
        ASSERT_EQ(0, std::memcmp(a, b, cloud.point_step)) << "sensor-frame member not byte-identical at " << i;
      } else {
        ASSERT_TRUE(std::isnan(hfsd_test::readAs(*g3, r, c, "x"))) << i;
        ASSERT_EQ(0, std::memcmp(a + 12, b + 12, cloud.point_step - 12)) << "other fields changed at " << i;
      }
    }
  }
  EXPECT_EQ(members, full.n_ground);
}

TEST(FreeSpaceNodelet, TwoInstancesInOneManager) {
  sendStaticTf("sensor_two", 1.8);
  // Both read /t_two/points; a targets base_link, b the sensor frame itself (identity).
  loadDetector("/t_two/a/hfsd", {}, {{"/t_two/a/points", "/t_two/points"}});
  loadDetector("/t_two/b/hfsd", {{"target_frame", "sensor_two"}}, {{"/t_two/b/points", "/t_two/points"}});
  Catcher<PointCloud2> ga("/t_two/a/ground", 100), gb("/t_two/b/ground", 100);
  Feeder feed("/t_two/points");
  // One process has one link per topic, however many subscribe in it: publish until both answer.
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_two";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  ASSERT_TRUE(waitFor(
      [&] {
        const ros::Time t = feed.publish(cloud);
        return ga.waitFor(t, 0.2) && gb.waitFor(t, 0.2);
      },
      kHung));
  // Ten clouds, each one waited for: both instances process every one, each with its own target.
  const std::size_t a_ground = coreResult(cloud, sensorToBase(1.8)).n_ground;
  const std::size_t b_ground = coreResult(cloud, Eigen::Isometry3d::Identity()).n_ground;
  ASSERT_NE(a_ground, b_ground) << "the two targets give the same ground count: the test could not tell them apart";
  for (int k = 0; k < 10; ++k) {
    SCOPED_TRACE("cloud " + std::to_string(k));
    const ros::Time stamp = feed.publish(cloud);
    auto a = ga.waitFor(stamp, kHung), b = gb.waitFor(stamp, kHung);
    ASSERT_TRUE(a && b) << (a ? "" : "a ") << (b ? "" : "b ") << "did not process it";
    EXPECT_EQ(a->header.frame_id, "base_link");
    EXPECT_EQ(b->header.frame_id, "sensor_two");
    EXPECT_EQ(a->width, a_ground);
    EXPECT_EQ(b->width, b_ground);
  }
  EXPECT_TRUE(g_process->loader->unload("/t_two/b/hfsd"));
  // a keeps working after b is gone.
  EXPECT_TRUE(ga.waitFor(feed.publish(cloud), kHung));
}

// ------------------------------------------------------------------------ grid and clusters

/// Index of field `name` in a cloud, -1 when absent.
int fieldIndex(const PointCloud2& cloud, const std::string& name) {
  for (std::size_t k = 0; k < cloud.fields.size(); ++k) {
    if (cloud.fields[k].name == name) return static_cast<int>(k);
  }
  return -1;
}

/// The nodelet clusters within the grid's height band (grid_min_height, grid_max_height).
hfsd::ClusterParams nodeletClusterParams() {
  hfsd::ClusterParams p;
  p.min_height = 0.05F;
  p.max_height = 2.5F;
  return p;
}

TEST(FreeSpaceNodelet, GridMarkersAndClusterCloudArePublishedAndLazy) {
  sendStaticTf("sensor_grid", 1.8);
  loadDetector("/t_grid/hfsd", {{"tf_timeout", "0.5"}});
  Feeder feed("/t_grid/points");
  EXPECT_EQ(masterSubscribers("/t_grid/points"), 0U) << "subscribed to points with nobody listening";
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_grid";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  const Eigen::Isometry3d T = sensorToBase(1.8);
  const hfsd::Result core = coreResult(cloud, T);

  {  // free_space_grid alone makes the nodelet subscribe; the grid is the core's, cell by cell
    Catcher<nav_msgs::OccupancyGrid> grid("/t_grid/free_space_grid");
    ASSERT_TRUE(feed.waitSubscribed()) << "free_space_grid does not count as an output";
    const ros::Time stamp = feed.publish(cloud);
    auto g = grid.waitFor(stamp);
    ASSERT_TRUE(g) << "no free_space_grid";
    hfsd::OccupancyGridBuilder builder;
    const hfsd::FreeSpaceGrid& expected = builder.build(core, T.cast<float>(), Eigen::Vector2f::Zero());
    EXPECT_EQ(g->header.frame_id, "base_link");
    EXPECT_EQ(g->info.width, 400U);
    EXPECT_EQ(g->info.height, 400U);
    EXPECT_FLOAT_EQ(g->info.resolution, 0.1F);
    EXPECT_NEAR(g->info.origin.position.x, -20.0, 1e-6);
    EXPECT_NEAR(g->info.origin.position.y, -20.0, 1e-6);
    EXPECT_DOUBLE_EQ(g->info.origin.orientation.w, 1.0);
    ASSERT_EQ(g->data.size(), expected.data.size());
    EXPECT_EQ(0, std::memcmp(g->data.data(), expected.data.data(), expected.data.size()));
    std::size_t n[3] = {0, 0, 0};
    for (std::int8_t v : g->data) ++n[v == hfsd::kCellUnknown ? 0 : v == hfsd::kCellFree ? 1 : 2];
    EXPECT_GT(n[1], 1000U);
    EXPECT_GT(n[2], 10U);
    std::printf("free_space_grid: %zu unknown, %zu free, %zu occupied cells\n", n[0], n[1], n[2]);
  }
  EXPECT_TRUE(waitFor([&] { return feed.subscribers() == 0; }, kHung)) << "kept the subscription after all left";

  {  // obstacle_clusters: DELETEALL first, then a box and a label per cluster
    Catcher<visualization_msgs::MarkerArray> markers("/t_grid/obstacle_clusters");
    ASSERT_TRUE(feed.waitSubscribed()) << "obstacle_clusters does not count as an output";
    const ros::Time stamp = feed.publish(cloud);
    auto m = markers.waitFor(stamp);
    ASSERT_TRUE(m) << "no obstacle_clusters";
    hfsd::ObstacleClusterer clusterer(nodeletClusterParams());
    const hfsd::ClusterResult& expected = clusterer.cluster(core, T.cast<float>());
    ASSERT_GE(expected.clusters.size(), 1U);
    ASSERT_EQ(m->markers.size(), 1 + 2 * expected.clusters.size());
    EXPECT_EQ(m->markers[0].action, visualization_msgs::Marker::DELETEALL);
    for (std::size_t k = 0; k < expected.clusters.size(); ++k) {
      const visualization_msgs::Marker& box = m->markers[1 + 2 * k];
      const hfsd::ObstacleCluster& c = expected.clusters[k];
      EXPECT_EQ(box.header.frame_id, "base_link");
      EXPECT_EQ(box.header.stamp, stamp);
      EXPECT_EQ(box.type, visualization_msgs::Marker::CUBE);
      EXPECT_EQ(box.id, static_cast<int>(c.id));
      EXPECT_NEAR(box.pose.position.x, 0.5 * (c.min.x() + c.max.x()), 1e-4);
      EXPECT_NEAR(box.scale.z, std::max(0.02F, c.max.z() - c.min.z()), 1e-4);
      EXPECT_EQ(m->markers[2 + 2 * k].type, visualization_msgs::Marker::TEXT_VIEW_FACING);
    }
  }
  EXPECT_TRUE(waitFor([&] { return feed.subscribers() == 0; }, kHung));
  {  // obstacle_clusters_cloud: the clustered points with their ids
    Catcher<PointCloud2> clusters("/t_grid/obstacle_clusters_cloud");
    ASSERT_TRUE(feed.waitSubscribed());
    const ros::Time stamp = feed.publish(cloud);
    auto c = clusters.waitFor(stamp);
    ASSERT_TRUE(c) << "no obstacle_clusters_cloud";
    hfsd::ObstacleClusterer clusterer(nodeletClusterParams());
    const hfsd::ClusterResult& expected = clusterer.cluster(core, T.cast<float>());
    const int f = fieldIndex(*c, "cluster");
    ASSERT_GE(f, 0) << "no `cluster` field";
    EXPECT_EQ(c->fields[static_cast<std::size_t>(f)].datatype, sensor_msgs::PointField::UINT32);
    EXPECT_EQ(c->header.frame_id, "base_link");
    std::size_t points = 0;
    for (const auto& cl : expected.clusters) points += cl.points;
    ASSERT_EQ(c->width, points);
    // Point by point (the `index` field names the input point): its cluster id and x/y/z.
    for (std::uint32_t k = 0; k < c->width; ++k) {
      const auto i = static_cast<std::size_t>(hfsd_test::readAs(*c, 0, k, "index"));
      ASSERT_LT(i, expected.point_cluster.size());
      ASSERT_EQ(hfsd_test::readAs(*c, 0, k, "cluster"), expected.point_cluster[i]) << "point " << i;
    }
  }
}

// drop_edges: alone it makes the nodelet subscribe; one point per edge of the core's grid
// (x y z in target_frame and the depth), here the simulated dock's edges 1.2 m over the yard.
TEST(FreeSpaceNodelet, DropEdgesArePublishedAndLazy) {
  sendStaticTf("sensor_drop", 1.8);
  loadDetector("/t_drop/hfsd", {{"tf_timeout", "0.5"}});
  Feeder feed("/t_drop/points");
  EXPECT_EQ(masterSubscribers("/t_drop/points"), 0U) << "subscribed to points with nobody listening";
  namespace sim = hfsd::sim;
  const sim::SimCloud sc = sim::simulate(sim::makeScene("dock", 1), sim::sensorSpec("os0-128"), sim::SimOptions());
  PointCloud2 cloud;
  hfsd::ros_conversion::toCloudMsg(sim::pack(sc, sim::PointLayout::OusterRos48), cloud);
  cloud.header.frame_id = "sensor_drop";
  const Eigen::Isometry3d T = sensorToBase(1.8);
  const hfsd::Result core = coreResult(cloud, T);
  hfsd::OccupancyGridBuilder builder;
  builder.build(core, T.cast<float>(), Eigen::Vector2f::Zero());
  const std::vector<hfsd::DropEdge>& expected = builder.dropEdges();
  ASSERT_GT(expected.size(), 500U);

  Catcher<PointCloud2> edges("/t_drop/drop_edges");
  ASSERT_TRUE(feed.waitSubscribed()) << "drop_edges does not count as an output";
  const ros::Time stamp = feed.publish(cloud);
  auto e = edges.waitFor(stamp);
  ASSERT_TRUE(e) << "no drop_edges";
  EXPECT_EQ(e->header.frame_id, "base_link");
  EXPECT_EQ(e->height, 1U);
  ASSERT_EQ(e->width, expected.size());
  ASSERT_EQ(e->fields.size(), 4U);
  EXPECT_EQ(e->fields[3].name, "depth");
  for (std::uint32_t k = 0; k < e->width; k += 37) {
    const hfsd::DropEdge& x = expected[k];
    EXPECT_NEAR(hfsd_test::readAs(*e, 0, k, "x"), x.point.x(), 1e-3);
    EXPECT_NEAR(hfsd_test::readAs(*e, 0, k, "y"), x.point.y(), 1e-3);
    EXPECT_NEAR(hfsd_test::readAs(*e, 0, k, "z"), x.point.z(), 1e-3);
    EXPECT_NEAR(hfsd_test::readAs(*e, 0, k, "depth"), x.depth, 1e-4);
    EXPECT_NEAR(x.point.z(), 0.0, 0.05) << "on the dock";
    EXPECT_GT(x.depth, 0.15F);  // the yard, or a wall face rising from it, below
    EXPECT_LT(x.depth, 1.25F);
  }
  edges.shutdown();
  EXPECT_TRUE(waitFor([&] { return feed.subscribers() == 0; }, kHung)) << "kept the subscription after all left";
}

TEST(FreeSpaceNodelet, GridFrameFromTfAndGridParameters) {
  sendStaticTranslation("odom_gf", "base_link_gf", Eigen::Vector3d(10.0, 5.0, 0.0));
  sendStaticTranslation("base_link_gf", "sensor_gf2", Eigen::Vector3d(0.5, -0.2, 1.8));
  loadDetector("/t_gf/hfsd", {{"tf_timeout", "0.5"}, {"target_frame", "base_link_gf"}, {"grid_frame", "odom_gf"}});
  Catcher<nav_msgs::OccupancyGrid> grid("/t_gf/free_space_grid");
  Catcher<PointCloud2> ground("/t_gf/ground");
  Feeder feed("/t_gf/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_gf2";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  const Eigen::Isometry3d T = sensorToBase(1.8);
  const Eigen::Isometry3d odom_from_base(Eigen::Translation3d(10.0, 5.0, 0.0));

  ros::Time stamp = feed.publish(cloud);
  auto g = grid.waitFor(stamp);
  ASSERT_TRUE(g) << "no free_space_grid in grid_frame";
  EXPECT_EQ(g->header.frame_id, "odom_gf");
  EXPECT_NEAR(g->info.origin.position.x, -10.0, 1e-5);  // centred on the vehicle at (10, 5)
  EXPECT_NEAR(g->info.origin.position.y, -15.0, 1e-5);
  hfsd::OccupancyGridBuilder builder;
  const hfsd::FreeSpaceGrid& expected =
      builder.build(coreResult(cloud, T), (odom_from_base * T).cast<float>(), Eigen::Vector2f(10.0F, 5.0F));
  ASSERT_EQ(g->data.size(), expected.data.size());
  EXPECT_EQ(0, std::memcmp(g->data.data(), expected.data.data(), expected.data.size()));

  // Grid parameters take effect on the next cloud; a refused band keeps the old values.
  reconfigure("/t_gf/hfsd", {{"grid_resolution", 0.2}, {"grid_size", 30.0}});
  stamp = feed.publish(cloud);
  g = grid.waitFor(stamp);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->info.width, 150U);
  EXPECT_FLOAT_EQ(g->info.resolution, 0.2F);
  auto cfg = reconfigure("/t_gf/hfsd", {{"grid_min_height", 3.0}, {"grid_max_height", 1.0}});
  EXPECT_DOUBLE_EQ(doubleOf(cfg, "grid_min_height"), 0.05);

  // Without the transform to grid_frame only the grid is missing.
  reconfigure("/t_gf/hfsd", {}, {{"grid_frame", "nowhere_gf"}});
  stamp = feed.publish(cloud);
  EXPECT_TRUE(ground.waitFor(stamp, kHung)) << "a missing grid_frame transform cost the ground cloud";
  // Back to odom_gf: the next cloud's grid comes, and grids of one topic come in order, so a
  // grid of the cloud before would be here by then.
  reconfigure("/t_gf/hfsd", {}, {{"grid_frame", "odom_gf"}});
  const ros::Time next = feed.publish(cloud);
  EXPECT_TRUE(grid.waitFor(next, kHung)) << "no grid after grid_frame was set back";
  EXPECT_FALSE(grid.get(stamp)) << "published a grid without its transform";
}

/// A grid of `n` x `n` cells of 0.1 m with origin (x0, y0) in `frame`, all unknown.
nav_msgs::OccupancyGrid makeGrid(const std::string& frame, int n, double x0, double y0) {
  nav_msgs::OccupancyGrid g;
  g.header.frame_id = frame;
  g.info.resolution = 0.1F;
  g.info.width = g.info.height = static_cast<std::uint32_t>(n);
  g.info.origin.position.x = x0;
  g.info.origin.position.y = y0;
  g.info.origin.orientation.w = 1.0;
  g.data.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), -1);
  return g;
}

// The rear grid comes before its transform does: it waits in the fusion's tf queue (a front
// grid after it is fused meanwhile, the waiting one not) and is fused once the transform comes.
TEST(GridFusionNodelet, FusesSensorsOccupiedOverFreeOverUnknownAndIsLazy) {
  ros::param::set("/t_fuse/fusion/inputs",
                  std::vector<std::string>{"/t_fuse/front/free_space_grid", "/t_fuse/rear/free_space_grid"});
  ros::param::set("/t_fuse/fusion/frame", std::string("base_fuse"));
  ros::param::set("/t_fuse/fusion/grid_size", 2.0);
  ros::param::set("/t_fuse/fusion/max_age", 10.0);
  ASSERT_TRUE(g_process->loader->load("/t_fuse/fusion", "hfsd/GridFusionNodelet", {}, {}));
  ros::NodeHandle nh;
  ros::Publisher front = nh.advertise<nav_msgs::OccupancyGrid>("/t_fuse/front/free_space_grid", 1);
  ros::Publisher rear = nh.advertise<nav_msgs::OccupancyGrid>("/t_fuse/rear/free_space_grid", 1);
  EXPECT_EQ(masterSubscribers("/t_fuse/front/free_space_grid"), 0U) << "subscribed to the inputs with nobody listening";
  EXPECT_EQ(masterSubscribers("/t_fuse/rear/free_space_grid"), 0U) << "subscribed to the inputs with nobody listening";

  Catcher<nav_msgs::OccupancyGrid> fused("/t_fuse/free_space_grid");
  ASSERT_TRUE(waitFor([&] { return front.getNumSubscribers() > 0 && rear.getNumSubscribers() > 0; }, kHung));

  const auto index = [](const nav_msgs::OccupancyGrid& g, double x, double y) {
    const auto ix = static_cast<std::size_t>((x - g.info.origin.position.x) / g.info.resolution);
    const auto iy = static_cast<std::size_t>((y - g.info.origin.position.y) / g.info.resolution);
    return iy * g.info.width + ix;
  };
  const auto cell = [&](const nav_msgs::OccupancyGrid& g, double x, double y) { return g.data[index(g, x, y)]; };
  // front, in base_fuse: cell (x, y) = (0.05, 0.05) free, (0.15, 0.05) occupied.
  nav_msgs::OccupancyGrid a = makeGrid("base_fuse", 20, -1.0, -1.0);
  a.data[index(a, 0.05, 0.05)] = 0;
  a.data[index(a, 0.15, 0.05)] = 100;
  a.header.stamp = ros::Time(2000, 0);
  // rear, in rear_fuse (1 m behind base_fuse): its (1.05, 0.05) is base (0.05, 0.05): occupied;
  // its (1.15, 0.05) free (loses to front's occupied); its (1.55, 0.05) = base (0.55, 0.05) free.
  nav_msgs::OccupancyGrid b = makeGrid("rear_fuse", 20, 0.0, -1.0);
  b.data[index(b, 1.05, 0.05)] = 100;
  b.data[index(b, 1.15, 0.05)] = 0;
  b.data[index(b, 1.55, 0.05)] = 0;
  b.header.stamp = ros::Time(2000, 50000000);

  front.publish(boost::make_shared<nav_msgs::OccupancyGrid>(a));
  ASSERT_TRUE(fused.waitFor(a.header.stamp)) << "no fused grid for the front input";
  rear.publish(boost::make_shared<nav_msgs::OccupancyGrid>(b));  // no base_fuse -> rear_fuse yet
  nav_msgs::OccupancyGrid a2 = a;
  a2.header.stamp = ros::Time(2000, 100000000);
  front.publish(boost::make_shared<nav_msgs::OccupancyGrid>(a2));  // in the callback queue after b
  ASSERT_TRUE(fused.waitFor(a2.header.stamp)) << "a grid waiting for its transform held the next one up";
  EXPECT_FALSE(fused.get(b.header.stamp)) << "the rear grid was fused without its transform";
  sendStaticTranslation("base_fuse", "rear_fuse", Eigen::Vector3d(-1.0, 0.0, 0.0));
  auto f = fused.waitFor(b.header.stamp);
  ASSERT_TRUE(f) << "the rear grid was not fused once its transform came";
  EXPECT_EQ(f->header.frame_id, "base_fuse");
  EXPECT_EQ(f->info.width, 20U);
  EXPECT_NEAR(f->info.origin.position.x, -1.0, 1e-6);
  EXPECT_EQ(cell(*f, 0.05, 0.05), 100) << "rear's occupied must beat front's free";
  EXPECT_EQ(cell(*f, 0.15, 0.05), 100) << "front's occupied must beat rear's free";
  EXPECT_EQ(cell(*f, 0.55, 0.05), 0) << "rear's free cell is missing";
  EXPECT_EQ(cell(*f, -0.55, 0.05), -1);
  std::size_t known = 0;
  for (std::int8_t v : f->data) known += v != -1;
  EXPECT_EQ(known, 3U);

  fused.shutdown();
  EXPECT_TRUE(waitFor([&] { return front.getNumSubscribers() == 0; }, kHung)) << "kept the inputs after all left";
}

}  // namespace

// Out-of-range values are refused, not clamped, at start-up and live: the error names the
// parameter, the value and the valid range, and the previous (here: default) values stay.
/// The fields of `cloud` named `name`.
std::vector<sensor_msgs::PointField> fieldsNamed(const PointCloud2& cloud, const std::string& name) {
  std::vector<sensor_msgs::PointField> out;
  for (const auto& f : cloud.fields) {
    if (f.name == name) out.push_back(f);
  }
  return out;
}

/// `labelled` against its input: same header and size, every input byte kept, one uint8
/// `label` and one float32 `height` appended.
void expectLabelledLayout(const PointCloud2& in, const PointCloud2& l) {
  EXPECT_EQ(l.header.frame_id, in.header.frame_id);
  EXPECT_EQ(l.header.stamp, in.header.stamp);
  EXPECT_EQ(l.width, in.width);
  EXPECT_EQ(l.height, in.height);
  const auto label = fieldsNamed(l, "label"), height = fieldsNamed(l, "height");
  ASSERT_EQ(label.size(), 1U);
  ASSERT_EQ(height.size(), 1U);
  EXPECT_EQ(label[0].datatype, sensor_msgs::PointField::UINT8);
  EXPECT_EQ(height[0].datatype, sensor_msgs::PointField::FLOAT32);
  EXPECT_GE(label[0].offset, in.point_step);
  EXPECT_EQ(height[0].offset % 4, 0U);
  ASSERT_GE(l.point_step, height[0].offset + 4);
  for (const auto& f : in.fields) {
    if (f.name == "label" || f.name == "height") continue;
    const auto same = fieldsNamed(l, f.name);
    ASSERT_EQ(same.size(), 1U) << f.name;
    EXPECT_EQ(same[0].offset, f.offset) << f.name;
    EXPECT_EQ(same[0].datatype, f.datatype) << f.name;
  }
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  ASSERT_EQ(l.data.size(), n * l.point_step);
  std::size_t differing = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* src = in.data.data() + (i / in.width) * in.row_step + (i % in.width) * in.point_step;
    differing += std::memcmp(src, l.data.data() + i * l.point_step, in.point_step) != 0;
  }
  EXPECT_EQ(differing, 0U) << "input bytes changed in labelled";
}

// `labelled`: lazy; the input with label and height appended; every label is the point's
// membership in ground/obstacles of the same cloud; on a simulated hall, ground points sit
// at height 0 and obstacles above the ground.
TEST(FreeSpaceNodelet, LabelledCloudAgreesWithGroundObstaclesAndMeasuresHeight) {
  sendStaticTf("sensor_lab", 1.8);
  loadDetector("/t_lab/hfsd", {{"tf_timeout", "0.5"}});
  Feeder feed("/t_lab/points");
  EXPECT_EQ(masterSubscribers("/t_lab/points"), 0U) << "subscribed to points with nobody listening";
  {  // a scan with an `index` field: membership point by point
    hfsd_test::ScanOptions o;
    o.frame_id = "sensor_lab";
    const PointCloud2 cloud = hfsd_test::makeScan(o);
    Catcher<PointCloud2> labelled("/t_lab/labelled"), ground("/t_lab/ground"), obstacles("/t_lab/obstacles");
    ASSERT_TRUE(feed.waitSubscribed()) << "labelled does not count as an output";
    const ros::Time stamp = feed.publish(cloud);
    auto l = labelled.waitFor(stamp, kHung);
    auto g = ground.waitFor(stamp, kHung);
    auto ob = obstacles.waitFor(stamp, kHung);
    ASSERT_TRUE(l && g && ob) << "labelled " << bool(l) << " ground " << bool(g) << " obstacles " << bool(ob);
    PointCloud2 in = cloud;
    in.header.stamp = stamp;
    expectLabelledLayout(in, *l);
    std::set<std::uint32_t> in_ground, in_obstacles;
    for (const auto& [i, c] : indexOf(*g)) in_ground.insert(i);
    for (const auto& [i, c] : indexOf(*ob)) in_obstacles.insert(i);
    ASSERT_GT(in_ground.size(), 100U);
    ASSERT_GT(in_obstacles.size(), 10U);
    sensor_msgs::PointCloud2ConstIterator<std::uint8_t> label(*l, "label");
    sensor_msgs::PointCloud2ConstIterator<float> height(*l, "height");
    std::size_t n[3] = {0, 0, 0}, wrong = 0, bad_height = 0;
    for (std::uint32_t k = 0; k < l->width * l->height; ++k, ++label, ++height) {
      const auto i = static_cast<std::uint32_t>(hfsd_test::readAs(*l, k / l->width, k % l->width, "index"));
      const std::uint8_t expected = in_ground.count(i) ? 1 : in_obstacles.count(i) ? 2 : 0;
      wrong += *label != expected;
      if (*label < 3) ++n[*label];
      bad_height += (*label == 0) != std::isnan(*height);  // NaN exactly for invalid points
    }
    EXPECT_EQ(wrong, 0U) << "labels that are not the point's ground/obstacles membership";
    EXPECT_EQ(bad_height, 0U) << "a valid point without a height, or an invalid one with one";
    EXPECT_EQ(n[1], in_ground.size());
    EXPECT_EQ(n[2], in_obstacles.size());
  }
  EXPECT_TRUE(waitFor([&] { return feed.subscribers() == 0; }, kHung)) << "kept the subscription after all left";

  {  // the simulated hall (organized OS0-64, ouster-ros layout with the ground truth, uint32 gt_label)
    namespace sim = hfsd::sim;
    sim::SimOptions so;
    so.seed = 3;
    const sim::SimCloud simulated = sim::simulate(sim::makeScene("hall", 3), sim::sensorSpec("os0-64"), so);
    PointCloud2 cloud;
    hfsd::ros_conversion::toCloudMsg(sim::pack(simulated, sim::PointLayout::OusterRos48, true), cloud);
    cloud.header.frame_id = "sensor_lab_sim";
    ASSERT_EQ(fieldsNamed(cloud, "gt_label").size(), 1U);
    ASSERT_EQ(fieldsNamed(cloud, "label").size(), 0U) << "the simulator's ground truth is gt_label, not label";
    // A cloud with a field of its own named `label` (the ground truth renamed, as hfsd_sim
    // named it before gt_label): labelled hides it (its bytes stay) and appends its own.
    for (auto& f : cloud.fields) {
      if (f.name == "gt_label") f.name = "label";
    }
    geometry_msgs::TransformStamped ts =
        tf2::eigenToTransform(Eigen::Isometry3d(simulated.sensor_to_base.cast<double>()));
    ts.header.stamp = ros::Time::now();
    ts.header.frame_id = "base_link";
    ts.child_frame_id = "sensor_lab_sim";
    g_process->transforms.push_back(ts);
    g_process->tf->sendTransform(g_process->transforms);

    Catcher<PointCloud2> labelled("/t_lab/labelled"), ground("/t_lab/ground"), obstacles("/t_lab/obstacles");
    ASSERT_TRUE(feed.waitSubscribed());
    const ros::Time stamp = feed.publish(cloud);
    auto l = labelled.waitFor(stamp, kHung);
    auto g = ground.waitFor(stamp, kHung);
    auto ob = obstacles.waitFor(stamp, kHung);
    ASSERT_TRUE(l && g && ob) << "labelled " << bool(l) << " ground " << bool(g) << " obstacles " << bool(ob);
    cloud.header.stamp = stamp;
    // The input's own `label` is hidden (its bytes stay): `label` means the detector's.
    expectLabelledLayout(cloud, *l);
    sensor_msgs::PointCloud2ConstIterator<std::uint8_t> label(*l, "label");
    sensor_msgs::PointCloud2ConstIterator<float> height(*l, "height");
    std::size_t n[4] = {0, 0, 0, 0}, ground_off = 0, obstacle_above = 0, obstacle_far_below = 0, bad_nan = 0;
    std::vector<float> obstacle_heights;
    for (std::uint32_t k = 0; k < l->width * l->height; ++k, ++label, ++height) {
      const std::uint8_t c = *label;
      ASSERT_LE(c, hfsd::kTerrain);
      ++n[c];
      bad_nan += (c == 0) != std::isnan(*height);
      if (hfsd::isGround(c)) ground_off += !(std::abs(*height) < 0.01F);  // one point per pixel: its own ground
      if (c == 2) {
        obstacle_heights.push_back(*height);
        obstacle_above += *height > 0.05F;
        obstacle_far_below += *height < -0.5F;
      }
    }
    EXPECT_EQ(bad_nan, 0U);
    EXPECT_EQ(n[1] + n[3], static_cast<std::size_t>(g->width) * g->height) << "ground: paved and terrain";
    EXPECT_EQ(n[2], static_cast<std::size_t>(ob->width) * ob->height);
    ASSERT_GT(n[1], 1000U);
    ASSERT_GT(n[2], 1000U);
    EXPECT_EQ(ground_off, 0U) << "ground points more than 1 cm off their own local ground";
    std::sort(obstacle_heights.begin(), obstacle_heights.end());
    const float median = obstacle_heights[obstacle_heights.size() / 2];
    std::printf(
        "labelled (hall): %zu invalid, %zu ground, %zu obstacle; obstacles above 5 cm %.1f %%, below -0.5 m "
        "%.2f %%, median height %.2f m\n",
        n[0], n[1], n[2], 100.0 * obstacle_above / n[2], 100.0 * obstacle_far_below / n[2], median);
    // Walls, racks and pallets stand on the floor: nearly all of their points are above it.
    EXPECT_GT(obstacle_above, n[2] * 9 / 10);
    EXPECT_LT(obstacle_far_below, n[2] / 100);
    EXPECT_GT(median, 0.3F);
  }
}

TEST(FreeSpaceNodelet, OutOfRangeValuesAreRefusedNotClamped) {
  LogCatcher log;
  sendStaticTf("sensor_refuse", 1.8);
  loadDetector("/t_refuse/hfsd", {{"normal_z_min", "1.5"}});
  EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::ERROR, "normal_z_min: 1.5 is outside [0, 1]"));
  Catcher<PointCloud2> ground("/t_refuse/ground");
  Feeder feed("/t_refuse/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_refuse";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  const Eigen::Isometry3d T = sensorToBase(1.8);
  const std::size_t expected = coreResult(cloud, T).n_ground;  // the defaults
  ASSERT_GT(expected, 0U);
  auto g0 = ground.waitFor(feed.publish(cloud));
  ASSERT_TRUE(g0);
  EXPECT_EQ(g0->width, expected) << "a refused start-up value (clamped to 1.0: no ground) was used";

  auto cfg = reconfigure("/t_refuse/hfsd", {{"normal_z_min", 1.5}});
  EXPECT_DOUBLE_EQ(doubleOf(cfg, "normal_z_min"), 0.9) << "clamped instead of refused";
  cfg = reconfigure("/t_refuse/hfsd", {{"grid_size", -3.0}});
  EXPECT_DOUBLE_EQ(doubleOf(cfg, "grid_size"), 40.0) << "clamped instead of refused";
  EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::ERROR, "grid_size: -3 is outside [1e-06, 100000]"));
  auto g1 = ground.waitFor(feed.publish(cloud));
  ASSERT_TRUE(g1);
  EXPECT_EQ(g1->width, expected) << "a refused live change altered the detector";

  // The limits rqt_reconfigure and dynparam show: the parameter description carries the
  // table's range of every number.
  std::mutex m;
  dynamic_reconfigure::ConfigDescriptionConstPtr description;
  ros::NodeHandle nh;
  ros::Subscriber sub = nh.subscribe<dynamic_reconfigure::ConfigDescription>(
      "/t_refuse/hfsd/parameter_descriptions", 1, [&](const dynamic_reconfigure::ConfigDescriptionConstPtr& d) {
        std::lock_guard<std::mutex> lock(m);
        description = d;
      });
  ASSERT_TRUE(waitFor(
      [&] {
        std::lock_guard<std::mutex> lock(m);
        return description != nullptr;
      },
      kHung))
      << "no parameter description";
  std::lock_guard<std::mutex> lock(m);
  std::size_t numbers = 0;
  for (const auto& d : description->min.doubles) {
    const hfsd::ParamSpec* p = hfsd::nodeletParamTable().find(d.name);
    ASSERT_NE(p, nullptr) << d.name;
    EXPECT_EQ(d.value, p->min) << d.name;
    ++numbers;
  }
  for (const auto& d : description->max.doubles)
    EXPECT_EQ(d.value, hfsd::nodeletParamTable().find(d.name)->max) << d.name;
  for (const auto& i : description->max.ints) {
    EXPECT_EQ(i.value, static_cast<int>(hfsd::nodeletParamTable().find(i.name)->max)) << i.name;
    ++numbers;
  }
  EXPECT_GT(numbers, 30U);
}

// hfsd/GridFusionNodelet's parameters go through its table at start-up, as the detector's: a
// value outside its range is refused (the default used and written back), an unknown name
// gets a did-you-mean warning.
TEST(GridFusionNodelet, StartUpParametersAreChecked) {
  LogCatcher log;
  flushLog(log);
  ros::param::set("/t_fuse_check/fusion/inputs", std::vector<std::string>{"/t_fuse_check/a/free_space_grid"});
  ros::param::set("/t_fuse_check/fusion/tf_queue_size", 0);
  ros::param::set("/t_fuse_check/fusion/max_age", std::string("long"));
  ros::param::set("/t_fuse_check/fusion/grid_sise", 20.0);
  ASSERT_TRUE(g_process->loader->load("/t_fuse_check/fusion", "hfsd/GridFusionNodelet", {}, {}));
  EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::ERROR,
                          "refused parameter ~tf_queue_size: 0 is outside [1, 1000]; using the default 2"));
  EXPECT_TRUE(log.waitFor(rosgraph_msgs::Log::ERROR, "refused parameter ~max_age: 'long' is not a number"));
  EXPECT_TRUE(
      log.waitFor(rosgraph_msgs::Log::WARN, "unknown parameter ~grid_sise is ignored (did you mean grid_size?)"));
  int written = 0;
  EXPECT_TRUE(ros::param::get("/t_fuse_check/fusion/tf_queue_size", written));
  EXPECT_EQ(written, 2) << "the default in use is not on the parameter server";
  EXPECT_TRUE(g_process->loader->unload("/t_fuse_check/fusion"));
}

// Start-up: every private parameter is checked for its type and range, alone and together;
// a refused one is an error naming the value and the default used instead, which is written
// back to the parameter server; an unknown name gets a warning with the closest known one.
TEST(FreeSpaceNodelet, StartUpParametersAreCheckedByTypeRangeAndName) {
  LogCatcher log;
  sendStaticTf("sensor_start", 1.8);
  const std::string node = "/t_start/hfsd";
  loadDetector(node, {{"height_tolerance", "abc"},  // a string for a number
                      {"threads", "2.5"},           // a fraction for an integer: not rounded
                      {"method", "bogus"},          // not one of the choices
                      {"min_range", "10.0"},        // alone fine, together with max_range not
                      {"max_range", "5.0"},
                      {"height_tolernce", "0.2"}});  // a typo
  using rosgraph_msgs::Log;
  EXPECT_TRUE(
      log.waitFor(Log::ERROR, "refused parameter ~height_tolerance: 'abc' is not a number; using the default 0.1"));
  EXPECT_TRUE(log.waitFor(Log::ERROR, "refused parameter ~threads: '2.5' is not an integer; using the default 1"));
  EXPECT_TRUE(log.waitFor(Log::ERROR, "refused parameter ~method: 'bogus' is not one of"));
  EXPECT_TRUE(log.waitFor(Log::ERROR, "; using the default local"));
  EXPECT_TRUE(log.waitFor(Log::ERROR, "refused parameter ~min_range: 10"));
  EXPECT_TRUE(log.waitFor(Log::WARN, "unknown parameter ~height_tolernce is ignored (did you mean height_tolerance?)"));
  EXPECT_EQ(log.count(Log::ERROR, "refused parameter ~max_range"), 0U) << "both of a conflicting pair reverted";
  EXPECT_EQ(log.count(Log::WARN, "unknown parameter ~height_tolerance "), 0U) << "a known name called unknown";

  // The values in use are on the parameter server, with the table's types.
  double height_tolerance = -1.0, min_range = -1.0, max_range = -1.0;
  int threads = -1;
  std::string method;
  EXPECT_TRUE(ros::param::get(node + "/height_tolerance", height_tolerance));
  EXPECT_DOUBLE_EQ(height_tolerance, 0.1);
  EXPECT_TRUE(ros::param::get(node + "/threads", threads));
  EXPECT_EQ(threads, 1);
  EXPECT_TRUE(ros::param::get(node + "/method", method));
  EXPECT_EQ(method, "local");
  EXPECT_TRUE(ros::param::get(node + "/min_range", min_range));
  EXPECT_DOUBLE_EQ(min_range, 0.0);
  EXPECT_TRUE(ros::param::get(node + "/max_range", max_range));
  EXPECT_DOUBLE_EQ(max_range, 5.0);

  // And the detector runs on them: the defaults but max_range 5.
  Catcher<PointCloud2> ground("/t_start/ground");
  Feeder feed("/t_start/points");
  ASSERT_TRUE(feed.waitSubscribed());
  hfsd_test::ScanOptions o;
  o.frame_id = "sensor_start";
  const PointCloud2 cloud = hfsd_test::makeScan(o);
  hfsd::Params expected_params;
  expected_params.max_range = 5.0F;
  const std::size_t expected = coreResult(cloud, sensorToBase(1.8), expected_params).n_ground;
  ASSERT_GT(expected, 0U);
  ASSERT_NE(expected, coreResult(cloud, sensorToBase(1.8)).n_ground) << "max_range 5 changes nothing on this scan";
  auto g = ground.waitFor(feed.publish(cloud));
  ASSERT_TRUE(g);
  EXPECT_EQ(g->width, expected);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_ros_nodelet");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);  // test subscribers' callbacks
  spinner.start();
  int result = 1;
  {
    Process process;
    g_process = &process;
    process.tf = std::make_unique<tf2_ros::StaticTransformBroadcaster>();
    process.loader = std::make_unique<nodelet::Loader>(
        boost::function<boost::shared_ptr<nodelet::Nodelet>(const std::string&)>(&createInstance));
    result = RUN_ALL_TESTS();
    process.loader->clear();
    process.loader.reset();
    g_process = nullptr;
  }
  spinner.stop();
  ros::shutdown();
  return result;
}
