// The tf queue of the nodelets: messages waiting for their transforms, holding no thread,
// built on tf2_ros::MessageFilter (bounded: a newer message pushes the oldest one out of a
// full queue). Around the filter it adds what both nodelets need:
// - each message waits with a payload (the detector's: the zero-copy view of its cloud, built
//   once on arrival; the queue holds the message as long as the payload, so the view stays valid);
// - a message whose transforms are there already is released in the thread that adds it;
//   otherwise, once they come (in the tf listener's thread), on the given callback queue;
// - every drop is reported to a callback with its reason (TfDrop), for diagnostics and
//   throttled warnings;
// - optionally a timeout (expire / expireEvery): a message that waited longer leaves, reported;
//   one whose transforms turn out to be there is released (tf2_ros's filter misses a transform
//   that arrives between its request and queueing the message);
// - clear() lets every waiting message go (neither released nor reported), e.g. while nobody
//   listens: a release already on the callback queue is skipped, one running is waited for.
// The filter itself is never cleared: that races with tf2 calling it from the listener's
// thread; the messages it still holds after clear() are ignored when it lets them out.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <boost/make_shared.hpp>
#include <ros/callback_queue_interface.h>
#include <ros/message_traits.h>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/message_filter.h>

namespace hfsd {

/// Why a message left the tf queue without being released.
enum class TfDrop {
  QueueFull,       ///< a newer message pushed it, the oldest, out of the full queue
  OlderThanTf,     ///< its stamp is older than the transforms the tf buffer keeps
  EmptyFrameId,    ///< its header.frame_id is empty
  Timeout,         ///< its transforms were not there within the timeout
  TimeJumpedBack,  ///< ros::Time jumped back while it waited (a looping rosbag)
};

/// A drop, as reported to the queue's drop callback.
struct TfDropped {
  TfDrop reason = TfDrop::OlderThanTf;
  std::string tf_error;  ///< Timeout: tf2's reason why the transform is missing ("" if none)
  double timeout = 0.0;  ///< Timeout: the timeout it waited, s
};

/// target <- source at `stamp`, looked up without waiting (a released message's transforms
/// are there); identity when the frames are equal (a leading '/' ignored). Throws
/// tf2::TransformException.
inline Eigen::Isometry3d transformAt(const tf2_ros::Buffer& buffer, const std::string& target,
                                     const std::string& source, const ros::Time& stamp) {
  const auto strip = [](const std::string& f) { return !f.empty() && f[0] == '/' ? f.substr(1) : f; };
  if (strip(target) == strip(source)) return Eigen::Isometry3d::Identity();
  return tf2::transformToEigen(buffer.lookupTransform(strip(target), strip(source), stamp));
}

/// The payload of a queue whose messages need none.
struct NoPayload {};

/// The queue of one input: messages `M` (with a header), each with a `Payload` (copyable,
/// default-constructible), waiting for the transforms to every target frame. Thread-safe.
template <class M, class Payload = NoPayload>
class TfQueue {
 public:
  using MsgPtr = boost::shared_ptr<const M>;
  using Released = std::function<void(const MsgPtr&, const Payload&)>;
  using Dropped = std::function<void(const MsgPtr&, const TfDropped&)>;

  /// Waits for the transforms from each message's frame to every frame of `targets` (at the
  /// message's stamp) in `buffer`, at most `size` messages. Released messages go to
  /// `released` (on `callbacks` unless released inside add()), drops to `dropped` in the thread
  /// that finds them (add()'s, the tf listener's, expire()'s); neither may throw into tf2.
  TfQueue(tf2_ros::Buffer& buffer, std::vector<std::string> targets, std::uint32_t size,
          ros::CallbackQueueInterface& callbacks, Released released, Dropped dropped)
      : buffer_(buffer), callbacks_(callbacks), released_(std::move(released)), dropped_(std::move(dropped)) {
    // No callback queue for the filter: it calls us in the thread that adds or in tf's.
    filter_ = std::make_unique<Filter>(buffer, "", size, static_cast<ros::CallbackQueueInterface*>(nullptr));
    setTargetFrames(std::move(targets));
    filter_->registerCallback([this](const MsgPtr& m) { onFilterReleased(m); });
    filter_->registerFailureCallback(
        [this](const MsgPtr& m, tf2_ros::FilterFailureReason r) { onFilterDropped(m, r); });
  }

  /// Stop the tf listener feeding `buffer` first: its thread calls the filter.
  ~TfQueue() {
    expiry_.stop();
    filter_.reset();
    callbacks_.removeByID(id());  // waits for a release being processed
  }
  TfQueue(const TfQueue&) = delete;
  TfQueue& operator=(const TfQueue&) = delete;

  /// For the messages added from now on.
  void setTargetFrames(std::vector<std::string> targets) {
    for (std::string& t : targets) t = strip(t);
    {
      std::lock_guard<std::mutex> lock(targets_mutex_);
      targets_ = targets;
    }
    filter_->setTargetFrames(targets);
  }

  /// `msg` waits for its transforms. Released right here when they are there (or none is
  /// needed: its frame is every target), else later; or dropped, now or later.
  void add(const MsgPtr& msg, const Payload& payload) {
    const std::uint64_t generation = generation_;
    if (needsNoTransform(*msg)) {
      release(msg, payload, generation);
      return;
    }
    bool ready = false;
    {
      std::lock_guard<std::mutex> f(filter_mutex_);
      {
        std::lock_guard<std::mutex> w(waiting_mutex_);
        waiting_.push_back({msg, payload, ros::Time::now(), generation});
      }
      t_adding_ = {this, msg.get(), false};
      filter_->add(msg);  // may call onFilterReleased / onFilterDropped right here
      ready = t_adding_.ready;
      t_adding_ = {};
    }
    if (ready) release(msg, payload, generation);  // in this thread, after the filter's locks
  }

  /// Lets every waiting message go: none of them is released or reported as dropped, nor is
  /// a release already on the callback queue processed. Waits for a release being processed.
  void clear() {
    std::unique_lock<std::shared_mutex> lock(release_mutex_);
    ++generation_;
    std::lock_guard<std::mutex> w(waiting_mutex_);
    waiting_.clear();
  }

  /// Messages that waited longer than `timeout` s of ros::Time (or across a jump back of it)
  /// leave: dropped (Timeout, TimeJumpedBack), or released when their transforms are there.
  void expire(double timeout) {
    std::vector<Waiting> expired;
    ros::Time now;
    {
      std::lock_guard<std::mutex> w(waiting_mutex_);
      now = ros::Time::now();  // read under the lock: no message can have come in after it
      for (auto it = waiting_.begin(); it != waiting_.end();) {
        if (now < it->since || (now - it->since).toSec() > timeout) {
          expired.push_back(std::move(*it));
          it = waiting_.erase(it);
        } else {
          ++it;
        }
      }
    }
    for (Waiting& e : expired) {
      TfDropped d;
      d.reason = now < e.since ? TfDrop::TimeJumpedBack : TfDrop::Timeout;
      d.timeout = timeout;
      if (d.reason == TfDrop::Timeout && canTransform(*e.msg, &d.tf_error)) {
        post(std::move(e));
        continue;
      }
      dropped_(e.msg, d);
    }
  }

  /// expire(timeout()) on a timer of `nh` (its callback queue), every 10 ms.
  void expireEvery(ros::NodeHandle& nh, std::function<double()> timeout) {
    expiry_ = nh.createTimer(ros::Duration(0.01), [this, timeout](const ros::TimerEvent&) {
      try {
        expire(timeout());
      } catch (const std::exception& e) {
        ROS_ERROR_THROTTLE(10.0, "tf queue expiry failed: %s", e.what());
      }
    });
  }

  /// Messages waiting now.
  std::size_t size() const {
    std::lock_guard<std::mutex> w(waiting_mutex_);
    return waiting_.size();
  }

 private:
  using Filter = tf2_ros::MessageFilter<M>;
  struct Waiting {
    MsgPtr msg;  // keeps what `payload` refers to alive
    Payload payload;
    ros::Time since;
    std::uint64_t generation = 0;
  };
  /// The message this thread is adding to a queue right now (onFilterReleased, onFilterDropped).
  struct Adding {
    const TfQueue* queue = nullptr;
    const M* msg = nullptr;
    bool ready = false;  ///< released inside the filter's add()
  };
  /// A released message on the callback queue.
  struct ReleaseCall : ros::CallbackInterface {
    ReleaseCall(TfQueue* q, Waiting w) : queue(q), waiting(std::move(w)) {}
    CallResult call() override {
      try {
        queue->release(waiting.msg, waiting.payload, waiting.generation);
      } catch (const std::exception& e) {  // never throw into roscpp
        ROS_ERROR_THROTTLE(10.0, "tf queue release: %s", e.what());
      }
      return Success;
    }
    TfQueue* queue;
    Waiting waiting;
  };

  static std::string strip(const std::string& frame) {
    return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame;
  }
  static std::string frameOf(const M& m) { return strip(ros::message_traits::FrameId<M>::value(m)); }
  std::uint64_t id() const { return reinterpret_cast<std::uint64_t>(this); }
  std::vector<std::string> targets() const {
    std::lock_guard<std::mutex> lock(targets_mutex_);
    return targets_;
  }
  bool needsNoTransform(const M& m) const {
    const std::string frame = frameOf(m);
    const std::vector<std::string> t = targets();
    if (frame.empty() || t.empty()) return false;
    for (const std::string& target : t) {
      if (target != frame) return false;
    }
    return true;
  }
  bool canTransform(const M& m, std::string* error) const {
    const std::string source = frameOf(m);
    const ros::Time stamp = ros::message_traits::TimeStamp<M>::value(m);
    for (const std::string& target : targets()) {
      if (!buffer_.canTransform(target, source, stamp, error)) return false;
    }
    return true;
  }

  void release(const MsgPtr& msg, const Payload& payload, std::uint64_t generation) {
    std::shared_lock<std::shared_mutex> lock(release_mutex_);
    if (generation != generation_) return;  // let go by clear()
    released_(msg, payload);
  }
  void post(Waiting w) { callbacks_.addCallback(boost::make_shared<ReleaseCall>(this, std::move(w)), id()); }

  /// Removes `msg` from the waiting messages into `out`; false when it was not there.
  bool take(const M* msg, Waiting& out) {
    std::lock_guard<std::mutex> w(waiting_mutex_);
    for (auto it = waiting_.begin(); it != waiting_.end(); ++it) {
      if (it->msg.get() == msg) {
        out = std::move(*it);
        waiting_.erase(it);
        return true;
      }
    }
    return false;
  }

  void onFilterReleased(const MsgPtr& msg) {
    Waiting w;
    if (!take(msg.get(), w)) return;  // let go or expired meanwhile
    if (t_adding_.queue == this && t_adding_.msg == msg.get()) {
      t_adding_.ready = true;
      return;
    }
    post(std::move(w));
  }

  /// Inside add() of another message, the filter drops the oldest of a full queue; otherwise
  /// its stamp is older than the tf buffer can ever answer (at once, or once tf moved past it).
  void onFilterDropped(const MsgPtr& msg, tf2_ros::FilterFailureReason reason) {
    try {
      Waiting w;
      if (!take(msg.get(), w)) return;
      TfDropped d;
      if (reason == tf2_ros::filter_failure_reasons::EmptyFrameID) {
        d.reason = TfDrop::EmptyFrameId;
      } else if (reason == tf2_ros::filter_failure_reasons::Unknown && t_adding_.queue == this &&
                 t_adding_.msg != msg.get()) {
        d.reason = TfDrop::QueueFull;
      } else {
        d.reason = TfDrop::OlderThanTf;
      }
      dropped_(msg, d);
    } catch (const std::exception& e) {  // called by tf2 or the filter: never throw into them
      ROS_ERROR_THROTTLE(10.0, "tf queue drop: %s", e.what());
    }
  }

  tf2_ros::Buffer& buffer_;
  ros::CallbackQueueInterface& callbacks_;
  Released released_;
  Dropped dropped_;
  mutable std::mutex targets_mutex_;
  std::vector<std::string> targets_;
  std::mutex filter_mutex_;                   // around filter_->add; taken before waiting_mutex_
  mutable std::mutex waiting_mutex_;          // waiting_
  std::list<Waiting> waiting_;                // the messages in the filter, oldest first
  std::shared_mutex release_mutex_;           // shared while releasing, unique in clear()
  std::atomic<std::uint64_t> generation_{0};  // clear() counts up
  std::unique_ptr<Filter> filter_;
  ros::Timer expiry_;
  inline static thread_local Adding t_adding_{};
};

}  // namespace hfsd
