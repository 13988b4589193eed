// hfsd_label_view (label_view.test): lazy (subscribes labels_color only while
// labels_color_tall has a subscriber); a 4 x 64 rgb8 image comes back 16 x 64 (aspect 4:1),
// every input row repeated 4 times, header and encoding kept; an image already at most 4:1
// comes back unchanged; a truncated image is dropped and the next good one still comes.
#include <gtest/gtest.h>
#include <ros/master.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>

#include <cstring>
#include <map>
#include <mutex>

#include "ros_test_util.hpp"

namespace {

using hfsd_test::waitFor;

/// Nodes the master lists for `topic`: kind 0 publishers, 1 subscribers.
std::size_t masterNodes(const std::string& topic, int kind) {
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  if (!ros::master::execute("getSystemState", request, response, payload, true)) {
    ADD_FAILURE() << "getSystemState failed";
    return 0;
  }
  XmlRpc::XmlRpcValue& list = payload[kind];  // [[topic, [node, ...]], ...]
  for (int i = 0; i < list.size(); ++i) {
    if (static_cast<std::string>(list[i][0]) == topic) return static_cast<std::size_t>(list[i][1].size());
  }
  return 0;
}

sensor_msgs::Image makeImage(std::uint32_t rows, std::uint32_t cols, std::uint32_t seq) {
  sensor_msgs::Image m;
  m.header.frame_id = "os_sensor";
  m.header.stamp = ros::Time(100 + seq, 0);
  m.encoding = "rgb8";
  m.width = cols;
  m.height = rows;
  m.step = cols * 3;
  m.data.resize(static_cast<std::size_t>(m.step) * rows);
  for (std::size_t i = 0; i < m.data.size(); ++i) m.data[i] = static_cast<std::uint8_t>(i * 7 + seq);
  return m;
}

TEST(LabelView, TallerCopyRowsRepeatedAndLazy) {
  ros::NodeHandle nh;
  ros::Publisher pub = nh.advertise<sensor_msgs::Image>("labels_color", 10);
  // Once the node is up (it advertises labels_color_tall), it has not subscribed its input.
  ASSERT_TRUE(waitFor([&] { return masterNodes("/labels_color_tall", 0) > 0; }, 60.0)) << "hfsd_label_view not up";
  EXPECT_EQ(masterNodes("/labels_color", 1), 0U) << "subscribed labels_color with nobody listening";

  std::mutex m;
  std::map<ros::Time, sensor_msgs::ImageConstPtr> got;
  ros::Subscriber sub =
      nh.subscribe<sensor_msgs::Image>("labels_color_tall", 10, [&](const sensor_msgs::ImageConstPtr& i) {
        std::lock_guard<std::mutex> l(m);
        got[i->header.stamp] = i;
      });
  ASSERT_TRUE(waitFor([&] { return pub.getNumSubscribers() > 0; }, 60.0)) << "no subscription to labels_color";
  const auto received = [&](const ros::Time& t) {
    std::lock_guard<std::mutex> l(m);
    auto it = got.find(t);
    return it == got.end() ? nullptr : it->second;
  };

  const sensor_msgs::Image wide = makeImage(4, 64, 1);
  pub.publish(wide);
  ASSERT_TRUE(waitFor([&] { return received(wide.header.stamp) != nullptr; }, 60.0));
  const auto tall = received(wide.header.stamp);
  EXPECT_EQ(tall->header.frame_id, "os_sensor");
  EXPECT_EQ(tall->encoding, "rgb8");
  EXPECT_EQ(tall->width, 64U);
  ASSERT_EQ(tall->height, 16U);
  ASSERT_EQ(tall->step, wide.step);
  ASSERT_EQ(tall->data.size(), static_cast<std::size_t>(tall->step) * tall->height);
  for (std::uint32_t r = 0; r < tall->height; ++r) {
    EXPECT_EQ(0, std::memcmp(tall->data.data() + r * tall->step, wide.data.data() + (r / 4) * wide.step, wide.step))
        << "row " << r;
  }

  sensor_msgs::Image broken = makeImage(4, 64, 2);
  broken.data.resize(10);
  pub.publish(broken);
  const sensor_msgs::Image square = makeImage(32, 64, 3);
  pub.publish(square);
  ASSERT_TRUE(waitFor([&] { return received(square.header.stamp) != nullptr; }, 60.0)) << "stopped after a bad image";
  EXPECT_EQ(received(broken.header.stamp), nullptr);
  const auto same = received(square.header.stamp);
  EXPECT_EQ(same->height, 32U);
  EXPECT_EQ(same->data, square.data);

  sub.shutdown();
  EXPECT_TRUE(waitFor([&] { return pub.getNumSubscribers() == 0; }, 60.0)) << "kept labels_color after all left";
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_label_view");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
