// hfsd/FreeSpaceNodelet, the pipeline: receive a cloud -> check it (zero-copy view, header)
// -> wait for sensor -> target_frame in a bounded tf queue (tf2_ros::MessageFilter, no thread
// held while waiting) -> detect -> build the outputs somebody listens to -> publish.
// Settings (the parameter table behind dynamic_reconfigure) live in nodelet_settings.* and
// nodelet_config.*, the per-cloud checks and detection in nodelet_cloud.* (fuzzed on
// deserialized messages), the output messages in nodelet_outputs.*, the diagnostics and log
// throttling in nodelet_diagnostics.*; the algorithm lives in the core.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <message_filters/subscriber.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nodelet_topic_tools/nodelet_lazy.h>
#include <pcl_msgs/PointIndices.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/callback_queue_interface.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/message_filter.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include "hfsd/HFSDConfig.h"
#include "hfsd/free_space_detector.hpp"
#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros/grid_conversion.hpp"
#include "ros/nodelet_cloud.hpp"
#include "ros/nodelet_config.hpp"
#include "ros/nodelet_diagnostics.hpp"
#include "ros/nodelet_outputs.hpp"
#include "ros/nodelet_settings.hpp"
#include "ros/published_messages.hpp"

namespace hfsd {

class FreeSpaceNodelet : public nodelet_topic_tools::NodeletLazy, public PublishedMessages {
 public:
  ~FreeSpaceNodelet() override {
    // Stop the callers first: reconfigure server, timers, subscriber, the tf listener's thread
    // (it releases waiting clouds), then the tf queue and the released clouds not yet processed.
    server_.reset();
    diag_timer_.stop();
    expiry_timer_.stop();
    sub_.reset();
    tf_listener_.reset();
    tf_filter_.reset();
    if (nh_) nh_->getCallbackQueue()->removeByID(ownerId());  // waits for one being processed
  }

 private:
  void onInit() override {
    // Every private parameter checked before anyone reads it (NodeletLazy reads ~lazy, the
    // reconfigure server the rest): a refused one is replaced by its default on the server.
    // Also known: what NodeletLazy, diagnostic_updater and hfsd_node's loader read.
    ros::NodeHandle pnh = getPrivateNodeHandle();
    const NodeletParams once = checkPrivateParams<NodeletParams>(
        pnh, nodeletParamTable(), checkNodeletParams,
        {"use_multithread_callback", "verbose_connection", "duration_to_warn_no_connection", "diagnostic_period",
         "num_worker_threads"},
        [this](const std::string& e) { NODELET_ERROR("%s", e.c_str()); },
        [this](const std::string& w) { NODELET_WARN("%s", w.c_str()); });
    NodeletLazy::onInit();  // nh_, pnh_ (multi-threaded queue unless ~use_multithread_callback false)
    queue_size_ = once.wrapper.queue_size;
    tf_queue_size_ = once.wrapper.tf_queue_size;
    diagnostics_.setLogPeriod(once.wrapper.error_log_period);

    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, *nh_);
    // No callback queue: the filter calls onReleased / onDropped in the thread that adds a
    // cloud or in the tf listener's; a released cloud is then handed to our callback queue.
    tf_filter_ = std::make_unique<TfFilter>(*tf_buffer_, settings().target_frame,
                                            static_cast<std::uint32_t>(tf_queue_size_),
                                            static_cast<ros::CallbackQueueInterface*>(nullptr));
    tf_filter_->registerCallback(&FreeSpaceNodelet::onReleased, this);
    tf_filter_->registerFailureCallback(
        [this](const sensor_msgs::PointCloud2ConstPtr& m, tf2_ros::FilterFailureReason r) { onDropped(m, r); });
    // Clouds that waited longer than tf_timeout leave the queue. The wait is measured in
    // ros::Time, as tf stamps are: under use_sim_time a paused clock expires nothing.
    expiry_timer_ = nh_->createTimer(ros::Duration(0.01), [this](const ros::TimerEvent&) {
      try {
        expireWaiting();
      } catch (const std::exception& e) {
        NODELET_ERROR_THROTTLE(10.0, "tf queue expiry failed: %s", e.what());
      }
    });

    {
      // Held until every publisher is assigned: a subscriber that connects meanwhile makes
      // NodeletLazy subscribe to `points`, and a cloud arriving then must see the publishers.
      std::lock_guard<std::mutex> lock(state_mutex_);
      ground_pub_ = advertise<sensor_msgs::PointCloud2>(*nh_, "ground", 1);
      obstacles_pub_ = advertise<sensor_msgs::PointCloud2>(*nh_, "obstacles", 1);
      drivable_pub_ = advertise<sensor_msgs::PointCloud2>(*nh_, "drivable", 1);
      labels_pub_ = advertise<sensor_msgs::Image>(*nh_, "labels", 1);
      labels_color_pub_ = advertise<sensor_msgs::Image>(*nh_, "labels_color", 1);
      normals_pub_ = advertise<sensor_msgs::Image>(*nh_, "normals", 1);
      grid_pub_ = advertise<nav_msgs::OccupancyGrid>(*nh_, "free_space_grid", 1);
      markers_pub_ = advertise<visualization_msgs::MarkerArray>(*nh_, "obstacle_clusters", 1);
      clusters_cloud_pub_ = advertise<sensor_msgs::PointCloud2>(*nh_, "obstacle_clusters_cloud", 1);
      labelled_pub_ = advertise<sensor_msgs::PointCloud2>(*nh_, "labelled", 1);
      drop_edges_pub_ = advertise<sensor_msgs::PointCloud2>(*nh_, "drop_edges", 1);
      ground_indices_pub_ = advertise<pcl_msgs::PointIndices>(*nh_, "ground_indices", 1);
      obstacle_indices_pub_ = advertise<pcl_msgs::PointIndices>(*nh_, "obstacle_indices", 1);
    }

    updater_ = std::make_unique<diagnostic_updater::Updater>(*nh_, *pnh_, getName());
    // A jump back before the timer's first tick must be seen as one too (the updater's due
    // time is from now).
    last_diag_time_ = ros::Time::now();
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
    {
      HFSDConfig min, max;  // the table's ranges, for rqt_reconfigure and dynparam
      rangesOf(min, max);
      server_->setConfigMin(min);
      server_->setConfigMax(max);
    }
    server_->setCallback([this](HFSDConfig& config, std::uint32_t level) { reconfigure(config, level); });

    NODELET_INFO("ready: points '%s' -> ground/obstacles in '%s' (method %s, sensor %s)",
                 nh_->resolveName("points").c_str(), settings().target_frame.c_str(), config_.method.c_str(),
                 config_.sensor.c_str());
    onInitPostProcess();  // subscribes right away when ~lazy is false
  }

  // NodeletLazy calls these with its connection mutex held.
  void subscribe() override {
    try {
      // `points` -> cloudCallback (checks) -> tf_filter_ (waits for the transform) -> process.
      auto sub = std::make_unique<message_filters::Subscriber<sensor_msgs::PointCloud2>>(
          *nh_, "points", static_cast<std::uint32_t>(queue_size_), ros::TransportHints().tcpNoDelay());
      sub->registerCallback(&FreeSpaceNodelet::cloudCallback, this);
      sub_ = std::move(sub);
      subscribed_ = true;
    } catch (const std::exception& e) {  // e.g. an invalid remapped name: report, never throw into roscpp
      NODELET_ERROR("cannot subscribe to '%s': %s", nh_->resolveName("points").c_str(), e.what());
    }
  }
  void unsubscribe() override {
    sub_.reset();
    subscribed_ = false;
    // Nobody listens: the clouds waiting for their transforms are let go (not counted as
    // drops; when the filter releases or pushes them out, that is ignored). The filter is not
    // cleared: clearing races with tf2 calling it from the listener's thread.
    std::lock_guard<std::mutex> w(waiting_mutex_);
    waiting_.clear();
  }

  // ----------------------------------------------------------------------- the story
  /// In front of the tf queue: a cloud that could never be processed is refused here, with
  /// its reason, before it waits for anything.
  void cloudCallback(const sensor_msgs::PointCloud2ConstPtr& msg) {
    guarded(msg, [&] {
      if (diagnostics_.isRepeatedDelivery(msg)) return;  // the same object again: skipped
      diagnostics_.received();
      noticeTimeJump();
      checkArriving(*msg);  // layout (zero-copy view) and header; throws with the reason
      if (stripSlash(msg->header.frame_id) == settings().target_frame) {
        process(msg);  // identity: nothing to wait for
        return;
      }
      bool ready = false;
      {
        std::lock_guard<std::mutex> f(filter_mutex_);
        {
          std::lock_guard<std::mutex> w(waiting_mutex_);
          waiting_.push_back({msg, ros::Time::now()});
        }
        t_adding_ = {this, msg.get(), false};
        tf_filter_->add(msg);  // may call onReleased / onDropped right here
        ready = t_adding_.ready;
        t_adding_ = {};
      }
      if (ready) process(msg);  // its transform is there: in this thread, as before
    });
  }

  /// A cloud the filter lets through: processed here when the filter calls us from inside
  /// add() (cloudCallback goes on), else (the tf listener's thread) on our callback queue.
  void onReleased(const sensor_msgs::PointCloud2ConstPtr& msg) {
    if (!takeWaiting(msg.get())) return;  // expired meanwhile: already counted
    if (t_adding_.nodelet == this && t_adding_.msg == msg.get()) {
      t_adding_.ready = true;
      return;
    }
    nh_->getCallbackQueue()->addCallback(boost::make_shared<Released>(this, msg), ownerId());
  }

  /// A cloud the filter drops. Inside add() of another cloud: it was the oldest in a full
  /// queue. Otherwise its stamp is older than the tf cache (tf2's 10 s) can ever answer.
  void onDropped(const sensor_msgs::PointCloud2ConstPtr& msg, tf2_ros::FilterFailureReason reason) {
    try {
      if (!takeWaiting(msg.get())) return;  // expired meanwhile: already counted
      const std::string source = stripSlash(msg->header.frame_id);
      const std::string target = settings().target_frame;
      if (reason == tf2_ros::filter_failure_reasons::Unknown && t_adding_.nodelet == this &&
          t_adding_.msg != msg.get()) {
        const std::string why = "the tf queue is full (tf_queue_size " + std::to_string(tf_queue_size_) +
                                " clouds wait for their transforms): the oldest one is dropped";
        diagnostics_.dropped(Drop::TfQueueFull, why);
        if (throttle("tf queue " + source + ": " + why)) {
          NODELET_WARN("dropped cloud from '%s' at t = %.3f: %s", shownName(source).c_str(),
                       msg->header.stamp.toSec(), why.c_str());
        }
        return;
      }
      const std::string why = "its stamp is older than the transforms tf keeps";
      diagnostics_.dropped(Drop::Tf, why);
      if (throttle("tf " + source + " -> " + target + ": " + why)) {
        NODELET_WARN("dropped cloud: no transform from '%s' to '%s' at t = %.3f: %s", shownName(source).c_str(),
                     target.c_str(), msg->header.stamp.toSec(), why.c_str());
      }
    } catch (const std::exception& e) {  // called by tf2 or the filter: never throw into them
      NODELET_ERROR_THROTTLE(10.0, "tf queue drop: %s", e.what());
    }
  }

  /// Clouds that waited longer than tf_timeout are dropped, counted and warned (unless their
  /// transform is there after all: then they are processed). They stay in
  /// the filter (it cannot remove one, and clearing it races with tf2 calling it) until newer
  /// clouds push them out (they are the oldest) or their transform comes: either is ignored.
  void expireWaiting() {
    std::vector<Waiting> expired;
    const double timeout = settings().tf_timeout;
    ros::Time now;
    {
      std::lock_guard<std::mutex> w(waiting_mutex_);
      now = ros::Time::now();  // read under the lock: no cloud can have come in after it
      for (auto it = waiting_.begin(); it != waiting_.end();) {
        if (now < it->since || (now - it->since).toSec() > timeout) {
          expired.push_back(*it);
          it = waiting_.erase(it);
        } else {
          ++it;
        }
      }
    }
    if (expired.empty()) return;
    const std::string target = settings().target_frame;
    for (const Waiting& e : expired) {
      const std::string source = stripSlash(e.msg->header.frame_id);
      std::string tf_error;
      if (!(now < e.since) && tf_buffer_->canTransform(target, source, e.msg->header.stamp, &tf_error)) {
        // Its transform is there, yet the filter did not release it: tf2_ros's filter misses
        // a transform that arrives between its request and queueing the cloud. Processed.
        nh_->getCallbackQueue()->addCallback(boost::make_shared<Released>(this, e.msg), ownerId());
        continue;
      }
      char waited[64];
      std::snprintf(waited, sizeof waited, "not there within tf_timeout %g s", timeout);
      const std::string why =
          now < e.since ? std::string("ros::Time jumped back while the cloud waited for it")
                        : std::string(waited) + (tf_error.empty() ? "" : " (" + tf_error + ")");
      const std::string shown = shownText(why);
      diagnostics_.dropped(Drop::Tf, shown);
      if (throttle("tf " + source + " -> " + target + ": " + why)) {
        NODELET_WARN("dropped cloud: no transform from '%s' to '%s' at t = %.3f: %s", shownName(source).c_str(),
                     target.c_str(), e.msg->header.stamp.toSec(), shown.c_str());
      }
    }
  }

  /// Removes `msg` from the waiting clouds; false when it was not there.
  bool takeWaiting(const sensor_msgs::PointCloud2* msg) {
    std::lock_guard<std::mutex> w(waiting_mutex_);
    for (auto it = waiting_.begin(); it != waiting_.end(); ++it) {
      if (it->msg.get() == msg) {
        waiting_.erase(it);
        return true;
      }
    }
    return false;
  }

  /// A released cloud on the nodelet's callback queue.
  struct Released : ros::CallbackInterface {
    Released(FreeSpaceNodelet* n, sensor_msgs::PointCloud2ConstPtr m) : nodelet(n), msg(std::move(m)) {}
    CallResult call() override {
      nodelet->process(msg);
      return Success;
    }
    FreeSpaceNodelet* nodelet;
    sensor_msgs::PointCloud2ConstPtr msg;
  };
  std::uint64_t ownerId() const { return reinterpret_cast<std::uint64_t>(this); }

  /// Runs `f`; a problem drops the cloud with a counted, throttled reason, never throws.
  template <typename F>
  void guarded(const sensor_msgs::PointCloud2ConstPtr& msg, F&& f) {
    // The frame id comes from the wire: escaped for the log (ros_conversion::printable).
    const auto from = [&] { return ros_conversion::printable(msg->header.frame_id); };
    try {
      f();
    } catch (const InvalidInput& e) {
      diagnostics_.dropped(Drop::Malformed, e.what());
      if (throttle(e.what())) {
        NODELET_ERROR("dropped cloud from '%s' (%u x %u): %s", from().c_str(), msg->width, msg->height, e.what());
      }
    } catch (const std::exception& e) {
      diagnostics_.dropped(Drop::Exception, e.what());
      if (throttle(e.what())) NODELET_ERROR("dropped cloud from '%s': %s", from().c_str(), e.what());
    } catch (...) {
      diagnostics_.dropped(Drop::Exception, "unknown exception");
      if (throttle("unknown exception")) NODELET_ERROR("dropped cloud from '%s': unknown exception", from().c_str());
    }
  }

  /// A checked cloud whose transform is there (or not needed): detect, build, publish.
  void process(const sensor_msgs::PointCloud2ConstPtr& msg) {
    guarded(msg, [&] {
      const CloudView view = ros_conversion::viewOf(*msg);
      const Settings s = settings();

      Eigen::Isometry3d sensor_to_target;
      if (!lookupSensorToTarget(msg->header, s, sensor_to_target)) return;
      // Looked up before the detector is locked; a miss costs the grid only.
      const std::optional<Eigen::Isometry3d> target_to_grid =
          grid_pub_.getNumSubscribers() > 0 || drop_edges_pub_.getNumSubscribers() > 0
              ? lookupTargetToGrid(msg->header, s)
              : std::nullopt;

      const WantedOutputs want = wanted();
      std::lock_guard<std::mutex> lock(state_mutex_);  // the detector's buffers are shared state
      const auto t0 = std::chrono::steady_clock::now();
      Outputs out;
      const Result& result =
          detectAndBuild(detector_, *msg, view, s, sensor_to_target, target_to_grid, want, builders_, out);
      // Processing time: detection and building the messages. Publishing is not in it: to an
      // out-of-process subscriber roscpp serializes the message inside publish().
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      send(out);

      diagnostics_.processed(ms, result.n_ground + result.n_obstacle == 0);
      if (result.n_ground + result.n_obstacle == 0 && throttle("no valid return")) {
        // Published anyway (empty outputs): "no free space seen" is the truth for this cloud.
        NODELET_WARN("cloud from '%s' (%u x %u) has no valid return: every point is NaN, Inf, (0, 0, 0) or "
                     "outside [min_range, max_range]",
                     ros_conversion::printable(msg->header.frame_id).c_str(), msg->width, msg->height);
      }
      if (s.log_clouds) logCloud(*msg, result, ms);
    });
  }

  bool throttle(const std::string& problem) { return diagnostics_.shouldLog(problem); }

  /// A frame id from the wire, and a text quoting one (tf2's errors name the frames), fit for
  /// a log line and the diagnostics: no terminal escapes or line breaks (ros_conversion::printable).
  static std::string shownName(const std::string& frame) { return ros_conversion::printable(frame); }
  static std::string shownText(const std::string& text) { return ros_conversion::printable(text, 512); }

  /// ros::Time going backwards (a looping rosbag with use_sim_time) is reported once per
  /// jump. tf2_ros's TransformListener clears the tf buffer itself when the first tf message
  /// after the jump arrives ("Detected jump back in time ... Clearing TF buffer"), and a
  /// cloud waiting in the tf queue meanwhile sees the fresh transforms; clearing here as well
  /// could drop those again. A cloud that waited across the jump is dropped (expireWaiting). The detector keeps no state across clouds; diagnostics: see diag_timer_.
  void noticeTimeJump() {
    const double back = diagnostics_.timeJumpBack(ros::Time::now());
    if (back > 0.0) {
      NODELET_WARN("ros::Time jumped back by %.3f s (a looping rosbag?): transforms from before the jump are "
                   "discarded, clouds are processed again once tf arrives for the new time",
                   back);
    }
  }

  /// sensor -> target_frame at the cloud's stamp, without waiting (the tf queue waited);
  /// identity when the frames are equal.
  bool lookupSensorToTarget(const std_msgs::Header& header, const Settings& s, Eigen::Isometry3d& out) {
    const std::string source = stripSlash(header.frame_id);
    if (source == s.target_frame) {
      out = Eigen::Isometry3d::Identity();
      return true;
    }
    try {
      out = tf2::transformToEigen(tf_buffer_->lookupTransform(s.target_frame, source, header.stamp));
      return true;
    } catch (const tf2::TransformException& e) {
      const std::string shown = shownText(e.what());
      diagnostics_.dropped(Drop::Tf, shown);
      if (throttle("tf " + source + " -> " + s.target_frame + ": " + e.what())) {
        NODELET_WARN("dropped cloud: no transform from '%s' to '%s' at t = %.3f: %s", shownName(source).c_str(),
                     s.target_frame.c_str(), header.stamp.toSec(), shown.c_str());
      }
      return false;
    }
  }

  /// Publishes the messages. They go back to their pools (builders_.pools) when `o` is gone,
  /// and are written again only once no subscriber (nor roscpp's queue for one) holds them.
  void send(const Outputs& o) {
    if (keep_published_) {
      std::lock_guard<std::mutex> lock(published_mutex_);
      const auto keep = [this](const char* topic, const boost::shared_ptr<const void>& m) {
        if (m) last_published_[topic] = m;
      };
      keep("ground", o.ground);
      keep("obstacles", o.obstacles);
      keep("drivable", o.drivable);
      keep("labels", o.labels);
      keep("labels_color", o.labels_color);
      keep("normals", o.normals);
      keep("free_space_grid", o.grid);
      keep("obstacle_clusters", o.markers);
      keep("obstacle_clusters_cloud", o.clusters_cloud);
      keep("labelled", o.labelled);
      keep("drop_edges", o.drop_edges);
      keep("ground_indices", o.ground_indices);
      keep("obstacle_indices", o.obstacle_indices);
    }
    if (o.ground) ground_pub_.publish(o.ground);
    if (o.obstacles) obstacles_pub_.publish(o.obstacles);
    if (o.drivable) drivable_pub_.publish(o.drivable);
    if (o.labels) labels_pub_.publish(o.labels);
    if (o.labels_color) labels_color_pub_.publish(o.labels_color);
    if (o.normals) normals_pub_.publish(o.normals);
    if (o.grid) grid_pub_.publish(o.grid);
    if (o.markers) markers_pub_.publish(o.markers);
    if (o.clusters_cloud) clusters_cloud_pub_.publish(o.clusters_cloud);
    if (o.labelled) labelled_pub_.publish(o.labelled);
    if (o.drop_edges) drop_edges_pub_.publish(o.drop_edges);
    if (o.ground_indices) ground_indices_pub_.publish(o.ground_indices);
    if (o.obstacle_indices) obstacle_indices_pub_.publish(o.obstacle_indices);
  }

  /// Which outputs have a subscriber now.
  WantedOutputs wanted() const {
    WantedOutputs w;
    w.ground = ground_pub_.getNumSubscribers() > 0;
    w.obstacles = obstacles_pub_.getNumSubscribers() > 0;
    w.drivable = drivable_pub_.getNumSubscribers() > 0;
    w.labels = labels_pub_.getNumSubscribers() > 0;
    w.labels_color = labels_color_pub_.getNumSubscribers() > 0;
    w.normals = normals_pub_.getNumSubscribers() > 0;
    w.grid = grid_pub_.getNumSubscribers() > 0;
    w.markers = markers_pub_.getNumSubscribers() > 0;
    w.clusters_cloud = clusters_cloud_pub_.getNumSubscribers() > 0;
    w.labelled = labelled_pub_.getNumSubscribers() > 0;
    w.drop_edges = drop_edges_pub_.getNumSubscribers() > 0;
    w.ground_indices = ground_indices_pub_.getNumSubscribers() > 0;
    w.obstacle_indices = obstacle_indices_pub_.getNumSubscribers() > 0;
    return w;
  }

  /// target_frame -> grid_frame at the cloud's stamp (identity without grid_frame): the grid is
  /// centred on the vehicle, the target_frame origin. Not waited for: without the transform
  /// only the grid is skipped (counted, warned).
  std::optional<Eigen::Isometry3d> lookupTargetToGrid(const std_msgs::Header& header, const Settings& s) {
    if (s.grid_frame.empty() || s.grid_frame == s.target_frame) return Eigen::Isometry3d::Identity();
    try {
      return tf2::transformToEigen(tf_buffer_->lookupTransform(s.grid_frame, s.target_frame, header.stamp));
    } catch (const tf2::TransformException& e) {
      diagnostics_.gridSkippedTf();
      if (throttle("grid tf " + s.target_frame + " -> " + s.grid_frame + ": " + e.what())) {
        NODELET_WARN("no free_space_grid: no transform from '%s' to grid_frame '%s' at t = %.3f: %s",
                     s.target_frame.c_str(), s.grid_frame.c_str(), header.stamp.toSec(), shownText(e.what()).c_str());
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
      if (tf_filter_) tf_filter_->setTargetFrame(s.target_frame);  // for the clouds from now on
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

  using TfFilter = tf2_ros::MessageFilter<sensor_msgs::PointCloud2>;
  /// A cloud in tf_filter_, waiting for its transform since `since` (ros::Time).
  struct Waiting {
    sensor_msgs::PointCloud2ConstPtr msg;
    ros::Time since;
  };
  /// The cloud this thread is adding to a filter right now (see onReleased, onDropped).
  struct Adding {
    const FreeSpaceNodelet* nodelet = nullptr;
    const sensor_msgs::PointCloud2* msg = nullptr;
    bool ready = false;  ///< released inside add(): process it after add() returns
  };
  static thread_local Adding t_adding_;

  int queue_size_ = WrapperParams().queue_size;
  int tf_queue_size_ = WrapperParams().tf_queue_size;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::unique_ptr<TfFilter> tf_filter_;
  std::mutex filter_mutex_;         // around tf_filter_->add; taken before waiting_mutex_
  std::mutex waiting_mutex_;        // waiting_
  std::list<Waiting> waiting_;      // the clouds in tf_filter_, oldest first
  ros::Timer expiry_timer_;

  std::mutex state_mutex_;  // detector_, builders_, settings_, config_,
                            // publishers during onInit
  FreeSpaceDetector detector_;
  OutputBuilders builders_;
  Settings settings_;
  HFSDConfig config_;
  ros::Publisher ground_pub_, obstacles_pub_, drivable_pub_, labels_pub_, labels_color_pub_, normals_pub_;
  ros::Publisher grid_pub_, markers_pub_, clusters_cloud_pub_, labelled_pub_, drop_edges_pub_;
  ros::Publisher ground_indices_pub_, obstacle_indices_pub_;
  // touched only by NodeletLazy's connection callbacks
  std::unique_ptr<message_filters::Subscriber<sensor_msgs::PointCloud2>> sub_;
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

thread_local FreeSpaceNodelet::Adding FreeSpaceNodelet::t_adding_;

}  // namespace hfsd

PLUGINLIB_EXPORT_CLASS(hfsd::FreeSpaceNodelet, nodelet::Nodelet)
