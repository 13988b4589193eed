// The nodelets' tf queue (src/ros/tf_queue.hpp) on its own, without a master: clouds go in,
// transforms are set into the tf buffer directly (as the tf listener's thread does), released
// clouds come through a callback queue this test drains, and ros::Time is simulated, so every
// step is deterministic (no waiting).
#include <set>
#include <string>
#include <vector>

#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <ros/callback_queue.h>
#include <ros/time.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>

#include "ros/cloud_conversion.hpp"
#include "ros/tf_queue.hpp"

namespace {

using sensor_msgs::PointCloud2;
using sensor_msgs::PointCloud2ConstPtr;
using Queue = hfsd::TfQueue<PointCloud2, hfsd::CloudView>;

/// A 4-point x/y/z cloud in `frame` at `stamp` (seconds).
PointCloud2ConstPtr cloud(const std::string& frame, double stamp) {
  auto m = boost::make_shared<PointCloud2>();
  m->header.frame_id = frame;
  m->header.stamp = ros::Time(stamp);
  m->height = 1;
  m->width = 4;
  m->fields = {hfsd::ros_conversion::pointField("x", 0, sensor_msgs::PointField::FLOAT32),
               hfsd::ros_conversion::pointField("y", 4, sensor_msgs::PointField::FLOAT32),
               hfsd::ros_conversion::pointField("z", 8, sensor_msgs::PointField::FLOAT32)};
  m->point_step = 12;
  m->row_step = 48;
  m->data.assign(48, 0);
  m->is_dense = true;
  return m;
}

/// What the queue released and dropped, in order.
struct Record {
  std::vector<PointCloud2ConstPtr> released;
  std::vector<const std::uint8_t*> released_views;  // CloudView::data of each release
  std::vector<PointCloud2ConstPtr> dropped;
  std::vector<hfsd::TfDropped> drops;
};

class TfQueueTest : public testing::Test {
 protected:
  void SetUp() override {
    ros::Time::init();  // simulated time: ros::Time::now() is what setNow says
    ros::Time::setNow(ros::Time(3000.0));
  }
  std::unique_ptr<Queue> makeQueue(std::uint32_t size, const std::string& target = "base_link") {
    return std::make_unique<Queue>(
        buffer, std::vector<std::string>{target}, size, callbacks,
        [this](const PointCloud2ConstPtr& m, const hfsd::CloudView& v) {
          rec.released.push_back(m);
          rec.released_views.push_back(v.data);
        },
        [this](const PointCloud2ConstPtr& m, const hfsd::TfDropped& d) {
          rec.dropped.push_back(m);
          rec.drops.push_back(d);
        });
  }
  /// base_link <- `child` at `stamp` (static: at every stamp).
  void sendTf(const std::string& child, double stamp, bool is_static) {
    geometry_msgs::TransformStamped ts;
    ts.header.frame_id = "base_link";
    ts.header.stamp = ros::Time(stamp);
    ts.child_frame_id = child;
    ts.transform.rotation.w = 1.0;
    ts.transform.translation.z = 1.8;
    ASSERT_TRUE(buffer.setTransform(ts, "test", is_static));
  }
  /// Adds `m` with its view, as the detector nodelet does.
  void add(Queue& q, const PointCloud2ConstPtr& m) { q.add(m, hfsd::ros_conversion::viewOf(*m)); }

  tf2_ros::Buffer buffer{ros::Duration(10.0), false};  // tf2's default cache: 10 s
  ros::CallbackQueue callbacks;
  Record rec;
};

// The transform comes after the cloud: the cloud waits (nothing released, nothing dropped),
// then it is released on the callback queue with the view built when it arrived; the queue
// kept the message alive, so the view still points into it.
TEST_F(TfQueueTest, ACloudWhoseTransformArrivesLaterIsReleasedWithItsView) {
  auto q = makeQueue(3);
  PointCloud2ConstPtr m = cloud("sensor", 3000.0);
  const PointCloud2* const sent = m.get();
  const std::uint8_t* const data = m->data.data();
  add(*q, m);
  m.reset();  // only the queue holds it now
  EXPECT_TRUE(rec.released.empty()) << "released before its transform existed";
  EXPECT_TRUE(rec.dropped.empty());
  EXPECT_EQ(q->size(), 1U);

  sendTf("sensor", 3000.0, true);  // tf calls the filter in this thread: the release is queued
  EXPECT_TRUE(rec.released.empty()) << "released in tf's thread, not on the callback queue";
  callbacks.callAvailable();
  ASSERT_EQ(rec.released.size(), 1U) << "the cloud was not released once its transform came";
  EXPECT_EQ(rec.released[0].get(), sent) << "another object than the one added came out";
  EXPECT_EQ(rec.released_views[0], data) << "the released view is not the one built on arrival";
  EXPECT_TRUE(rec.dropped.empty());
  EXPECT_EQ(q->size(), 0U);
}

// A transform already there (or none needed: the cloud is in the target frame) releases the
// cloud inside add(), in the caller's thread, not through the callback queue.
TEST_F(TfQueueTest, ACloudWhoseTransformIsThereIsReleasedInsideAdd) {
  auto q = makeQueue(3);
  sendTf("sensor", 3000.0, true);
  add(*q, cloud("sensor", 3000.0));
  EXPECT_EQ(rec.released.size(), 1U) << "not released inside add()";
  add(*q, cloud("/base_link", 3000.0));
  EXPECT_EQ(rec.released.size(), 2U) << "a cloud in the target frame waited";
  EXPECT_TRUE(callbacks.isEmpty());
  EXPECT_EQ(q->size(), 0U);
}

// tf keeps 10 s behind its newest transform: a cloud 20 s older can never be transformed and
// is dropped at once, with that reason.
TEST_F(TfQueueTest, ACloudOlderThanTheBufferIsDroppedWithItsReason) {
  auto q = makeQueue(3);
  sendTf("sensor", 3000.0, false);
  sendTf("sensor", 3001.0, false);
  add(*q, cloud("sensor", 2981.0));
  ASSERT_EQ(rec.drops.size(), 1U) << "a cloud older than the tf buffer was not dropped";
  EXPECT_EQ(rec.drops[0].reason, hfsd::TfDrop::OlderThanTf);
  EXPECT_EQ(rec.dropped[0]->header.stamp, ros::Time(2981.0));
  callbacks.callAvailable();
  EXPECT_TRUE(rec.released.empty());
  EXPECT_EQ(q->size(), 0U);
}

// Bounded: with room for 3, eight waiting clouds leave the newest three; the five oldest are
// dropped, oldest first, as QueueFull; the three come out once the transform does.
TEST_F(TfQueueTest, TheQueueIsBoundedTheOldestAreDroppedAsQueueFull) {
  auto q = makeQueue(3);
  std::vector<PointCloud2ConstPtr> in;
  for (int k = 0; k < 8; ++k) {
    in.push_back(cloud("sensor", 3000.0 + k));
    add(*q, in.back());
    EXPECT_LE(q->size(), 3U);
  }
  ASSERT_EQ(rec.drops.size(), 5U);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(rec.dropped[k], in[k]) << k;
    EXPECT_EQ(rec.drops[k].reason, hfsd::TfDrop::QueueFull) << k;
  }
  EXPECT_EQ(q->size(), 3U);
  sendTf("sensor", 0.0, true);
  callbacks.callAvailable();
  // (in the order tf2 answers its requests)
  EXPECT_EQ(std::set<PointCloud2ConstPtr>(rec.released.begin(), rec.released.end()),
            std::set<PointCloud2ConstPtr>(in.begin() + 5, in.end()))
      << "not the three newest clouds came out";
  EXPECT_EQ(rec.released.size(), 3U);
  EXPECT_EQ(rec.drops.size(), 5U);
}

// A cloud waiting longer than the timeout (ros::Time) is dropped as Timeout with tf's reason;
// one waiting across a jump back of ros::Time as TimeJumpedBack; before the timeout nothing.
TEST_F(TfQueueTest, ExpiryDropsAfterTheTimeoutAndAcrossAJumpBack) {
  auto q = makeQueue(3);
  add(*q, cloud("sensor", 3000.0));
  ros::Time::setNow(ros::Time(3000.05));
  q->expire(0.1);
  EXPECT_TRUE(rec.drops.empty()) << "dropped before the timeout";
  ros::Time::setNow(ros::Time(3000.2));
  q->expire(0.1);
  ASSERT_EQ(rec.drops.size(), 1U);
  EXPECT_EQ(rec.drops[0].reason, hfsd::TfDrop::Timeout);
  EXPECT_DOUBLE_EQ(rec.drops[0].timeout, 0.1);
  EXPECT_NE(rec.drops[0].tf_error.find("sensor"), std::string::npos) << rec.drops[0].tf_error;

  add(*q, cloud("sensor", 3000.2));
  ros::Time::setNow(ros::Time(2000.0));
  q->expire(100.0);
  ASSERT_EQ(rec.drops.size(), 2U);
  EXPECT_EQ(rec.drops[1].reason, hfsd::TfDrop::TimeJumpedBack);
  EXPECT_EQ(q->size(), 0U);
  EXPECT_TRUE(rec.released.empty());
}

// clear(): waiting clouds are let go, neither released nor dropped, and a release already on
// the callback queue is skipped; clouds added afterwards go through as before.
TEST_F(TfQueueTest, ClearLetsWaitingCloudsGoAndSkipsQueuedReleases) {
  auto q = makeQueue(3);
  add(*q, cloud("sensor_a", 3000.0));
  add(*q, cloud("sensor_b", 3000.0));
  sendTf("sensor_a", 0.0, true);  // queued, not yet processed
  q->clear();
  EXPECT_EQ(q->size(), 0U);
  callbacks.callAvailable();
  sendTf("sensor_b", 0.0, true);
  callbacks.callAvailable();
  EXPECT_TRUE(rec.released.empty()) << "a cloud let go by clear() came out";
  EXPECT_TRUE(rec.dropped.empty()) << "a cloud let go by clear() was reported as dropped";
  add(*q, cloud("sensor_a", 3000.0));
  EXPECT_EQ(rec.released.size(), 1U) << "the queue does not work after clear()";
}

}  // namespace
