// Checks, from a separate process, what a launch file's grids look like: the fused grid
// (~fused) against the inputs (~inputs) it was made of, and a marker topic (~markers).
//
// Private parameters: fused (topic), inputs (list of topics), markers (topic), grids (fused
// grids to check, 4), timeout (s, 120: the sanitizer build on a loaded machine is slow).
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <visualization_msgs/MarkerArray.h>

namespace {

using nav_msgs::OccupancyGrid;
using nav_msgs::OccupancyGridConstPtr;

int rank(std::int8_t v) { return v >= 50 ? 2 : v >= 0 ? 1 : 0; }

std::size_t known(const OccupancyGrid& g) {
  std::size_t n = 0;
  for (std::int8_t v : g.data) n += v >= 0;
  return n;
}

TEST(LaunchGrid, FusedGridHoldsEveryInputAndMarkersArrive) {
  ros::NodeHandle nh, pnh("~");
  std::string fused_topic, markers_topic;
  std::vector<std::string> inputs;
  ASSERT_TRUE(pnh.getParam("fused", fused_topic));
  ASSERT_TRUE(pnh.getParam("inputs", inputs));
  pnh.param<std::string>("markers", markers_topic, "");
  const int grids = pnh.param("grids", 4);
  const double timeout = pnh.param("timeout", 120.0);

  std::mutex mutex;
  std::map<ros::Time, OccupancyGridConstPtr> fused;
  std::vector<std::map<ros::Time, OccupancyGridConstPtr>> in(inputs.size());
  std::size_t marker_arrays = 0, boxes = 0;
  bool delete_all_first = true;
  std::vector<ros::Subscriber> subs;
  subs.push_back(nh.subscribe<OccupancyGrid>(fused_topic, 5, [&](const OccupancyGridConstPtr& m) {
    std::lock_guard<std::mutex> l(mutex);
    fused[m->header.stamp] = m;
  }));
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    subs.push_back(nh.subscribe<OccupancyGrid>(inputs[k], 5, [&, k](const OccupancyGridConstPtr& m) {
      std::lock_guard<std::mutex> l(mutex);
      in[k][m->header.stamp] = m;
      if (in[k].size() > 20) in[k].erase(in[k].begin());
    }));
  }
  if (!markers_topic.empty()) {
    subs.push_back(nh.subscribe<visualization_msgs::MarkerArray>(
        markers_topic, 5, [&](const visualization_msgs::MarkerArrayConstPtr& m) {
          std::lock_guard<std::mutex> l(mutex);
          ++marker_arrays;
          delete_all_first &= !m->markers.empty() && m->markers[0].action == visualization_msgs::Marker::DELETEALL;
          for (const auto& mk : m->markers) boxes += mk.type == visualization_msgs::Marker::CUBE;
        }));
  }

  ros::AsyncSpinner spinner(2);
  spinner.start();
  std::size_t checked = 0, more_than_each = 0;
  std::map<ros::Time, bool> done;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
  // Until enough fused grids were matched and one of them held more than either input alone
  // (the first ones may hold one input only: the other detector's first cloud is still on its
  // way on a slow machine).
  while (ros::ok() && ros::WallTime::now() < end &&
         (checked < static_cast<std::size_t>(grids) || more_than_each == 0)) {
    ros::WallDuration(0.05).sleep();  // the poll's interval: the matched grids, not the sleep, end the loop
    std::lock_guard<std::mutex> l(mutex);
    for (const auto& [stamp, f] : fused) {
      if (done.count(stamp)) continue;
      // The fused grid published for an input's cloud holds that input, cell by cell.
      for (std::size_t k = 0; k < inputs.size(); ++k) {
        auto it = in[k].find(stamp);
        if (it == in[k].end()) continue;
        const OccupancyGrid& g = *it->second;
        SCOPED_TRACE(inputs[k]);
        EXPECT_EQ(f->header.frame_id, g.header.frame_id);
        ASSERT_EQ(f->data.size(), g.data.size());
        std::size_t lower = 0;
        for (std::size_t i = 0; i < g.data.size(); ++i) lower += rank(f->data[i]) < rank(g.data[i]);
        EXPECT_EQ(lower, 0U) << "the fused grid lost cells of its input";
        std::size_t best_input = 0;
        for (std::size_t j = 0; j < inputs.size(); ++j) {
          if (!in[j].empty()) best_input = std::max(best_input, known(*in[j].rbegin()->second));
        }
        more_than_each += known(*f) > best_input;
        std::printf("fused grid %.3f: %u x %u in %s, %zu known cells; %s: %zu known\n", stamp.toSec(), f->info.width,
                    f->info.height, f->header.frame_id.c_str(), known(*f), inputs[k].c_str(), known(g));
        done[stamp] = true;
        ++checked;
        break;
      }
    }
  }
  std::string received;
  {
    std::lock_guard<std::mutex> l(mutex);
    received = std::to_string(fused.size()) + " fused grids received";
    for (std::size_t k = 0; k < inputs.size(); ++k) {
      received += ", " + std::to_string(in[k].size()) + " (latest 20 at most) on " + inputs[k];
    }
  }
  EXPECT_GE(checked, static_cast<std::size_t>(grids))
      << "too few fused grids matched to an input in " << timeout << " s: " << received;
  EXPECT_GE(more_than_each, 1U) << "the fused grid never knew more than each input alone: " << received;
  if (!markers_topic.empty()) {
    std::lock_guard<std::mutex> l(mutex);
    EXPECT_GE(marker_arrays, 1U) << "no " << markers_topic;
    EXPECT_TRUE(delete_all_first) << "a marker array does not start with DELETEALL";
    EXPECT_GE(boxes, 1U);
    std::printf("%s: %zu arrays, %zu boxes\n", markers_topic.c_str(), marker_arrays, boxes);
  }
  spinner.stop();
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_ros_grid");
  return RUN_ALL_TESTS();
}
