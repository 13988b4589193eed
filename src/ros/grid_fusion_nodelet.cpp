// hfsd/GridFusionNodelet: one free_space_grid from several sensors. Subscribes the
// free_space_grid of N hfsd/FreeSpaceNodelet instances (or any nav_msgs/OccupancyGrid) and, on
// every input, publishes their fusion: occupied wins over free, free over unknown
// (hfsd::fuseGrid), in one frame, centred on the vehicle. Lazy: subscribes to the inputs only
// while someone subscribes to its own free_space_grid, so the detectors build no grid either.
//
// Private parameters (read once at load): `inputs`, the list of grid topics (required, e.g.
// [front/free_space_grid, rear/free_space_grid]), and the rows of fusionParamTable()
// (ros/nodelet_params.*; README "Grid fusion"): frame, centre_frame, fixed_frame,
// grid_resolution, grid_size, max_age, tf_queue_size.
//
// A grid whose transforms are not there yet waits in its input's tf queue (tf_queue.hpp, as
// the detector's clouds do), holding no thread; it is fused once they come. A newer grid
// pushes the oldest waiting one out of a full queue (warned), and one older than tf keeps is
// dropped (warned).
#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nav_msgs/OccupancyGrid.h>
#include <nodelet_topic_tools/nodelet_lazy.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "hfsd/occupancy_grid.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros/grid_conversion.hpp"
#include "ros/tf_queue.hpp"
#include "ros/nodelet_config.hpp"

namespace hfsd {

class GridFusionNodelet : public nodelet_topic_tools::NodeletLazy {
 public:
  ~GridFusionNodelet() override {
    {
      std::lock_guard<std::mutex> lock(subs_mutex_);
      for (ros::Subscriber& s : subs_) s.shutdown();
    }
    // The tf listener's thread calls the tf queues: stopped first, then the queues (each takes
    // its released grids off the callback queue, waiting for one being fused).
    tf_listener_.reset();
    queues_.clear();
  }

 private:
  void onInit() override {
    // Every private parameter checked (type, range, unknown names) before anything reads it;
    // a refused one is replaced by its default. Also known: `inputs` (a list, read below),
    // `tf_timeout` (no longer used, warned below) and what NodeletLazy reads.
    ros::NodeHandle pnh = getPrivateNodeHandle();
    const FusionParams p = checkPrivateParams<FusionParams>(
        pnh, fusionParamTable(), checkFusionParams,
        {"inputs", "tf_timeout", "use_multithread_callback", "verbose_connection", "duration_to_warn_no_connection"},
        [this](const std::string& e) { NODELET_ERROR("%s", e.c_str()); },
        [this](const std::string& w) { NODELET_WARN("%s", w.c_str()); });
    NodeletLazy::onInit();
    if (!pnh_->getParam("inputs", inputs_) || inputs_.empty()) {
      NODELET_FATAL("~inputs (a list of nav_msgs/OccupancyGrid topics) is missing or empty: nothing to fuse");
    }
    frame_ = p.frame;
    centre_frame_ = p.centre_frame.empty() ? p.frame : p.centre_frame;
    fixed_frame_ = p.fixed_frame;
    max_age_ = p.max_age;
    const int tf_queue_size = p.tf_queue_size;
    if (pnh_->hasParam("tf_timeout")) {
      NODELET_WARN(
          "~tf_timeout is not used: a grid waits in its input's tf queue (tf_queue_size) until its "
          "transforms come");
    }
    params_.resolution = p.grid.resolution;
    params_.size = p.grid.size;
    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, *nh_);
    // Per input: the output frame, the centre frame (at the grid's stamp: the output's stamp
    // when the grid is the newest) and the fixed frame must be reachable from the grid's frame
    // at its stamp; then every lookup of onGrid finds its transforms without waiting. Released
    // grids come in onArrived's thread when their transforms are there, else on the nodelet's
    // callback queue.
    std::vector<std::string> targets{frame_};
    for (const std::string& f : {centre_frame_, fixed_frame_}) {
      if (!f.empty() && std::find(targets.begin(), targets.end(), f) == targets.end()) targets.push_back(f);
    }
    for (std::size_t k = 0; k < inputs_.size(); ++k) {
      queues_.push_back(std::make_unique<GridQueue>(
          *tf_buffer_, targets, static_cast<std::uint32_t>(tf_queue_size), *nh_->getCallbackQueue(),
          [this, k](const nav_msgs::OccupancyGridConstPtr& m, const NoPayload&) { onGrid(k, m); },
          [this, k](const nav_msgs::OccupancyGridConstPtr& m, const TfDropped& d) { onDropped(k, m, d.reason); }));
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      latest_.assign(inputs_.size(), nullptr);
      pub_ = advertise<nav_msgs::OccupancyGrid>(*nh_, "free_space_grid", 1);
    }
    std::string names;
    for (const std::string& t : inputs_) names += (names.empty() ? "" : ", ") + nh_->resolveName(t);
    NODELET_INFO("ready: fusing [%s] -> '%s' in '%s' (%.1f m at %.2f m)", names.c_str(),
                 nh_->resolveName("free_space_grid").c_str(), frame_.c_str(), params_.size, params_.resolution);
    onInitPostProcess();
  }

  // NodeletLazy calls these with its connection mutex held. A shutdown waits for a running
  // callback, so they never hold mutex_ (onGrid's) while subscribing, shutting down or
  // clearing a tf queue.
  void subscribe() override {
    std::lock_guard<std::mutex> lock(subs_mutex_);
    subs_.clear();
    for (std::size_t k = 0; k < inputs_.size(); ++k) {
      try {
        subs_.push_back(nh_->subscribe<nav_msgs::OccupancyGrid>(
            inputs_[k], 1, [this, k](const nav_msgs::OccupancyGridConstPtr& m) { onArrived(k, m); }));
      } catch (const std::exception& e) {
        NODELET_ERROR("cannot subscribe to '%s': %s", inputs_[k].c_str(), e.what());
      }
    }
  }
  void unsubscribe() override {
    {
      std::lock_guard<std::mutex> lock(subs_mutex_);
      for (ros::Subscriber& s : subs_) s.shutdown();
      subs_.clear();
    }
    // Grids still waiting for their transforms are let go: stale grids never come back after
    // a pause (nor one released meanwhile: a grid being fused is waited for).
    for (auto& q : queues_) q->clear();
    std::lock_guard<std::mutex> lock(mutex_);
    latest_.assign(inputs_.size(), nullptr);
  }

  // ----------------------------------------------------------------------- the story
  /// A grid from input k: into its tf queue, which releases it (onGrid) once its transforms
  /// are there, possibly right away (in this thread).
  void onArrived(std::size_t k, const nav_msgs::OccupancyGridConstPtr& m) { queues_[k]->add(m, NoPayload()); }

  /// A grid whose transforms are there (released by its input's tf queue).
  void onGrid(std::size_t k, const nav_msgs::OccupancyGridConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (k >= latest_.size()) return;
    latest_[k] = msg;
    const ros::Time stamp = msg->header.stamp;
    try {
      Eigen::Isometry3d centre;
      if (!lookup(frame_, stamp, centre_frame_, stamp, centre)) return;
      resetGrid(params_, centre.translation().head<2>().cast<float>(), fused_);
      for (const nav_msgs::OccupancyGridConstPtr& g : latest_) {
        if (!g || std::abs((g->header.stamp - stamp).toSec()) > max_age_) continue;
        Eigen::Isometry3f cells_to_frame;
        const FreeSpaceGrid src = ros_conversion::fromGridMsg(*g, cells_to_frame);
        Eigen::Isometry3d to_out;
        if (!lookup(frame_, stamp, g->header.frame_id, g->header.stamp, to_out)) continue;
        fuseGrid(src, to_out.cast<float>() * cells_to_frame, fused_);
      }
      std_msgs::Header h;
      h.stamp = stamp;
      h.frame_id = frame_;
      auto out = boost::make_shared<nav_msgs::OccupancyGrid>();
      ros_conversion::toGridMsg(fused_, h, *out);
      pub_.publish(out);
    } catch (const std::exception& e) {
      if (throttle()) NODELET_ERROR("grid from '%s' not fused: %s", inputs_[k].c_str(), e.what());
    }
  }

  /// A grid its input's tf queue dropped: pushed out of a full queue, or older than tf keeps.
  void onDropped(std::size_t k, const nav_msgs::OccupancyGridConstPtr& msg, TfDrop reason) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!throttle()) return;
    const char* why = reason == TfDrop::QueueFull
                          ? "a newer grid pushed it out of the tf queue (tf_queue_size) before its transforms came"
                      : reason == TfDrop::EmptyFrameId ? "its header.frame_id is empty"
                                                       : "its stamp is older than the transforms tf keeps";
    NODELET_WARN("grid from '%s' (frame '%s', t = %.3f) not fused: %s", inputs_[k].c_str(),
                 ros_conversion::printable(msg->header.frame_id).c_str(), msg->header.stamp.toSec(), why);
  }

  /// target <- source at the given stamps (through fixed_frame when set); identity for one frame.
  bool lookup(const std::string& target, const ros::Time& target_stamp, const std::string& source,
              const ros::Time& source_stamp, Eigen::Isometry3d& out) {
    const std::string src = !source.empty() && source[0] == '/' ? source.substr(1) : source;
    if (src == target && (fixed_frame_.empty() || target_stamp == source_stamp)) {
      out = Eigen::Isometry3d::Identity();
      return true;
    }
    try {  // no waiting: the tf queue released the grid once its transforms were there
      out = tf2::transformToEigen(
          fixed_frame_.empty() ? tf_buffer_->lookupTransform(target, src, source_stamp)
                               : tf_buffer_->lookupTransform(target, target_stamp, src, source_stamp, fixed_frame_));
      return true;
    } catch (const tf2::TransformException& e) {
      if (throttle()) {
        NODELET_WARN("no transform from '%s' to '%s' at t = %.3f: %s", ros_conversion::printable(src).c_str(),
                     target.c_str(), source_stamp.toSec(), ros_conversion::printable(e.what(), 512).c_str());
      }
      return false;
    }
  }

  /// Per-instance throttling (called with mutex_ held).
  bool throttle(double period = 5.0) {
    const ros::WallTime now = ros::WallTime::now();
    if (!last_warning_.isZero() && (now - last_warning_).toSec() < period) return false;
    last_warning_ = now;
    return true;
  }

  std::vector<std::string> inputs_;
  std::string frame_, centre_frame_, fixed_frame_;
  double max_age_ = 0.5;
  GridParams params_;
  using GridQueue = TfQueue<nav_msgs::OccupancyGrid>;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::vector<std::unique_ptr<GridQueue>> queues_;  // per input, made in onInit

  std::mutex subs_mutex_;  // subs_
  std::vector<ros::Subscriber> subs_;
  std::mutex mutex_;                                     // everything below
  std::vector<nav_msgs::OccupancyGridConstPtr> latest_;  // per input
  FreeSpaceGrid fused_;
  ros::Publisher pub_;
  ros::WallTime last_warning_;
};

}  // namespace hfsd

PLUGINLIB_EXPORT_CLASS(hfsd::GridFusionNodelet, nodelet::Nodelet)
