// hfsd/FreeSpaceNodelet, the pipeline: receive a cloud -> view it (zero-copy) -> look up
// sensor -> target_frame -> detect -> build the outputs somebody listens to -> publish.
// Settings (the parameter table behind dynamic_reconfigure) live in nodelet_settings.*, the
// diagnostics and log throttling in nodelet_diagnostics.*, the output messages in
// nodelet_outputs.*; the algorithm lives in the core.
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nodelet_topic_tools/nodelet_lazy.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include "hfsd/HFSDConfig.h"
#include "hfsd/free_space_detector.hpp"
#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros/grid_conversion.hpp"
#include "ros/nodelet_diagnostics.hpp"
#include "ros/nodelet_outputs.hpp"
#include "ros/nodelet_settings.hpp"
#include "ros/published_messages.hpp"

namespace hfsd {

class FreeSpaceNodelet : public nodelet_topic_tools::NodeletLazy, public PublishedMessages {
 public:
  ~FreeSpaceNodelet() override {
    // Stop the callers first: reconfigure server, timer, subscriber all reference us.
    server_.reset();
    diag_timer_.stop();
    sub_.shutdown();
  }

 private:
  void onInit() override {
    NodeletLazy::onInit();  // nh_, pnh_ (multi-threaded queue unless ~use_multithread_callback false)
    // Read once at load (not reconfigurable), through the table: a refused value keeps the default.
    const ParamSet once = readAtLoad(*pnh_, {"queue_size", "error_log_period"},
                                     [this](const std::string& e) { NODELET_ERROR("%s", e.c_str()); });
    queue_size_ = once.wrapper.queue_size;
    diagnostics_.setLogPeriod(once.wrapper.error_log_period);

    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, *nh_);

    {
      // Held until every publisher is assigned: a subscriber that connects meanwhile makes
      // NodeletLazy subscribe to `points`, and a cloud arriving then must see the publishers.
      std::lock_guard<std::mutex> lock(state_mutex_);
      ground_pub_ = advertise<sensor_msgs::PointCloud2>(*nh_, "ground", 1);
      obstacles_pub_ = advertise<sensor_msgs::PointCloud2>(*nh_, "obstacles", 1);
      labels_pub_ = advertise<sensor_msgs::Image>(*nh_, "labels", 1);
      labels_color_pub_ = advertise<sensor_msgs::Image>(*nh_, "labels_color", 1);
      normals_pub_ = advertise<sensor_msgs::Image>(*nh_, "normals", 1);
      grid_pub_ = advertise<nav_msgs::OccupancyGrid>(*nh_, "free_space_grid", 1);
      markers_pub_ = advertise<visualization_msgs::MarkerArray>(*nh_, "obstacle_clusters", 1);
      clusters_cloud_pub_ = advertise<sensor_msgs::PointCloud2>(*nh_, "obstacle_clusters_cloud", 1);
    }

    updater_ = std::make_unique<diagnostic_updater::Updater>(*nh_, *pnh_, getName());
    updater_->setHardwareID(nh_->resolveName("points"));
    updater_->add("clouds", [this](diagnostic_updater::DiagnosticStatusWrapper& stat) { diagnostics_.report(stat, subscribed_); });
    diag_timer_ = nh_->createTimer(ros::Duration(0.5), [this](const ros::TimerEvent&) {
      try {
        // Updater::update() waits until ros::Time reaches its next due time: after a jump
        // back (a looping rosbag with use_sim_time) that is one bag length of silence.
        const ros::Time now = ros::Time::now();
        const bool jumped = now < last_diag_time_;
        last_diag_time_ = now;
        if (jumped) {
          updater_->force_update();
        } else {
          updater_->update();
        }
      } catch (const std::exception& e) {
        NODELET_ERROR_THROTTLE(10.0, "diagnostics update failed: %s", e.what());
      }
    });

    // The first callback (inside setCallback) applies the parameter server's values.
    config_ = HFSDConfig::__getDefault__();
    server_ = std::make_unique<dynamic_reconfigure::Server<HFSDConfig>>(*pnh_);
    server_->setCallback([this](HFSDConfig& config, std::uint32_t level) { reconfigure(config, level); });

    NODELET_INFO("ready: points '%s' -> ground/obstacles in '%s' (method %s, sensor %s)",
                 nh_->resolveName("points").c_str(), settings().target_frame.c_str(), config_.method.c_str(),
                 config_.sensor.c_str());
    onInitPostProcess();  // subscribes right away when ~lazy is false
  }

  // NodeletLazy calls these with its connection mutex held.
  void subscribe() override {
    try {
      sub_ = nh_->subscribe("points", static_cast<std::uint32_t>(queue_size_), &FreeSpaceNodelet::cloudCallback,
                            this, ros::TransportHints().tcpNoDelay());
      subscribed_ = true;
    } catch (const std::exception& e) {  // e.g. an invalid remapped name: report, never throw into roscpp
      NODELET_ERROR("cannot subscribe to '%s': %s", nh_->resolveName("points").c_str(), e.what());
    }
  }
  void unsubscribe() override {
    sub_.shutdown();
    subscribed_ = false;
  }

  // ----------------------------------------------------------------------- the story
  void cloudCallback(const sensor_msgs::PointCloud2ConstPtr& msg) {
    try {
      if (diagnostics_.isRepeatedDelivery(msg)) return;  // the same object again: skipped
      diagnostics_.received();
      noticeTimeJump();
      const CloudView view = ros_conversion::viewOf(*msg);  // zero-copy, throws on a bad layout
      const std::string header_problem = checkHeader(msg->header);
      if (!header_problem.empty()) throw InvalidInput(header_problem);
      const Settings s = settings();

      Eigen::Isometry3d sensor_to_target;
      if (!lookupSensorToTarget(msg->header, s, sensor_to_target)) return;
      // Looked up before the detector is locked (it may wait tf_timeout); a miss costs the grid only.
      const std::optional<Eigen::Isometry3d> target_to_grid =
          grid_pub_.getNumSubscribers() > 0 ? lookupTargetToGrid(msg->header, s) : std::nullopt;

      std::lock_guard<std::mutex> lock(state_mutex_);  // the detector's buffers are shared state
      keepNormals(normals_pub_.getNumSubscribers() > 0);
      const auto t0 = std::chrono::steady_clock::now();
      const Result& result = detector_.detect(view, sensor_to_target.cast<float>());
      Outputs out = buildOutputs(*msg, view, result, s, sensor_to_target, target_to_grid, wanted(), builders_);
      // Processing time: detection and building the messages. Publishing is not in it: to an
      // out-of-process subscriber roscpp serializes the message inside publish().
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      send(out);

      diagnostics_.processed(ms, result.n_ground + result.n_obstacle == 0);
      if (result.n_ground + result.n_obstacle == 0 && throttle("no valid return")) {
        // Published anyway (empty outputs): "no free space seen" is the truth for this cloud.
        NODELET_WARN("cloud from '%s' (%u x %u) has no valid return: every point is NaN, Inf, (0, 0, 0) or "
                     "outside [min_range, max_range]",
                     msg->header.frame_id.c_str(), msg->width, msg->height);
      }
      if (s.log_clouds) logCloud(*msg, result, ms);
    } catch (const InvalidInput& e) {
      diagnostics_.dropped(Drop::Malformed, e.what());
      if (throttle(e.what())) {
        NODELET_ERROR("dropped cloud from '%s' (%u x %u): %s", msg->header.frame_id.c_str(), msg->width,
                      msg->height, e.what());
      }
    } catch (const std::exception& e) {
      diagnostics_.dropped(Drop::Exception, e.what());
      if (throttle(e.what())) NODELET_ERROR("dropped cloud from '%s': %s", msg->header.frame_id.c_str(), e.what());
    } catch (...) {
      diagnostics_.dropped(Drop::Exception, "unknown exception");
      if (throttle("unknown exception")) {
        NODELET_ERROR("dropped cloud from '%s': unknown exception", msg->header.frame_id.c_str());
      }
    }
  }

  bool throttle(const std::string& problem) { return diagnostics_.shouldLog(problem); }

  /// ros::Time going backwards (a looping rosbag with use_sim_time) is reported once per
  /// jump. tf2_ros's TransformListener clears the tf buffer itself when the first tf message
  /// after the jump arrives ("Detected jump back in time ... Clearing TF buffer"), and a
  /// lookup waiting meanwhile sees the fresh transforms; clearing here as well could drop
  /// those again. The detector keeps no state across clouds; diagnostics: see diag_timer_.
  void noticeTimeJump() {
    const double back = diagnostics_.timeJumpBack(ros::Time::now());
    if (back > 0.0) {
      NODELET_WARN("ros::Time jumped back by %.3f s (a looping rosbag?): transforms from before the jump are "
                   "discarded, clouds are processed again once tf arrives for the new time",
                   back);
    }
  }

  /// sensor -> target_frame at the cloud's stamp; identity when the frames are equal.
  bool lookupSensorToTarget(const std_msgs::Header& header, const Settings& s, Eigen::Isometry3d& out) {
    const std::string source = stripSlash(header.frame_id);
    if (source == s.target_frame) {
      out = Eigen::Isometry3d::Identity();
      return true;
    }
    try {
      out = tf2::transformToEigen(
          tf_buffer_->lookupTransform(s.target_frame, source, header.stamp, ros::Duration(s.tf_timeout)));
      return true;
    } catch (const tf2::TransformException& e) {
      diagnostics_.dropped(Drop::Tf, e.what());
      if (throttle("tf " + source + " -> " + s.target_frame + ": " + e.what())) {
        NODELET_WARN("dropped cloud: no transform from '%s' to '%s' at t = %.3f: %s", source.c_str(),
                     s.target_frame.c_str(), header.stamp.toSec(), e.what());
      }
      return false;
    }
  }

  /// The normals image costs time; the detector makes it only while it is wanted.
  void keepNormals(bool keep) {
    if (detector_.params().keep_normals == keep) return;
    Params p = detector_.params();
    p.keep_normals = keep;
    detector_.setParams(p);
  }

  /// Publishes the messages; they are never touched again.
  void send(const Outputs& o) {
    if (keep_published_) {
      std::lock_guard<std::mutex> lock(published_mutex_);
      const auto keep = [this](const char* topic, const boost::shared_ptr<const void>& m) {
        if (m) last_published_[topic] = m;
      };
      keep("ground", o.ground);
      keep("obstacles", o.obstacles);
      keep("labels", o.labels);
      keep("labels_color", o.labels_color);
      keep("normals", o.normals);
      keep("free_space_grid", o.grid);
      keep("obstacle_clusters", o.markers);
      keep("obstacle_clusters_cloud", o.clusters_cloud);
    }
    if (o.ground) ground_pub_.publish(o.ground);
    if (o.obstacles) obstacles_pub_.publish(o.obstacles);
    if (o.labels) labels_pub_.publish(o.labels);
    if (o.labels_color) labels_color_pub_.publish(o.labels_color);
    if (o.normals) normals_pub_.publish(o.normals);
    if (o.grid) grid_pub_.publish(o.grid);
    if (o.markers) markers_pub_.publish(o.markers);
    if (o.clusters_cloud) clusters_cloud_pub_.publish(o.clusters_cloud);
  }

  /// Which outputs have a subscriber now.
  WantedOutputs wanted() const {
    WantedOutputs w;
    w.ground = ground_pub_.getNumSubscribers() > 0;
    w.obstacles = obstacles_pub_.getNumSubscribers() > 0;
    w.labels = labels_pub_.getNumSubscribers() > 0;
    w.labels_color = labels_color_pub_.getNumSubscribers() > 0;
    w.normals = normals_pub_.getNumSubscribers() > 0;
    w.grid = grid_pub_.getNumSubscribers() > 0;
    w.markers = markers_pub_.getNumSubscribers() > 0;
    w.clusters_cloud = clusters_cloud_pub_.getNumSubscribers() > 0;
    return w;
  }

  /// target_frame -> grid_frame at the cloud's stamp (identity without grid_frame): the grid is
  /// centred on the vehicle, the target_frame origin. Without the transform only the grid is
  /// skipped (counted, warned).
  std::optional<Eigen::Isometry3d> lookupTargetToGrid(const std_msgs::Header& header, const Settings& s) {
    if (s.grid_frame.empty() || s.grid_frame == s.target_frame) return Eigen::Isometry3d::Identity();
    try {
      return tf2::transformToEigen(
          tf_buffer_->lookupTransform(s.grid_frame, s.target_frame, header.stamp, ros::Duration(s.tf_timeout)));
    } catch (const tf2::TransformException& e) {
      diagnostics_.gridSkippedTf();
      if (throttle("grid tf " + s.target_frame + " -> " + s.grid_frame + ": " + e.what())) {
        NODELET_WARN("no free_space_grid: no transform from '%s' to grid_frame '%s' at t = %.3f: %s",
                     s.target_frame.c_str(), s.grid_frame.c_str(), header.stamp.toSec(), e.what());
      }
      return std::nullopt;
    }
  }

  void logCloud(const sensor_msgs::PointCloud2& in, const Result& r, double ms) {
    const std::size_t valid = r.n_ground + r.n_obstacle;
    NODELET_INFO("cloud %.3f '%s': %zu points, %zu valid, ground %zu (%.1f %% of valid), obstacles %zu, %.1f ms",
                 in.header.stamp.toSec(), in.header.frame_id.c_str(), r.n_points, valid, r.n_ground,
                 valid ? 100.0 * static_cast<double>(r.n_ground) / static_cast<double>(valid) : 0.0,
                 r.n_obstacle, ms);
  }

  // ----------------------------------------------------------------------- parameters
  void reconfigure(HFSDConfig& config, std::uint32_t /*level*/) {
    try {
      const Settings s = settingsFrom(config);  // throws InvalidInput on a value we cannot use
      std::lock_guard<std::mutex> lock(state_mutex_);
      Params p = s.params;
      p.keep_normals = detector_.params().keep_normals;
      detector_.setParams(p);
      builders_.grid.setParams(s.grid);
      builders_.clusters.setParams(s.clusters);
      settings_ = s;
      config_ = config;
    } catch (const std::exception& e) {
      NODELET_ERROR("refused parameter change: %s; keeping the previous values", e.what());
      std::lock_guard<std::mutex> lock(state_mutex_);
      config = config_;  // the server publishes (and stores) what we actually use
    }
  }

  Settings settings() {
    std::lock_guard<std::mutex> lock(state_mutex_);
    return settings_;
  }

  int queue_size_ = ParamSet().wrapper.queue_size;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;

  std::mutex state_mutex_;  // detector_, builders_, settings_, config_,
                            // publishers during onInit
  FreeSpaceDetector detector_;
  OutputBuilders builders_;
  Settings settings_;
  HFSDConfig config_;
  ros::Publisher ground_pub_, obstacles_pub_, labels_pub_, labels_color_pub_, normals_pub_;
  ros::Publisher grid_pub_, markers_pub_, clusters_cloud_pub_;
  ros::Subscriber sub_;           // touched only by NodeletLazy's connection callbacks
  std::atomic<bool> subscribed_{false};

  NodeletDiagnostics diagnostics_;  // thread-safe on its own
  ros::Time last_diag_time_;  // only the diagnostics timer touches it
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::Timer diag_timer_;

  std::unique_ptr<dynamic_reconfigure::Server<HFSDConfig>> server_;

  std::atomic<bool> keep_published_{false};
  mutable std::mutex published_mutex_;
  std::map<std::string, boost::shared_ptr<const void>> last_published_;  // see PublishedMessages

 public:
  void keepPublished(bool keep) override {
    std::lock_guard<std::mutex> lock(published_mutex_);
    keep_published_ = keep;
    if (!keep) last_published_.clear();
  }
  std::map<std::string, boost::shared_ptr<const void>> lastPublished() const override {
    std::lock_guard<std::mutex> lock(published_mutex_);
    return last_published_;
  }
};

}  // namespace hfsd

PLUGINLIB_EXPORT_CLASS(hfsd::FreeSpaceNodelet, nodelet::Nodelet)
