// The detector nodelet's bookkeeping: counters for /diagnostics, per-cause log throttling,
// time jumps and repeated in-process deliveries. Thread-safe (one mutex); no logging itself.
// DiagnosticsUpdater publishes them: diagnostic_updater's Updater on a timer.
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <boost/shared_ptr.hpp>
#include <boost/weak_ptr.hpp>
#include <diagnostic_updater/DiagnosticStatusWrapper.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/node_handle.h>
#include <ros/timer.h>
#include <ros/time.h>
#include <sensor_msgs/PointCloud2.h>

#include "ros/tf_queue.hpp"

namespace hfsd {

/// Why a cloud was not processed: no transform (within tf_timeout, or older than tf keeps),
/// pushed out of the full tf queue, refused as malformed, an exception.
enum class Drop { Tf, TfQueueFull, Malformed, Exception };

/// Why a cloud left the tf queue, for the log and the diagnostics ("the tf queue is full
/// (tf_queue_size 3 clouds wait ...", "its stamp is older than the transforms tf keeps", ...).
std::string tfDropText(const TfDropped& d, int tf_queue_size);

/// The part of a problem's text before its first digit: "data holds 96 bytes < ..." and
/// "data holds 120 bytes < ..." are one cause for throttling, "field 'z' missing" another.
std::string causeOf(const std::string& problem);

class NodeletDiagnostics {
 public:
  /// The same cause is logged again after this many seconds at the earliest (0: every time).
  void setLogPeriod(double seconds);

  void received();
  void processed(double ms, bool no_valid_return);
  void dropped(Drop why, const std::string& problem);
  void gridSkippedTf();

  /// Per-instance, per-cause throttling: true when `problem` should be logged now (a new
  /// cause at once, the same cause after the log period). The *_THROTTLE macros keep one timer
  /// per call site, shared by every instance in the manager, so one sensor's errors would
  /// hide another's, and one cause would hide the next.
  bool shouldLog(const std::string& problem);

  /// Seconds ros::Time went back since the last cloud (a looping rosbag), 0 when it did not.
  double timeJumpBack(const ros::Time& now);

  /// roscpp can link an in-process publisher to a subscription twice when the nodelet
  /// subscribes while the publisher advertises, and then hands over every message twice:
  /// true for the same object again (it is counted and skipped).
  bool isRepeatedDelivery(const sensor_msgs::PointCloud2ConstPtr& msg);

  /// Fills the status and starts a new window (rate, processing time, drops).
  void report(diagnostic_updater::DiagnosticStatusWrapper& stat, bool subscribed);

 private:
  std::mutex mutex_;
  double log_period_ = 5.0;
  std::size_t received_ = 0, processed_ = 0;
  std::size_t dropped_tf_ = 0, dropped_tf_queue_full_ = 0, dropped_malformed_ = 0, dropped_exception_ = 0;
  std::size_t repeated_ = 0;         // the same in-process message delivered again (skipped)
  std::size_t grid_skipped_tf_ = 0;  // clouds without free_space_grid: no target -> grid_frame
  std::size_t no_valid_return_ = 0;  // processed clouds without a single valid point
  std::size_t time_jumps_ = 0;       // ros::Time went backwards
  std::size_t window_received_ = 0, window_dropped_ = 0, window_processed_ = 0;
  double window_ms_sum_ = 0.0, window_ms_max_ = 0.0, last_ms_ = 0.0;
  std::string last_problem_;
  ros::WallTime window_start_ = ros::WallTime::now();
  std::map<std::string, ros::WallTime> last_logged_;  // by causeOf(problem)
  ros::Time last_cloud_time_;
  boost::weak_ptr<const sensor_msgs::PointCloud2> last_msg_;
};

/// /diagnostics of one nodelet: a diagnostic_updater::Updater (on `nh`, reading its settings
/// from `pnh`) with one task, `name`, updated on a 0.5 s timer of `nh`. Updater::update() waits
/// until ros::Time reaches its next due time: after a jump back (a looping rosbag with
/// use_sim_time) that would be one bag length of silence, so a jump back forces an update.
class DiagnosticsUpdater {
 public:
  using Task = std::function<void(diagnostic_updater::DiagnosticStatusWrapper&)>;
  void start(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& node_name, const std::string& hardware_id,
             const std::string& name, Task task);
  /// Stops the timer (waits for an update running).
  void stop() { timer_.stop(); }

 private:
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::Timer timer_;
  ros::Time last_;  // only the timer touches it
};

}  // namespace hfsd
