// hfsd/FreeSpaceNodelet: subscribe a cloud, look up sensor -> target_frame, run the core,
// publish ground / obstacles / labels / normals, and the free-space grid and obstacle
// clusters built from the same result. Everything else (conversion, output building) lives in
// cloud_conversion.cpp and grid_conversion.cpp; the algorithm lives in the core.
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
#include "hfsd/ros/cloud_conversion.h"
#include "hfsd/ros/grid_conversion.h"

namespace hfsd {

namespace {

std::string stripSlash(const std::string& frame) {
  return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame;
}

/// What one dynamic_reconfigure config means to the nodelet.
struct Settings {
  Params params;
  std::string target_frame = "base_link";
  bool output_in_sensor_frame = false;
  bool organized_output = false;
  double tf_timeout = 0.1;
  bool log_clouds = false;
  GridParams grid;
  std::string grid_frame;  ///< "" = target_frame
  ClusterParams clusters;
};

/// Throws InvalidInput naming the first value the detector cannot use.
Settings settingsFrom(const HFSDConfig& c) {
  Settings s;
  s.params.method = parseMethod(c.method);
  s.params.projection = parseProjection(c.projection);
  s.params.sensor = sensorPreset(c.sensor);
  if (c.rows > 0) s.params.sensor.rows = c.rows;
  if (c.cols > 0) s.params.sensor.cols = c.cols;
  if (c.fov_up != 0.0 || c.fov_down != 0.0) {
    s.params.sensor.fov_up_deg = static_cast<float>(c.fov_up);
    s.params.sensor.fov_down_deg = static_cast<float>(c.fov_down);
  }
  s.params.row_source = parseRowSource(c.row_source);
  s.params.organized_transposed = c.organized_transposed;
  s.params.normal_z_min = static_cast<float>(c.normal_z_min);
  s.params.sigma_factor = static_cast<float>(c.sigma_factor);
  s.params.min_range = static_cast<float>(c.min_range);
  s.params.max_range = static_cast<float>(c.max_range);
  s.params.ground_height = static_cast<float>(c.ground_height);
  s.params.ground_search = static_cast<float>(c.ground_search);
  s.params.tight_tolerance = static_cast<float>(c.tight_tolerance);
  s.params.height_tolerance = static_cast<float>(c.height_tolerance);
  s.params.tolerance_slope = static_cast<float>(c.tolerance_slope);
  s.params.local_normal_z_min = static_cast<float>(c.local_normal_z_min);
  s.params.step_height = static_cast<float>(c.step_height);
  s.params.step_normal_z_min = static_cast<float>(c.step_normal_z_min);
  s.params.min_step_surface = static_cast<float>(c.min_step_surface);
  s.params.max_gradient = static_cast<float>(c.max_gradient);
  s.params.height_noise = static_cast<float>(c.height_noise);
  s.params.stencil_range_ratio = static_cast<float>(c.stencil_range_ratio);
  s.params.reflection_depth = static_cast<float>(c.reflection_depth);
  s.params.down_slope = static_cast<float>(c.down_slope);
  s.params.neighbour_band = static_cast<float>(c.neighbour_band);
  s.params.threads = c.threads;
  s.params.keep_normals = false;  // switched on per cloud while someone subscribes to `normals`
  validateParams(s.params);

  s.target_frame = stripSlash(c.target_frame);
  if (s.target_frame.empty()) throw InvalidInput("target_frame is empty");
  if (c.output_frame != "target" && c.output_frame != "sensor") {
    throw InvalidInput("output_frame '" + c.output_frame + "' is neither 'target' nor 'sensor'");
  }
  s.output_in_sensor_frame = c.output_frame == "sensor";
  s.organized_output = c.organized_output;
  if (!(c.tf_timeout >= 0.0)) throw InvalidInput("tf_timeout " + std::to_string(c.tf_timeout) + " must be >= 0");
  s.tf_timeout = c.tf_timeout;
  s.log_clouds = c.log_clouds;

  s.grid.resolution = static_cast<float>(c.grid_resolution);
  s.grid.size = static_cast<float>(c.grid_size);
  s.grid.min_height = static_cast<float>(c.grid_min_height);
  s.grid.max_height = static_cast<float>(c.grid_max_height);
  s.grid.see_over_obstacles = c.grid_see_over_obstacles;
  const std::string grid_problem = checkGridParams(s.grid);
  if (!grid_problem.empty()) throw InvalidInput(grid_problem);
  s.grid_frame = stripSlash(c.grid_frame);
  s.clusters.tolerance = static_cast<float>(c.cluster_tolerance);
  s.clusters.min_points = c.cluster_min_points;
  s.clusters.max_points = c.cluster_max_points;
  // What is in the way: the grid's height band (no ceiling or overhead beam is a cluster).
  s.clusters.min_height = s.grid.min_height;
  s.clusters.max_height = s.grid.max_height;
  const std::string cluster_problem = checkClusterParams(s.clusters);
  if (!cluster_problem.empty()) throw InvalidInput(cluster_problem);
  return s;
}

/// What is wrong with a header the detector could otherwise use; "" when nothing.
std::string checkHeader(const std_msgs::Header& h) {
  if (stripSlash(h.frame_id).empty()) return "header.frame_id is empty: no sensor frame to transform from";
  if (h.stamp.isZero()) return "header.stamp is zero: no acquisition time to look the transform up at";
  return {};
}

/// The part of a problem's text before its first digit: "data holds 96 bytes < ..." and
/// "data holds 120 bytes < ..." are one cause for throttling, "field 'z' missing" another.
std::string causeOf(const std::string& problem) { return problem.substr(0, problem.find_first_of("0123456789")); }

/// Counters for diagnostics; guarded by FreeSpaceNodelet::stats_mutex_.
struct Stats {
  std::size_t received = 0, processed = 0;
  std::size_t dropped_tf = 0, dropped_malformed = 0, dropped_exception = 0;
  std::size_t repeated = 0;  // the same in-process message delivered again (skipped)
  std::size_t grid_skipped_tf = 0;  // clouds without free_space_grid: no target -> grid_frame
  std::size_t no_valid_return = 0;  // processed clouds without a single valid point
  std::size_t time_jumps = 0;       // ros::Time went backwards (a looping rosbag)
  std::size_t window_received = 0, window_dropped = 0, window_processed = 0;
  double window_ms_sum = 0.0, window_ms_max = 0.0, last_ms = 0.0;
  std::string last_problem;
  ros::WallTime window_start = ros::WallTime::now();
};

}  // namespace

class FreeSpaceNodelet : public nodelet_topic_tools::NodeletLazy {
 public:
  ~FreeSpaceNodelet() override {
    // Stop the callers first: reconfigure server, timer, subscriber all reference us.
    server_.reset();
    diag_timer_.stop();
    sub_.shutdown();
  }

 private:
  enum class Drop { Tf, Malformed, Exception };

  void onInit() override {
    NodeletLazy::onInit();  // nh_, pnh_ (multi-threaded queue unless ~use_multithread_callback false)
    pnh_->param("queue_size", queue_size_, 1);
    if (queue_size_ < 1) queue_size_ = 1;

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
    updater_->add("clouds", this, &FreeSpaceNodelet::diagnose);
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
      if (isRepeatedDelivery(msg)) return;
      countReceived();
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
      Outputs out = build(*msg, view, result, s, sensor_to_target, target_to_grid);
      // Processing time: detection and building the messages. Publishing is not in it: to an
      // out-of-process subscriber roscpp serializes the message inside publish().
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      send(out);

      countProcessed(ms, result.n_ground + result.n_obstacle == 0);
      if (result.n_ground + result.n_obstacle == 0 && throttle("no valid return")) {
        // Published anyway (empty outputs): "no free space seen" is the truth for this cloud.
        NODELET_WARN("cloud from '%s' (%u x %u) has no valid return: every point is NaN, Inf, (0, 0, 0) or "
                     "outside [min_range, max_range]",
                     msg->header.frame_id.c_str(), msg->width, msg->height);
      }
      if (s.log_clouds) logCloud(*msg, result, ms);
    } catch (const InvalidInput& e) {
      countDropped(Drop::Malformed, e.what());
      if (throttle(e.what())) {
        NODELET_ERROR("dropped cloud from '%s' (%u x %u): %s", msg->header.frame_id.c_str(), msg->width,
                      msg->height, e.what());
      }
    } catch (const std::exception& e) {
      countDropped(Drop::Exception, e.what());
      if (throttle(e.what())) NODELET_ERROR("dropped cloud from '%s': %s", msg->header.frame_id.c_str(), e.what());
    } catch (...) {
      countDropped(Drop::Exception, "unknown exception");
      if (throttle("unknown exception")) {
        NODELET_ERROR("dropped cloud from '%s': unknown exception", msg->header.frame_id.c_str());
      }
    }
  }

  /// Per-instance, per-cause throttling: each cause (causeOf) is logged at most every 5 s, a
  /// new cause at once. (The *_THROTTLE macros keep one timer per call site, shared by every
  /// instance in the manager, so one sensor's errors would hide another's, and one cause
  /// would hide the next.)
  bool throttle(const std::string& problem, double period = 5.0) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    const ros::WallTime now = ros::WallTime::now();
    if (last_logged_.size() > 64) last_logged_.clear();  // bounded, whatever the input
    ros::WallTime& last = last_logged_[causeOf(problem)];
    if (!last.isZero() && (now - last).toSec() < period) return false;
    last = now;
    return true;
  }

  /// ros::Time going backwards (a looping rosbag with use_sim_time) is reported once per
  /// jump. tf2_ros's TransformListener clears the tf buffer itself when the first tf message
  /// after the jump arrives ("Detected jump back in time ... Clearing TF buffer"), and a
  /// lookup waiting meanwhile sees the fresh transforms; clearing here as well could drop
  /// those again. The detector keeps no state across clouds; diagnostics: see diag_timer_.
  void noticeTimeJump() {
    const ros::Time now = ros::Time::now();
    double back = 0.0;
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      if (now < last_cloud_time_) {
        back = (last_cloud_time_ - now).toSec();
        ++stats_.time_jumps;
      }
      last_cloud_time_ = now;
    }
    if (back > 0.0) {
      NODELET_WARN("ros::Time jumped back by %.3f s (a looping rosbag?): transforms from before the jump are "
                   "discarded, clouds are processed again once tf arrives for the new time",
                   back);
    }
  }

  /// roscpp can link an in-process publisher to a subscription twice when the nodelet
  /// subscribes while the publisher advertises (both sides add an intra-process link), and
  /// then hands over every message twice: the same object again is skipped, not reprocessed.
  bool isRepeatedDelivery(const sensor_msgs::PointCloud2ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (last_msg_.lock() == msg) {
      ++stats_.repeated;
      return true;
    }
    last_msg_ = msg;
    return false;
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
      countDropped(Drop::Tf, e.what());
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

  /// The messages of one cloud; null where nobody listens.
  struct Outputs {
    boost::shared_ptr<sensor_msgs::PointCloud2> ground, obstacles, clusters_cloud;
    boost::shared_ptr<sensor_msgs::Image> labels, labels_color, normals;
    boost::shared_ptr<nav_msgs::OccupancyGrid> grid;
    boost::shared_ptr<visualization_msgs::MarkerArray> markers;
  };

  /// Publishes the messages; they are never touched again.
  void send(const Outputs& o) {
    if (o.ground) ground_pub_.publish(o.ground);
    if (o.obstacles) obstacles_pub_.publish(o.obstacles);
    if (o.labels) labels_pub_.publish(o.labels);
    if (o.labels_color) labels_color_pub_.publish(o.labels_color);
    if (o.normals) normals_pub_.publish(o.normals);
    if (o.grid) grid_pub_.publish(o.grid);
    if (o.markers) markers_pub_.publish(o.markers);
    if (o.clusters_cloud) clusters_cloud_pub_.publish(o.clusters_cloud);
  }

  /// Builds only what someone listens to.
  Outputs build(const sensor_msgs::PointCloud2& in, const CloudView& view, const Result& result,
                const Settings& s, const Eigen::Isometry3d& sensor_to_target,
                const std::optional<Eigen::Isometry3d>& target_to_grid) {
    Outputs out;
    ros_conversion::OutputOptions o;
    o.organized = s.organized_output;
    if (s.output_in_sensor_frame) {
      o.frame_id = stripSlash(in.header.frame_id);
    } else {
      o.sensor_to_output = sensor_to_target;
      o.frame_id = s.target_frame;
    }
    if (ground_pub_.getNumSubscribers() > 0) out.ground = boost::make_shared<sensor_msgs::PointCloud2>();
    if (obstacles_pub_.getNumSubscribers() > 0) out.obstacles = boost::make_shared<sensor_msgs::PointCloud2>();
    ros_conversion::splitByLabel(in, view, result.point_labels, o, out.ground.get(), out.obstacles.get());

    // The images have the range image's layout; labels are per pixel of the sensor's image,
    // normals are unit vectors in target_frame (zero where none).
    if (labels_pub_.getNumSubscribers() > 0) {
      out.labels = boost::make_shared<sensor_msgs::Image>();
      ros_conversion::toImageMsg(result.labels, in.header, *out.labels);
    }
    if (labels_color_pub_.getNumSubscribers() > 0) {
      ros_conversion::labelsToColor(result.labels, color_);
      out.labels_color = boost::make_shared<sensor_msgs::Image>();
      ros_conversion::toImageMsg(color_, in.header, *out.labels_color);
    }
    if (normals_pub_.getNumSubscribers() > 0 && !result.normals.empty()) {
      std_msgs::Header h = in.header;
      h.frame_id = s.target_frame;
      out.normals = boost::make_shared<sensor_msgs::Image>();
      ros_conversion::toImageMsg(result.normals, h, *out.normals);
    }

    if (target_to_grid && grid_pub_.getNumSubscribers() > 0) {
      const std::string& frame = s.grid_frame.empty() ? s.target_frame : s.grid_frame;
      const FreeSpaceGrid& grid = grid_builder_.build(result, (*target_to_grid * sensor_to_target).cast<float>(),
                                                      target_to_grid->translation().head<2>().cast<float>());
      std_msgs::Header h = in.header;
      h.frame_id = frame;
      out.grid = boost::make_shared<nav_msgs::OccupancyGrid>();
      ros_conversion::toGridMsg(grid, h, *out.grid);
    }

    const bool markers = markers_pub_.getNumSubscribers() > 0;
    const bool clusters_cloud = clusters_cloud_pub_.getNumSubscribers() > 0;
    if (markers || clusters_cloud) {
      const ClusterResult& clusters = clusterer_.cluster(result, sensor_to_target.cast<float>());
      if (markers) {
        std_msgs::Header h = in.header;
        h.frame_id = s.target_frame;  // the boxes are in the detector's frame
        out.markers = boost::make_shared<visualization_msgs::MarkerArray>();
        ros_conversion::clusterMarkers(clusters, h, *out.markers);
      }
      if (clusters_cloud) {
        out.clusters_cloud = boost::make_shared<sensor_msgs::PointCloud2>();
        ros_conversion::clusterCloud(in, view, clusters.point_cluster, o, *out.clusters_cloud);
      }
    }
    return out;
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
      {
        std::lock_guard<std::mutex> lock(stats_mutex_);
        ++stats_.grid_skipped_tf;
      }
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
      grid_builder_.setParams(s.grid);
      clusterer_.setParams(s.clusters);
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

  // ----------------------------------------------------------------------- diagnostics
  void countReceived() {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++stats_.received;
    ++stats_.window_received;
  }
  void countProcessed(double ms, bool no_valid_return) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++stats_.processed;
    stats_.no_valid_return += no_valid_return;
    ++stats_.window_processed;
    stats_.last_ms = ms;
    stats_.window_ms_sum += ms;
    stats_.window_ms_max = std::max(stats_.window_ms_max, ms);
  }
  void countDropped(Drop why, const std::string& problem) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++stats_.window_dropped;
    stats_.last_problem = problem;
    switch (why) {
      case Drop::Tf: ++stats_.dropped_tf; break;
      case Drop::Malformed: ++stats_.dropped_malformed; break;
      case Drop::Exception: ++stats_.dropped_exception; break;
    }
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    Stats& st = stats_;
    const ros::WallTime now = ros::WallTime::now();
    const double dt = (now - st.window_start).toSec();
    const double rate = dt > 0.0 ? static_cast<double>(st.window_received) / dt : 0.0;
    const bool subscribed = subscribed_;
    if (st.window_dropped > 0) {
      stat.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "dropped %zu of %zu clouds: %s", st.window_dropped,
                    st.window_received, st.last_problem.c_str());
    } else if (!subscribed) {
      stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle: nobody subscribes to the outputs");
    } else {
      stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "ok");
    }
    stat.add("subscribed to input", subscribed);
    stat.addf("input rate (Hz)", "%.2f", rate);
    stat.addf("processing time last (ms)", "%.2f", st.last_ms);
    stat.addf("processing time mean (ms)", "%.2f",
              st.window_processed ? st.window_ms_sum / static_cast<double>(st.window_processed) : 0.0);
    stat.addf("processing time max (ms)", "%.2f", st.window_ms_max);
    stat.add("clouds received", st.received);
    stat.add("clouds processed", st.processed);
    stat.add("dropped: tf", st.dropped_tf);
    stat.add("dropped: malformed", st.dropped_malformed);
    stat.add("dropped: exception", st.dropped_exception);
    stat.add("repeated deliveries skipped", st.repeated);
    stat.add("free_space_grid skipped: tf", st.grid_skipped_tf);
    stat.add("clouds with no valid return", st.no_valid_return);
    stat.add("time jumps back", st.time_jumps);
    stat.add("last problem", st.last_problem);
    st.window_received = st.window_dropped = st.window_processed = 0;
    st.window_ms_sum = st.window_ms_max = 0.0;
    st.window_start = now;
  }

  int queue_size_ = 1;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;

  std::mutex state_mutex_;  // detector_, grid_builder_, clusterer_, settings_, config_, color_,
                            // publishers during onInit
  FreeSpaceDetector detector_;
  OccupancyGridBuilder grid_builder_;
  ObstacleClusterer clusterer_;
  Settings settings_;
  HFSDConfig config_;
  cv::Mat color_;
  ros::Publisher ground_pub_, obstacles_pub_, labels_pub_, labels_color_pub_, normals_pub_;
  ros::Publisher grid_pub_, markers_pub_, clusters_cloud_pub_;
  ros::Subscriber sub_;           // touched only by NodeletLazy's connection callbacks
  std::atomic<bool> subscribed_{false};

  std::mutex stats_mutex_;  // stats_, last_msg_, last_logged_, last_cloud_time_
  Stats stats_;
  std::map<std::string, ros::WallTime> last_logged_;  // by causeOf(problem)
  ros::Time last_cloud_time_;
  ros::Time last_diag_time_;  // only the diagnostics timer touches it
  boost::weak_ptr<const sensor_msgs::PointCloud2> last_msg_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::Timer diag_timer_;

  std::unique_ptr<dynamic_reconfigure::Server<HFSDConfig>> server_;
};

}  // namespace hfsd

PLUGINLIB_EXPORT_CLASS(hfsd::FreeSpaceNodelet, nodelet::Nodelet)
