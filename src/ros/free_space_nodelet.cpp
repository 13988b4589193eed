// hfsd/FreeSpaceNodelet, the pipeline: receive a cloud -> view it (zero-copy, checked with its
// header) -> wait for sensor -> target_frame in the tf queue (tf_queue.hpp: bounded, no thread
// held while waiting; the view waits with its message) -> detect -> publish the outputs
// somebody listens to. Settings (the parameter table behind dynamic_reconfigure) live in
// nodelet_settings.* and nodelet_config.*, the per-cloud checks and detection in nodelet_cloud.*
// (fuzzed on deserialized messages), the output messages and their publishers in
// nodelet_outputs.*, diagnostics and log throttling in nodelet_diagnostics.*; the algorithm in the core.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <dynamic_reconfigure/server.h>
#include <message_filters/subscriber.h>
#include <nodelet_topic_tools/nodelet_lazy.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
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
    // Callers first: reconfigure server, timer, subscriber, tf listener (it releases clouds); then the queue.
    server_.reset();
    diagnostics_updater_.stop();
    sub_.reset();
    tf_listener_.reset();
    tf_queue_.reset();
  }
  void keepPublished(bool keep) override { outputs_.keepPublished(keep); }  // PublishedMessages: for tests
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
    // Released: in cloudCallback's thread if the transform is there, else on our callback queue.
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

    diagnostics_updater_.start(*nh_, *pnh_, getName(), nh_->resolveName("points"), "clouds",
                               [this](auto& status) { diagnostics_.report(status, subscribed_); });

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
      // ros::Time going backwards (a looping rosbag with use_sim_time) is reported once per jump;
      // tf2_ros's TransformListener clears the tf buffer itself ("Detected jump back in time").
      if (const double back = diagnostics_.timeJumpBack(ros::Time::now()); back > 0.0) {
        NODELET_WARN("%s", timeJumpText(back).c_str());
      }
      const CloudView view = checkArriving(*msg);  // layout (zero-copy view) and header; throws with the reason
      tf_queue_->add(msg, view);                   // -> process: here when its transform is there, else once it comes
    });
  }

  /// A cloud the tf queue drops: pushed out of the full queue, older than the tf cache (tf2's
  /// 10 s) can ever answer, not transformable within tf_timeout or across a jump back of ros::Time.
  void onDropped(const CloudPtr& msg, const TfDropped& d) {
    const std::string source = stripSlash(msg->header.frame_id), why = tfDropText(d, tf_queue_size_);
    if (d.reason != TfDrop::QueueFull) return droppedTf(source, settings().target_frame, msg->header.stamp, why);
    diagnostics_.dropped(Drop::TfQueueFull, why);
    if (throttle("tf queue " + source + ": " + why)) {
      NODELET_WARN("dropped cloud from '%s' at t = %.3f: %s", shown(source).c_str(), msg->header.stamp.toSec(),
                   why.c_str());
    }
  }

  /// A cloud dropped without its transform from `source` to `target`: counted, warned (throttled).
  void droppedTf(const std::string& source, const std::string& target, const ros::Time& stamp, const std::string& why) {
    const std::string text = shown(why, 512);
    diagnostics_.dropped(Drop::Tf, text);
    if (throttle("tf " + source + " -> " + target + ": " + why)) {
      NODELET_WARN("dropped cloud: no transform from '%s' to '%s' at t = %.3f: %s", shown(source).c_str(),
                   target.c_str(), stamp.toSec(), text.c_str());
    }
  }

  /// Runs `f`; a problem drops the cloud with a counted, throttled reason, never throws.
  template <typename F>
  void guarded(const CloudPtr& msg, F&& f) {
    try {
      f();
    } catch (const InvalidInput& e) {
      refused(*msg, Drop::Malformed, e.what());
    } catch (const std::exception& e) {
      refused(*msg, Drop::Exception, e.what());
    } catch (...) {
      refused(*msg, Drop::Exception, "unknown exception");
    }
  }
  void refused(const sensor_msgs::PointCloud2& m, Drop why, const std::string& problem) {
    diagnostics_.dropped(why, problem);
    if (!throttle(problem)) return;
    const std::string size = " (" + std::to_string(m.width) + " x " + std::to_string(m.height) + ")";
    NODELET_ERROR("dropped cloud from '%s'%s: %s", shown(m.header.frame_id).c_str(),  // from the wire: escaped
                  why == Drop::Malformed ? size.c_str() : "", problem.c_str());
  }

  /// detect -> publish: a cloud viewed on arrival (`view`, over `msg`) whose transform is there.
  void process(const CloudPtr& msg, const CloudView& view) {
    guarded(msg, [&] {
      const Settings s = settings();
      const std::string source = stripSlash(msg->header.frame_id);
      Eigen::Isometry3d sensor_to_target;
      try {  // without waiting: the tf queue waited
        sensor_to_target = transformAt(*tf_buffer_, s.target_frame, source, msg->header.stamp);
      } catch (const tf2::TransformException& e) {
        return droppedTf(source, s.target_frame, msg->header.stamp, e.what());
      }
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
        NODELET_WARN("%s", noReturnText(*msg).c_str());
      }
      if (result.image.bad_rings > 0 && throttle("ring values outside the image rows")) {
        NODELET_WARN("%s", badRingsText(*msg, result.image.bad_rings, s.params.sensor.rows).c_str());
      }
      if (s.log_clouds) NODELET_INFO("%s", cloudLine(*msg, result, ms).c_str());
    });
  }

  bool throttle(const std::string& problem) { return diagnostics_.shouldLog(problem); }

  /// A frame id from the wire, and a text quoting one (tf2's errors name the frames), fit for
  /// a log line and the diagnostics: no terminal escapes or line breaks.
  static std::string shown(const std::string& s, std::size_t max = 64) { return ros_conversion::printable(s, max); }

  /// target_frame -> grid_frame at the cloud's stamp (identity without grid_frame): the grid is
  /// centred on the vehicle, the target_frame origin. Not waited for: without the transform
  /// only the grid is skipped (counted, warned).
  std::optional<Eigen::Isometry3d> lookupTargetToGrid(const std_msgs::Header& header, const Settings& s) {
    try {
      const std::string& grid = s.grid_frame.empty() ? s.target_frame : s.grid_frame;
      return transformAt(*tf_buffer_, grid, s.target_frame, header.stamp);
    } catch (const tf2::TransformException& e) {
      diagnostics_.gridSkippedTf();
      if (throttle("grid tf " + s.target_frame + " -> " + s.grid_frame + ": " + e.what())) {
        NODELET_WARN("no free_space_grid: no transform from '%s' to grid_frame '%s' at t = %.3f: %s",
                     s.target_frame.c_str(), s.grid_frame.c_str(), header.stamp.toSec(), shown(e.what(), 512).c_str());
      }
      return std::nullopt;
    }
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

  int queue_size_ = WrapperParams().queue_size;
  int tf_queue_size_ = WrapperParams().tf_queue_size;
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
  DiagnosticsUpdater diagnostics_updater_;

  std::unique_ptr<dynamic_reconfigure::Server<HFSDConfig>> server_;
};

}  // namespace hfsd

PLUGINLIB_EXPORT_CLASS(hfsd::FreeSpaceNodelet, nodelet::Nodelet)
