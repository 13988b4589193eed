#include "ros/nodelet_diagnostics.hpp"

#include <algorithm>
#include <cstdio>

#include <ros/console.h>

namespace hfsd {

std::string tfDropText(const TfDropped& d, int tf_queue_size) {
  switch (d.reason) {
    case TfDrop::QueueFull:
      return "the tf queue is full (tf_queue_size " + std::to_string(tf_queue_size) +
             " clouds wait for their transforms): the oldest one is dropped";
    case TfDrop::TimeJumpedBack: return "ros::Time jumped back while the cloud waited for it";
    case TfDrop::Timeout: {
      char waited[64];
      std::snprintf(waited, sizeof waited, "not there within tf_timeout %g s", d.timeout);
      return std::string(waited) + (d.tf_error.empty() ? "" : " (" + d.tf_error + ")");
    }
    case TfDrop::EmptyFrameId: return "its header.frame_id is empty";
    case TfDrop::OlderThanTf: break;
  }
  return "its stamp is older than the transforms tf keeps";
}

std::string causeOf(const std::string& problem) { return problem.substr(0, problem.find_first_of("0123456789")); }

void NodeletDiagnostics::setLogPeriod(double seconds) {
  std::lock_guard<std::mutex> lock(mutex_);
  log_period_ = seconds;
}

void NodeletDiagnostics::received() {
  std::lock_guard<std::mutex> lock(mutex_);
  ++received_;
  ++window_received_;
}

void NodeletDiagnostics::processed(double ms, bool no_valid_return) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++processed_;
  no_valid_return_ += no_valid_return;
  ++window_processed_;
  last_ms_ = ms;
  window_ms_sum_ += ms;
  window_ms_max_ = std::max(window_ms_max_, ms);
}

void NodeletDiagnostics::dropped(Drop why, const std::string& problem) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++window_dropped_;
  last_problem_ = problem;
  switch (why) {
    case Drop::Tf: ++dropped_tf_; break;
    case Drop::TfQueueFull: ++dropped_tf_queue_full_; break;
    case Drop::Malformed: ++dropped_malformed_; break;
    case Drop::Exception: ++dropped_exception_; break;
  }
}

void NodeletDiagnostics::gridSkippedTf() {
  std::lock_guard<std::mutex> lock(mutex_);
  ++grid_skipped_tf_;
}

bool NodeletDiagnostics::shouldLog(const std::string& problem) {
  std::lock_guard<std::mutex> lock(mutex_);
  const ros::WallTime now = ros::WallTime::now();
  if (last_logged_.size() > 64) last_logged_.clear();  // bounded, whatever the input
  ros::WallTime& last = last_logged_[causeOf(problem)];
  if (!last.isZero() && (now - last).toSec() < log_period_) return false;
  last = now;
  return true;
}

double NodeletDiagnostics::timeJumpBack(const ros::Time& now) {
  std::lock_guard<std::mutex> lock(mutex_);
  double back = 0.0;
  if (now < last_cloud_time_) {
    back = (last_cloud_time_ - now).toSec();
    ++time_jumps_;
  }
  last_cloud_time_ = now;
  return back;
}

bool NodeletDiagnostics::isRepeatedDelivery(const sensor_msgs::PointCloud2ConstPtr& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (last_msg_.lock() == msg) {
    ++repeated_;
    return true;
  }
  last_msg_ = msg;
  return false;
}

void NodeletDiagnostics::report(diagnostic_updater::DiagnosticStatusWrapper& stat, bool subscribed) {
  std::lock_guard<std::mutex> lock(mutex_);
  const ros::WallTime now = ros::WallTime::now();
  const double dt = (now - window_start_).toSec();
  const double rate = dt > 0.0 ? static_cast<double>(window_received_) / dt : 0.0;
  if (window_dropped_ > 0) {
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "dropped %zu of %zu clouds: %s", window_dropped_,
                  window_received_, last_problem_.c_str());
  } else if (!subscribed) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle: nobody subscribes to the outputs");
  } else {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "ok");
  }
  stat.add("subscribed to input", subscribed);
  stat.addf("input rate (Hz)", "%.2f", rate);
  stat.addf("processing time last (ms)", "%.2f", last_ms_);
  stat.addf("processing time mean (ms)", "%.2f",
            window_processed_ ? window_ms_sum_ / static_cast<double>(window_processed_) : 0.0);
  stat.addf("processing time max (ms)", "%.2f", window_ms_max_);
  stat.add("clouds received", received_);
  stat.add("clouds processed", processed_);
  stat.add("dropped: tf", dropped_tf_);
  stat.add("dropped: tf queue full", dropped_tf_queue_full_);
  stat.add("dropped: malformed", dropped_malformed_);
  stat.add("dropped: exception", dropped_exception_);
  stat.add("repeated deliveries skipped", repeated_);
  stat.add("free_space_grid skipped: tf", grid_skipped_tf_);
  stat.add("clouds with no valid return", no_valid_return_);
  stat.add("time jumps back", time_jumps_);
  stat.add("last problem", last_problem_);
  window_received_ = window_dropped_ = window_processed_ = 0;
  window_ms_sum_ = window_ms_max_ = 0.0;
  window_start_ = now;
}

void DiagnosticsUpdater::start(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& node_name,
                               const std::string& hardware_id, const std::string& name, Task task) {
  updater_ = std::make_unique<diagnostic_updater::Updater>(nh, pnh, node_name);
  // A jump back before the timer's first tick must be seen as one too (the updater's due
  // time is from now).
  last_ = ros::Time::now();
  updater_->setHardwareID(hardware_id);
  updater_->add(name, std::move(task));
  timer_ = nh.createTimer(ros::Duration(0.5), [this, node_name](const ros::TimerEvent&) {
    try {
      const ros::Time now = ros::Time::now();
      const bool jumped = now < last_;
      last_ = now;
      if (jumped) {
        updater_->force_update();
      } else {
        updater_->update();
      }
    } catch (const std::exception& e) {
      ROS_ERROR_THROTTLE(10.0, "%s: diagnostics update failed: %s", node_name.c_str(), e.what());
    }
  });
}

}  // namespace hfsd
