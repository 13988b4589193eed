// hfsd/FreeSpaceNodelet, the pipeline: receive a cloud -> view it (zero-copy, checked with its
// header) -> wait for sensor -> target_frame in the tf queue (tf_queue.hpp: bounded, no thread
// held while waiting; the view waits with its message) -> detect -> publish the outputs
// somebody listens to.
// Settings (the parameter table behind dynamic_reconfigure) live in nodelet_settings.* and
// nodelet_config.*, the per-cloud checks and detection in nodelet_cloud.* (fuzzed on
// deserialized messages), the output messages and their publishers in nodelet_outputs.*, the
// diagnostics and log throttling in nodelet_diagnostics.*; the algorithm lives in the core.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <message_filters/subscriber.h>
#include <nodelet_topic_tools/nodelet_lazy.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "hfsd/HFSDConfig.h"
#include "hfsd/free_space_detector.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros/nodelet_cloud.hpp"
#include "ros/nodelet_config.hpp"
#include "ros/nodelet_diagnostics.hpp"
#include "ros/nodelet_outputs.hpp"
#include "ros/nodelet_settings.hpp"
#include "ros/published_messages.hpp"
#include "ros/tf_queue.hpp"

namespace hfsd {

class FreeSpaceNodelet : public nodelet_topic_tools::NodeletLazy, public PublishedMessages {
 public:
  ~FreeSpaceNodelet() override {
    // Stop the callers first: reconfigure server, timer, subscriber, the tf listener's thread
    // (it releases waiting clouds), then the tf queue (and its releases not yet processed).
    server_.reset();
    diag_timer_.stop();
    sub_.reset();
    tf_listener_.reset();
    tf_queue_.reset();
  }
  void keepPublished(bool keep) override { outputs_.keepPublished(keep); }
  std::map<std::string, boost::shared_ptr<const void>> lastPublished() const override {
    return outputs_.lastPublished();
  }

 private:
  using CloudPtr = sensor_msgs::PointCloud2ConstPtr;
  using CloudQueue = TfQueue<sensor_msgs::PointCloud2, CloudView>;  // a cloud waits with its view

  void onInit() override {
    // Every private parameter checked before anyone reads it (NodeletLazy reads ~lazy, the
    // reconfigure server the rest): a refused one is replaced by its default on the server.
    // Also known: what NodeletLazy, diagnostic_updater and hfsd_node's loader read.
    ros::NodeHandle pnh = getPrivateNodeHandle();
    const ParamSet once = checkPrivateParams(
        pnh, {"use_multithread_callback", "verbose_connection", "duration_to_warn_no_connection", "diagnostic_period",
              "num_worker_threads"},
        [this](const std::string& e) { NODELET_ERROR("%s", e.c_str()); },
        [this](const std::string& w) { NODELET_WARN("%s", w.c_str()); });
    NodeletLazy::onInit();  // nh_, pnh_ (multi-threaded queue unless ~use_multithread_callback false)
    queue_size_ = once.wrapper.queue_size;
    tf_queue_size_ = once.wrapper.tf_queue_size;
    diagnostics_.setLogPeriod(once.wrapper.error_log_period);

    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, *nh_);
    // Released clouds are processed in cloudCallback's thread when their transform is there,
    // else on our callback queue once it comes; drops are counted and warned (onDropped).
    tf_queue_ = std::make_unique<CloudQueue>(
        *tf_buffer_, std::vector<std::string>{settings().target_frame}, static_cast<std::uint32_t>(tf_queue_size_),
        *nh_->getCallbackQueue(), [this](const CloudPtr& m, const CloudView& view) { process(m, view); },
        [this](const CloudPtr& m, const TfDropped& d) { onDropped(m, d); });
    // Clouds that waited longer than tf_timeout leave the queue. The wait is measured in
    // ros::Time, as tf stamps are: under use_sim_time a paused clock expires nothing.
    tf_queue_->expireEvery(*nh_, [this] { return settings().tf_timeout; });
    {
      // Held until every publisher is assigned: a subscriber that connects meanwhile makes
      // NodeletLazy subscribe to `points`, and a cloud arriving then must see the publishers.
      std::lock_guard<std::mutex> lock(state_mutex_);
      outputs_.advertise(
          [this](auto type, const char* topic) { return advertise<typename decltype(type)::type>(*nh_, topic, 1); });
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
      // `points` -> cloudCallback (view, checks) -> tf_queue_ (waits for the transform) -> process.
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
    // Nobody listens: the clouds waiting for their transforms are let go (not counted as drops).
    tf_queue_->clear();
  }

  // ----------------------------------------------------------------------- the story
  /// receive -> view: a cloud that could never be processed is refused here, with its reason,
  /// before it waits for anything; the view built here is the one detected.
  void cloudCallback(const CloudPtr& msg) {
    guarded(msg, [&] {
      if (diagnostics_.isRepeatedDelivery(msg)) return;  // the same object again: skipped
      diagnostics_.received();
      noticeTimeJump();
      const CloudView view = checkArriving(*msg);  // layout (zero-copy view) and header; throws with the reason
      tf_queue_->add(msg, view);  // -> process: here when its transform is there, else once it comes
    });
  }

  /// A cloud the tf queue drops: pushed out of the full queue, older than the tf cache (tf2's
  /// 10 s) can ever answer, not transformable within tf_timeout or across a jump back of ros::Time.
  void onDropped(const CloudPtr& msg, const TfDropped& d) {
    const std::string source = stripSlash(msg->header.frame_id);
    if (d.reason == TfDrop::QueueFull) {
      const std::string why = "the tf queue is full (tf_queue_size " + std::to_string(tf_queue_size_) +
                              " clouds wait for their transforms): the oldest one is dropped";
      diagnostics_.dropped(Drop::TfQueueFull, why);
      if (throttle("tf queue " + source + ": " + why)) {
        NODELET_WARN("dropped cloud from '%s' at t = %.3f: %s", shownName(source).c_str(), msg->header.stamp.toSec(),
                     why.c_str());
      }
      return;
    }
    std::string why = "its stamp is older than the transforms tf keeps";
    if (d.reason == TfDrop::TimeJumpedBack) why = "ros::Time jumped back while the cloud waited for it";
    if (d.reason == TfDrop::Timeout) {
      char waited[64];
      std::snprintf(waited, sizeof waited, "not there within tf_timeout %g s", d.timeout);
      why = std::string(waited) + (d.tf_error.empty() ? "" : " (" + d.tf_error + ")");
    }
    const std::string target = settings().target_frame, shown = shownText(why);
    diagnostics_.dropped(Drop::Tf, shown);
    if (throttle("tf " + source + " -> " + target + ": " + why)) {
      NODELET_WARN("dropped cloud: no transform from '%s' to '%s' at t = %.3f: %s", shownName(source).c_str(),
                   target.c_str(), msg->header.stamp.toSec(), shown.c_str());
    }
  }

  /// Runs `f`; a problem drops the cloud with a counted, throttled reason, never throws.
  template <typename F>
  void guarded(const CloudPtr& msg, F&& f) {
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

  /// detect -> publish: a cloud viewed on arrival (`view`, over `msg`) whose transform is there.
  void process(const CloudPtr& msg, const CloudView& view) {
    guarded(msg, [&] {
      const Settings s = settings();
      Eigen::Isometry3d sensor_to_target;
      if (!lookupSensorToTarget(msg->header, s, sensor_to_target)) return;
      // Looked up before the detector is locked; a miss costs the grid only.
      const WantedOutputs want = outputs_.wanted();
      const std::optional<Eigen::Isometry3d> target_to_grid =
          want.grid || want.drop_edges ? lookupTargetToGrid(msg->header, s) : std::nullopt;
      std::lock_guard<std::mutex> lock(state_mutex_);  // the detector's buffers are shared state
      const auto t0 = std::chrono::steady_clock::now();
      Outputs out;
      const Result& result =
          detectAndBuild(detector_, *msg, view, s, sensor_to_target, target_to_grid, want, builders_, out);
      // Processing time: detection and building the messages.
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      outputs_.publish(out);  // outside the timing: roscpp serializes for remote subscribers in it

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
  /// could drop those again. A cloud that waited across the jump is dropped (the tf queue). The detector keeps no state across clouds; diagnostics: see diag_timer_.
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
      if (tf_queue_) tf_queue_->setTargetFrames({s.target_frame});  // for the clouds from now on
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
  int tf_queue_size_ = ParamSet().wrapper.tf_queue_size;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::unique_ptr<CloudQueue> tf_queue_;

  std::mutex state_mutex_;  // detector_, builders_, settings_, config_, outputs_ during onInit
  FreeSpaceDetector detector_;
  OutputBuilders builders_;
  Settings settings_;
  HFSDConfig config_;
  OutputPublishers outputs_;
  // touched only by NodeletLazy's connection callbacks
  std::unique_ptr<message_filters::Subscriber<sensor_msgs::PointCloud2>> sub_;
  std::atomic<bool> subscribed_{false};

  NodeletDiagnostics diagnostics_;  // thread-safe on its own
  ros::Time last_diag_time_;  // only the diagnostics timer touches it
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::Timer diag_timer_;

  std::unique_ptr<dynamic_reconfigure::Server<HFSDConfig>> server_;
};

}  // namespace hfsd

PLUGINLIB_EXPORT_CLASS(hfsd::FreeSpaceNodelet, nodelet::Nodelet)
