// hfsd/GridFusionNodelet: one free_space_grid from several sensors. Subscribes the
// free_space_grid of N hfsd/FreeSpaceNodelet instances (or any nav_msgs/OccupancyGrid) and, on
// every input, publishes their fusion: occupied wins over free, free over unknown
// (hfsd::fuseGrid), in one frame, centred on the vehicle. Lazy: subscribes to the inputs only
// while someone subscribes to its own free_space_grid, so the detectors build no grid either.
//
// Private parameters (read once at load):
//   inputs          list of grid topics (required), e.g. [front/free_space_grid, rear/free_space_grid]
//   frame           output frame, z up (base_link)
//   centre_frame    the grid is centred on this frame's origin (default: frame; with frame odom:
//                   base_link)
//   grid_resolution m (0.1), grid_size m (40)
//   max_age         s (0.5): an input older than this relative to the newest is left out
//   fixed_frame     "" (default): each input is transformed into `frame` at its own stamp;
//                   e.g. odom: moved from its stamp to the output's through odom (a moving
//                   vehicle whose sensors fire at different times)
//   tf_timeout      s (0.1)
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

namespace hfsd {

class GridFusionNodelet : public nodelet_topic_tools::NodeletLazy {
 public:
  ~GridFusionNodelet() override {
    std::lock_guard<std::mutex> lock(subs_mutex_);
    for (ros::Subscriber& s : subs_) s.shutdown();
  }

 private:
  void onInit() override {
    NodeletLazy::onInit();
    if (!pnh_->getParam("inputs", inputs_) || inputs_.empty()) {
      NODELET_FATAL("~inputs (a list of nav_msgs/OccupancyGrid topics) is missing or empty: nothing to fuse");
    }
    pnh_->param<std::string>("frame", frame_, "base_link");
    pnh_->param<std::string>("centre_frame", centre_frame_, frame_);
    pnh_->param<std::string>("fixed_frame", fixed_frame_, "");
    double resolution = 0.1, size = 40.0;
    pnh_->param("grid_resolution", resolution, resolution);
    pnh_->param("grid_size", size, size);
    pnh_->param("max_age", max_age_, 0.5);
    pnh_->param("tf_timeout", tf_timeout_, 0.1);
    params_.resolution = static_cast<float>(resolution);
    params_.size = static_cast<float>(size);
    const std::string problem = checkGridParams(params_);
    if (!problem.empty()) {
      NODELET_ERROR("%s; using grid_resolution 0.1, grid_size 40", problem.c_str());
      params_ = GridParams();
    }
    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, *nh_);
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
  // callback, so they never hold mutex_ (onGrid's) while subscribing or shutting down.
  void subscribe() override {
    std::lock_guard<std::mutex> lock(subs_mutex_);
    subs_.clear();
    for (std::size_t k = 0; k < inputs_.size(); ++k) {
      try {
        subs_.push_back(nh_->subscribe<nav_msgs::OccupancyGrid>(
            inputs_[k], 1, [this, k](const nav_msgs::OccupancyGridConstPtr& m) { onGrid(k, m); }));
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
    std::lock_guard<std::mutex> lock(mutex_);
    latest_.assign(inputs_.size(), nullptr);  // stale grids never come back after a pause
  }

  // ----------------------------------------------------------------------- the story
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

  /// target <- source at the given stamps (through fixed_frame when set); identity for one frame.
  bool lookup(const std::string& target, const ros::Time& target_stamp, const std::string& source,
              const ros::Time& source_stamp, Eigen::Isometry3d& out) {
    const std::string src = !source.empty() && source[0] == '/' ? source.substr(1) : source;
    if (src == target && (fixed_frame_.empty() || target_stamp == source_stamp)) {
      out = Eigen::Isometry3d::Identity();
      return true;
    }
    try {
      const ros::Duration timeout(tf_timeout_);
      out = tf2::transformToEigen(
          fixed_frame_.empty()
              ? tf_buffer_->lookupTransform(target, src, source_stamp, timeout)
              : tf_buffer_->lookupTransform(target, target_stamp, src, source_stamp, fixed_frame_, timeout));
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
  double max_age_ = 0.5, tf_timeout_ = 0.1;
  GridParams params_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;

  std::mutex subs_mutex_;  // subs_
  std::vector<ros::Subscriber> subs_;
  std::mutex mutex_;  // everything below
  std::vector<nav_msgs::OccupancyGridConstPtr> latest_;  // per input
  FreeSpaceGrid fused_;
  ros::Publisher pub_;
  ros::WallTime last_warning_;
};

}  // namespace hfsd

PLUGINLIB_EXPORT_CLASS(hfsd::GridFusionNodelet, nodelet::Nodelet)
