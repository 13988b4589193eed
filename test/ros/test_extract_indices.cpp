// extract_indices.test: pcl_ros's pcl/ExtractIndices, in the detector's manager, applies our
// ground_indices to the input cloud; for the same cloud (stamp) its output must hold exactly
// the points of our `ground` output (output_frame sensor: the input's x/y/z, bit for bit).
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <vector>

#include "hfsd/cloud_view.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros_test_util.hpp"

namespace {

using sensor_msgs::PointCloud2ConstPtr;

/// x/y/z of every point as raw float bits, sorted: equal sets compare equal exactly.
std::vector<std::array<std::uint32_t, 3>> sortedXyz(const sensor_msgs::PointCloud2& cloud) {
  const hfsd::CloudView v = hfsd::ros_conversion::viewOf(cloud);
  std::vector<std::array<std::uint32_t, 3>> out;
  out.reserve(v.size());
  for (std::uint32_t r = 0; r < v.height; ++r) {
    for (std::uint32_t c = 0; c < v.width; ++c) {
      const std::uint8_t* p = v.point(r, c);
      std::array<std::uint32_t, 3> q{};
      const float f[3] = {hfsd::readField(p, v.x), hfsd::readField(p, v.y), hfsd::readField(p, v.z)};
      std::memcpy(q.data(), f, sizeof f);
      out.push_back(q);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ExtractIndices, GroundIndicesThroughPclRosGiveTheGroundCloud) {
  ros::NodeHandle nh;
  std::mutex m;
  std::map<ros::Time, PointCloud2ConstPtr> ground, extracted;
  auto keep = [&](std::map<ros::Time, PointCloud2ConstPtr>& into) {
    return [&m, &into](const PointCloud2ConstPtr& c) {
      std::lock_guard<std::mutex> l(m);
      into[c->header.stamp] = c;
    };
  };
  ros::Subscriber sg = nh.subscribe<sensor_msgs::PointCloud2>("ground", 20, keep(ground));
  ros::Subscriber se = nh.subscribe<sensor_msgs::PointCloud2>("ground_extracted", 20, keep(extracted));
  ros::AsyncSpinner spinner(2);
  spinner.start();

  // Three clouds seen both ways (generous wait: it only ends a hung test).
  std::vector<std::pair<PointCloud2ConstPtr, PointCloud2ConstPtr>> pairs;
  const bool paired = hfsd_test::waitFor(
      [&] {
        std::lock_guard<std::mutex> l(m);
        pairs.clear();
        for (const auto& [stamp, e] : extracted) {
          auto it = ground.find(stamp);
          if (it != ground.end()) pairs.emplace_back(it->second, e);
        }
        return pairs.size() >= 3;
      },
      240.0);
  ASSERT_TRUE(paired) << "fewer than 3 ground_extracted clouds with the stamp of a ground cloud (" << extracted.size()
                      << " extracted, " << ground.size() << " ground)";
  for (const auto& [g, e] : pairs) {
    SCOPED_TRACE("cloud at " + std::to_string(g->header.stamp.toSec()));
    EXPECT_EQ(e->header.frame_id, g->header.frame_id) << "both in the input's frame";
    EXPECT_EQ(g->header.frame_id, "os_sensor");
    ASSERT_GT(g->width * g->height, 1000U) << "too little ground to compare";
    EXPECT_EQ(e->width * e->height, g->width * g->height) << "another number of points";
    EXPECT_EQ(e->point_step, g->point_step) << "another point layout";
    const auto a = sortedXyz(*g), b = sortedXyz(*e);
    EXPECT_TRUE(a == b) << "ExtractIndices on ground_indices did not give the ground points";
  }
  std::printf("%zu clouds: ground_extracted == ground (%u points in the first)\n", pairs.size(),
              pairs.front().first->width * pairs.front().first->height);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_ros_extract_indices");
  return RUN_ALL_TESTS();
}
