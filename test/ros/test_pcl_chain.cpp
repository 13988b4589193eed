// launch/pcl_chain.launch (pcl_chain.test): pcl/VoxelGrid, loaded in the detector's manager,
// down-samples `obstacles` into `obstacles_voxels`: for the same cloud (stamp) the output is in
// the same frame and holds one point per occupied leaf_size cube of the obstacles, each
// inside the obstacles' bounding box.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <tuple>

#include "hfsd/cloud_view.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros_test_util.hpp"

namespace {

using sensor_msgs::PointCloud2ConstPtr;

struct Points {
  std::vector<std::array<float, 3>> p;
};

std::vector<std::array<float, 3>> xyz(const sensor_msgs::PointCloud2& cloud) {
  const hfsd::CloudView v = hfsd::ros_conversion::viewOf(cloud);
  std::vector<std::array<float, 3>> out;
  for (std::uint32_t r = 0; r < v.height; ++r) {
    for (std::uint32_t c = 0; c < v.width; ++c) {
      const std::uint8_t* p = v.point(r, c);
      const std::array<float, 3> q{hfsd::readField(p, v.x), hfsd::readField(p, v.y), hfsd::readField(p, v.z)};
      if (std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2])) out.push_back(q);
    }
  }
  return out;
}

TEST(PclChain, VoxelGridOnObstaclesInTheSameManager) {
  ros::NodeHandle nh, pnh("~");
  double leaf = 0.5;
  pnh.param("leaf_size", leaf, 0.5);
  std::mutex m;
  std::map<ros::Time, PointCloud2ConstPtr> obstacles, voxels;
  auto keep = [&](std::map<ros::Time, PointCloud2ConstPtr>& into) {
    return [&m, &into](const PointCloud2ConstPtr& c) {
      std::lock_guard<std::mutex> l(m);
      into[c->header.stamp] = c;
    };
  };
  ros::Subscriber so = nh.subscribe<sensor_msgs::PointCloud2>("obstacles", 10, keep(obstacles));
  ros::Subscriber sv = nh.subscribe<sensor_msgs::PointCloud2>("obstacles_voxels", 10, keep(voxels));
  ros::AsyncSpinner spinner(2);
  spinner.start();

  PointCloud2ConstPtr in, out;
  const bool paired = hfsd_test::waitFor(
      [&] {
        std::lock_guard<std::mutex> l(m);
        for (const auto& [stamp, v] : voxels) {
          auto it = obstacles.find(stamp);
          if (it != obstacles.end()) {
            in = it->second;
            out = v;
            return true;
          }
        }
        return false;
      },
      240.0);
  ASSERT_TRUE(paired) << "no obstacles_voxels cloud with the stamp of an obstacles cloud (" << voxels.size()
                      << " voxel clouds, " << obstacles.size() << " obstacle clouds)";
  EXPECT_EQ(out->header.frame_id, in->header.frame_id);
  const auto pin = xyz(*in), pout = xyz(*out);
  ASSERT_GT(pin.size(), 1000U);
  ASSERT_GT(pout.size(), 10U);
  EXPECT_LT(pout.size(), pin.size() / 4) << "not down-sampled";

  std::set<std::tuple<long, long, long>> cells;
  std::array<float, 3> lo{1e30F, 1e30F, 1e30F}, hi{-1e30F, -1e30F, -1e30F};
  for (const auto& q : pin) {
    cells.insert({std::lround(std::floor(q[0] / leaf)), std::lround(std::floor(q[1] / leaf)),
                  std::lround(std::floor(q[2] / leaf))});
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], q[k]);
      hi[k] = std::max(hi[k], q[k]);
    }
  }
  // One centroid per occupied cube (a few may differ where a point sits on a cube face).
  const double n_cells = static_cast<double>(cells.size());
  EXPECT_NEAR(static_cast<double>(pout.size()), n_cells, 0.01 * n_cells + 2.0);
  std::size_t outside = 0;
  for (const auto& q : pout) {
    for (int k = 0; k < 3; ++k) outside += q[k] < lo[k] - 1e-3F || q[k] > hi[k] + 1e-3F;
  }
  EXPECT_EQ(outside, 0U) << "voxel centroids outside the obstacles' bounding box";
  std::printf("obstacles %zu points -> obstacles_voxels %zu (occupied %.2f m cubes: %zu)\n", pin.size(), pout.size(),
              leaf, cells.size());
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_ros_pcl_chain");
  return RUN_ALL_TESTS();
}
