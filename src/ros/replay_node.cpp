// hfsd_replay: publishes KITTI .bin files, PCD files (organized or not) or simulated scenes
// (hfsd_sim, with a per-point ground-truth SemanticKITTI class in a `gt_label` field) as sensor_msgs/PointCloud2 at a
// fixed rate, plus the static base_frame -> frame_id transform, so the package demos and
// tests itself without a rosbag.
//
// Private parameters:
//   path        "" (simulate) | a .bin / .pcd file | a directory searched recursively for them
//   scene       hall | yard | flat | dock | hall_pit | trail (simulation; default hall)
//   seed        scene and noise seed            (default 1)
//   sim_sensor  hdl64 | os0-128 | os1-128 | os0-64 | vlp16 | pandar64   (default os0-128)
//   sim_layout  xyz12 | kitti16 | ouster_pcd22 | ouster_ros48 | float64_xyz (default ouster_ros48)
//   sim_frames  distinct simulated clouds, the vehicle moving sim_step m along x between them (1)
//   sim_step    m (default 1, as hfsd_sim --step); sim_noise: range noise sigma, m (default 0.01)
//   rate        Hz (default 10); loop: start over after the last cloud (default true)
//   max_clouds  exit after publishing this many (0 = never; default 0)
//   wait_for_subscriber  do not publish before someone subscribes to `points` (default true)
//   frame_id    frame of the clouds (default lidar); base_frame (default base_link)
//   x y z roll pitch yaw   sensor pose in base_frame, m and rad (simulation: also the mount it
//                          simulates; default z = 1.8 there, 0 for files)
//   publish_tf  publish the static base_frame -> frame_id transform (default true)
//
// Exit: 0 done, 1 a failure (one line on stderr naming it: e.g. a file that cannot be read,
// found at start-up before waiting for a subscriber), 2 an unknown argument (usage).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include "io/kitti.hpp"
#include "io/pcd.hpp"
#include "ros/cloud_conversion.hpp"
#include "sim/simulator.hpp"
#include "node_main.hpp"

namespace fs = std::filesystem;

namespace {

bool hasExtension(const fs::path& p, const char* ext) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e == ext;
}

std::vector<std::string> collectFiles(const std::string& path) {
  std::vector<std::string> files;
  const fs::path p(path);
  if (fs::is_directory(p)) {
    for (const auto& entry : fs::recursive_directory_iterator(p, fs::directory_options::follow_directory_symlink)) {
      if (entry.is_regular_file() && (hasExtension(entry.path(), ".bin") || hasExtension(entry.path(), ".pcd"))) {
        files.push_back(entry.path().string());
      }
    }
    std::sort(files.begin(), files.end());
  } else if (fs::exists(p)) {
    files.push_back(path);
  }
  return files;
}

/// A KITTI velodyne .bin (float32 x, y, z, remission per point, unorganized) or a PCD file.
bool loadFile(const std::string& path, sensor_msgs::PointCloud2& msg, std::string& error) {
  try {
    hfsd::ros_conversion::toCloudMsg(
        hasExtension(path, ".pcd") ? hfsd::io::readPcd(path) : hfsd::io::kittiPoints(hfsd::io::readKittiBin(path)),
        msg);
    return true;
  } catch (const hfsd::io::DataError& e) {
    error = e.what();
    return false;
  }
}

/// The clouds to publish: files (loaded when published) or simulated ones (made once).
class Source {
 public:
  virtual ~Source() = default;
  virtual std::size_t size() const = 0;
  /// Fills `msg` (data and fields) with cloud i; false (and a message) when it cannot.
  virtual bool get(std::size_t i, sensor_msgs::PointCloud2& msg, std::string& error) = 0;
  virtual std::string name(std::size_t i) const = 0;
};

class FileSource : public Source {
 public:
  /// Loads the files in order until one loads (kept for the first get()); throws
  /// std::runtime_error naming the file and the problem when none does, so a bad file is
  /// refused at start-up, not after a subscriber came.
  explicit FileSource(std::vector<std::string> files) : files_(std::move(files)) {
    std::string error;
    for (first_ = 0; first_ < files_.size(); ++first_) {
      if (loadFile(files_[first_], first_msg_, error)) {
        have_first_ = true;
        return;
      }
    }
    throw std::runtime_error(files_.size() == 1 ? error
                                                : "none of the " + std::to_string(files_.size()) +
                                                      " files can be read (the last: " + error + ")");
  }
  std::size_t size() const override { return files_.size(); }
  /// The first loadable file.
  std::size_t first() const { return first_; }
  bool get(std::size_t i, sensor_msgs::PointCloud2& msg, std::string& error) override {
    if (i == first_ && have_first_) {
      msg = std::move(first_msg_);
      first_msg_ = sensor_msgs::PointCloud2();
      have_first_ = false;
      return true;
    }
    return loadFile(files_[i], msg, error);
  }
  std::string name(std::size_t i) const override { return files_[i]; }

 private:
  std::vector<std::string> files_;
  std::size_t first_ = 0;
  sensor_msgs::PointCloud2 first_msg_;
  bool have_first_ = false;
};

class SimSource : public Source {
 public:
  SimSource(const std::string& scene_name, std::uint32_t seed, const std::string& sensor, const std::string& layout,
            int frames, double step, double noise, const hfsd::sim::SimOptions& mount)
      : scene_name_(scene_name) {
    namespace sim = hfsd::sim;
    const sim::Scene scene = sim::makeScene(scene_name, seed);
    const sim::SensorSpec spec = sim::sensorSpec(sensor);
    sim::PointLayout point_layout = sim::PointLayout::OusterRos48;
    bool known = false;
    for (const sim::PointLayout l : sim::allPointLayouts()) {
      if (layout == sim::toString(l)) {
        point_layout = l;
        known = true;
      }
    }
    if (!known) throw std::invalid_argument("unknown sim_layout '" + layout + "'");
    for (int k = 0; k < std::max(frames, 1); ++k) {
      sim::SimOptions o = mount;
      o.seed = seed + static_cast<std::uint32_t>(k);
      o.range_noise_sigma = static_cast<float>(noise);
      o.base_to_world = Eigen::Isometry3f::Identity();
      o.base_to_world.translate(Eigen::Vector3f(static_cast<float>(step * k), 0.0F, 0.0F));
      const sim::SimCloud cloud = sim::simulate(scene, spec, o);
      sensor_to_base_ = cloud.sensor_to_base;
      const sim::PackedCloud packed = sim::pack(cloud, point_layout, /*with_label_field=*/true);
      sensor_msgs::PointCloud2 msg;
      hfsd::ros_conversion::toCloudMsg(packed, msg);
      clouds_.push_back(std::move(msg));
    }
  }
  std::size_t size() const override { return clouds_.size(); }
  bool get(std::size_t i, sensor_msgs::PointCloud2& msg, std::string&) override {
    msg = clouds_[i];
    return true;
  }
  std::string name(std::size_t i) const override { return "sim " + scene_name_ + " #" + std::to_string(i); }
  const Eigen::Isometry3f& sensorToBase() const { return sensor_to_base_; }

 private:
  std::string scene_name_;
  std::vector<sensor_msgs::PointCloud2> clouds_;
  Eigen::Isometry3f sensor_to_base_ = Eigen::Isometry3f::Identity();
};

std::string usage() {
  char step[32];
  std::snprintf(step, sizeof step, "%g", static_cast<double>(hfsd::sim::kDefaultFrameStep));
  return std::string(
             "usage: hfsd_replay [_name:=value ...]   (rosrun hfsd hfsd_replay, or a node in a launch file)\n"
             "Publishes clouds on `points` at a fixed rate plus the static base_frame -> frame_id transform.\n"
             "Private parameters:\n"
             "  _path:=''        a .bin / .pcd file or a directory of them; empty: simulate a scene\n"
             "  _scene:=hall     hall | yard | flat | dock | hall_pit | trail (simulation)\n"
             "  _sim_sensor:=os0-128   hdl64 | os0-128 | os1-128 | os0-64 | vlp16 | pandar64\n"
             "  _sim_layout:=ouster_ros48   xyz12 | kitti16 | ouster_pcd22 | ouster_ros48 | float64_xyz\n"
             "  _sim_frames:=1 _sim_step:=") +
         step +
         " _sim_noise:=0.01 _seed:=1\n"
         "                   simulated clouds carry their ground truth (SemanticKITTI class, uint32)\n"
         "                   in a field `gt_label`; files are published with the fields they have\n"
         "  _rate:=10 _loop:=true _max_clouds:=0 _wait_for_subscriber:=true\n"
         "  _frame_id:=lidar _base_frame:=base_link _publish_tf:=true\n"
         "  _x:=0 _y:=0 _z:=1.8 _roll:=0 _pitch:=0 _yaw:=0   sensor pose in base_frame (m, rad);\n"
         "                   _z defaults to 1.8 for simulated scenes (the simulated mount), 0 for files\n"
         "With _wait_for_subscriber:=true it says so and waits until something subscribes to `points`.\n"
         "Private parameters set with _name:= stay on the master after the run and apply to the next\n"
         "one of the same node name (rosparam delete /hfsd_replay clears them).\n"
         "Exit: 0 done, 1 a failure (named on stderr), 2 an unknown option or argument.\n";
}

/// A failure: one line on stderr; returns 1.
int fail(const std::string& what) { return hfsd::ros_node::fail("hfsd_replay", what); }

geometry_msgs::TransformStamped staticTransform(const std::string& parent, const std::string& child,
                                                const Eigen::Isometry3d& child_to_parent) {
  geometry_msgs::TransformStamped t = tf2::eigenToTransform(child_to_parent);
  t.header.stamp = ros::Time::now();
  t.header.frame_id = parent;
  t.child_frame_id = child;
  return t;
}

int run() {
  ros::NodeHandle nh, pnh("~");
  const std::string path = pnh.param<std::string>("path", "");
  const double rate = pnh.param("rate", 10.0);
  const bool loop = pnh.param("loop", true);
  const int max_clouds = pnh.param("max_clouds", 0);
  const bool wait_for_subscriber = pnh.param("wait_for_subscriber", true);
  const std::string frame_id = pnh.param<std::string>("frame_id", "lidar");
  const std::string base_frame = pnh.param<std::string>("base_frame", "base_link");
  const bool publish_tf = pnh.param("publish_tf", true);
  const double default_z = path.empty() ? 1.8 : 0.0;
  const double x = pnh.param("x", 0.0), y = pnh.param("y", 0.0), z = pnh.param("z", default_z);
  const double roll = pnh.param("roll", 0.0), pitch = pnh.param("pitch", 0.0), yaw = pnh.param("yaw", 0.0);
  if (!(rate > 0.0)) {
    return fail("rate " + std::to_string(rate) + " must be > 0");
  }

  Eigen::Isometry3d sensor_to_base = Eigen::Isometry3d::Identity();
  sensor_to_base.translate(Eigen::Vector3d(x, y, z));
  sensor_to_base.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                        Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                        Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));

  std::unique_ptr<Source> source;
  std::string what;
  std::size_t start = 0;
  if (!path.empty()) {
    std::vector<std::string> files = collectFiles(path);
    if (files.empty()) {
      return fail("no .bin or .pcd file at '" + path + "'");
    }
    what = std::to_string(files.size()) + " file(s) from " + path;
    auto file_source = std::make_unique<FileSource>(std::move(files));  // throws when none can be read
    start = file_source->first();
    source = std::move(file_source);
  } else {
    const std::string scene = pnh.param<std::string>("scene", "hall");
    const std::string sensor = pnh.param<std::string>("sim_sensor", "os0-128");
    constexpr double kRadToDeg = 57.29577951308232;
    hfsd::sim::SimOptions mount;
    mount.mount_x = static_cast<float>(x);
    mount.mount_y = static_cast<float>(y);
    mount.mount_height = static_cast<float>(z);
    mount.roll_deg = static_cast<float>(roll * kRadToDeg);
    mount.pitch_deg = static_cast<float>(pitch * kRadToDeg);
    mount.yaw_deg = static_cast<float>(yaw * kRadToDeg);
    const int frames = pnh.param("sim_frames", 1);
    const ros::WallTime t0 = ros::WallTime::now();
    auto sim = std::make_unique<SimSource>(scene, static_cast<std::uint32_t>(pnh.param("seed", 1)), sensor,
                                           pnh.param<std::string>("sim_layout", "ouster_ros48"), frames,
                                           pnh.param("sim_step", static_cast<double>(hfsd::sim::kDefaultFrameStep)),
                                           pnh.param("sim_noise", 0.01), mount);
    sensor_to_base = sim->sensorToBase().cast<double>();  // exactly the mount it simulated
    what = "simulated scene '" + scene + "' seen by " + sensor + " (" + std::to_string(sim->size()) +
           " cloud(s), made in " + std::to_string(static_cast<int>((ros::WallTime::now() - t0).toSec() * 1000)) +
           " ms)";
    source = std::move(sim);
  }

  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>("points", 2);
  tf2_ros::StaticTransformBroadcaster tf_broadcaster;
  if (publish_tf) tf_broadcaster.sendTransform(staticTransform(base_frame, frame_id, sensor_to_base));
  ros::AsyncSpinner spinner(1);
  spinner.start();

  ROS_INFO("hfsd_replay: %s on %s, frame '%s', %.1f Hz%s", what.c_str(), pub.getTopic().c_str(), frame_id.c_str(), rate,
           loop ? ", looping" : "");
  if (wait_for_subscriber && pub.getNumSubscribers() == 0) {
    ROS_INFO("hfsd_replay: waiting for a subscriber to %s before publishing (_wait_for_subscriber:=false: at once)",
             pub.getTopic().c_str());
    while (ros::ok() && pub.getNumSubscribers() == 0) ros::WallDuration(0.02).sleep();
    if (ros::ok()) ROS_INFO("hfsd_replay: %s has a subscriber, publishing", pub.getTopic().c_str());
  }

  ros::Rate r(rate);
  int published = 0;
  std::size_t failures = 0;                           // in a row
  std::vector<bool> reported(source->size(), false);  // files whose failure was logged
  for (std::size_t i = start; ros::ok(); ++i) {
    if (i == source->size()) {
      if (!loop) break;
      i = 0;
    }
    auto msg = boost::make_shared<sensor_msgs::PointCloud2>();
    std::string error;
    if (!source->get(i, *msg, error)) {
      if (!reported[i]) ROS_ERROR("hfsd_replay: skipping '%s': %s", source->name(i).c_str(), error.c_str());
      reported[i] = true;
      if (++failures >= source->size()) {  // a whole pass without a cloud (files changed since start-up)
        return fail("no cloud could be loaded (" + error + ")");
      }
      continue;
    }
    failures = 0;
    msg->header.stamp = ros::Time::now();
    msg->header.frame_id = frame_id;
    pub.publish(msg);  // shared_ptr: zero-copy to nodelets in this process; never touched again
    ROS_DEBUG("hfsd_replay: published %s (%u x %u)", source->name(i).c_str(), msg->width, msg->height);
    if (max_clouds > 0 && ++published >= max_clouds) break;
    r.sleep();
  }
  ros::WallDuration(0.2).sleep();  // let the last message leave
  ROS_INFO("hfsd_replay: done");
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return hfsd::ros_node::nodeMain("hfsd_replay", argc, argv, usage(), run); }
