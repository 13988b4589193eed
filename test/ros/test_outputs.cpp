// Checks, from a separate process (serialized transport), what launch files produce: for
// each namespace in ~namespaces it pairs <ns>/points with <ns>/ground and <ns>/obstacles by
// stamp and checks fields, frames, stamps and counts (ground + obstacles = valid returns of
// the input). With ~require_file set and missing, the test is skipped with the reason.
//
// Private parameters: namespaces (list), frames (list, expected frame_id per namespace),
// clouds (matched clouds needed per namespace, 3), organized (bool: outputs keep H x W),
// require_file (path), timeout (s, 120: only ends a hung test), min_ground_fraction (of valid points, 0.02),
// max_dropped_fraction (of valid points the detector may declare invalid as reflections far
// below the ground, method local; 0: ground + obstacles must hold every valid point).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>

#include "hfsd/range_image.hpp"
#include "ros/cloud_conversion.hpp"

using sensor_msgs::PointCloud2;
using sensor_msgs::PointCloud2ConstPtr;

namespace {

struct Stream {
  std::string ns, frame;
  std::map<ros::Time, PointCloud2ConstPtr> input, ground, obstacles;
  std::set<ros::Time> checked;
  std::vector<ros::Subscriber> subs;
};

std::size_t validReturns(const PointCloud2& cloud) {
  const hfsd::CloudView v = hfsd::ros_conversion::viewOf(cloud);
  std::size_t n = 0;
  for (std::uint32_t r = 0; r < v.height; ++r) {
    for (std::uint32_t c = 0; c < v.width; ++c) {
      const std::uint8_t* p = v.point(r, c);
      float range;
      n += hfsd::isValidReturn(hfsd::readField(p, v.x), hfsd::readField(p, v.y), hfsd::readField(p, v.z), 0.0F, 300.0F,
                               range);
    }
  }
  return n;
}

/// Histogram of a uint32 `gt_label` field (the simulator's ground truth: byte-for-byte
/// passthrough check); empty without one.
std::map<std::uint32_t, std::size_t> labelHistogram(const PointCloud2& cloud, bool valid_only) {
  std::map<std::uint32_t, std::size_t> h;
  int off = -1;
  for (const auto& f : cloud.fields) {
    if (f.name == "gt_label") off = static_cast<int>(f.offset);
  }
  if (off < 0) return h;
  const hfsd::CloudView v = hfsd::ros_conversion::viewOf(cloud);
  for (std::uint32_t r = 0; r < v.height; ++r) {
    for (std::uint32_t c = 0; c < v.width; ++c) {
      const std::uint8_t* p = v.point(r, c);
      float range;
      const float x = hfsd::readField(p, v.x), y = hfsd::readField(p, v.y), z = hfsd::readField(p, v.z);
      if (valid_only && !hfsd::isValidReturn(x, y, z, 0.0F, 300.0F, range)) continue;
      if (!valid_only && std::isnan(x)) continue;  // organized output: non-member
      std::uint32_t l;
      std::memcpy(&l, p + off, 4);
      ++h[l];
    }
  }
  return h;
}

TEST(LaunchOutputs, GroundAndObstaclesMatchTheirInput) {
  ros::NodeHandle nh, pnh("~");
  std::string require_file;
  pnh.param<std::string>("require_file", require_file, "");
  if (!require_file.empty() && !std::filesystem::exists(require_file)) {
    std::printf("SKIPPED: %s not found (the shared data set is not next to this clone)\n", require_file.c_str());
    GTEST_SKIP() << require_file << " not found (the shared data set is not next to this clone)";
  }
  std::vector<std::string> namespaces, frames;
  ASSERT_TRUE(pnh.getParam("namespaces", namespaces));
  ASSERT_TRUE(pnh.getParam("frames", frames));
  ASSERT_EQ(namespaces.size(), frames.size());
  const int clouds = pnh.param("clouds", 3);
  const bool organized = pnh.param("organized", false);
  const double timeout = pnh.param("timeout", 120.0);
  const double min_ground_fraction = pnh.param("min_ground_fraction", 0.02);
  const double max_dropped_fraction = pnh.param("max_dropped_fraction", 0.0);

  std::mutex mutex;
  std::vector<Stream> streams(namespaces.size());
  for (std::size_t k = 0; k < namespaces.size(); ++k) {
    Stream& s = streams[k];
    s.ns = namespaces[k];
    s.frame = frames[k];
    const auto sub = [&](const std::string& topic, std::map<ros::Time, PointCloud2ConstPtr>& into) {
      s.subs.push_back(nh.subscribe<PointCloud2>(s.ns + "/" + topic, 5, [&mutex, &into](const PointCloud2ConstPtr& m) {
        std::lock_guard<std::mutex> l(mutex);
        into[m->header.stamp] = m;
        if (into.size() > 30) into.erase(into.begin());
      }));
    };
    sub("points", s.input);
    sub("ground", s.ground);
    sub("obstacles", s.obstacles);
  }

  ros::AsyncSpinner spinner(2);
  spinner.start();
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
  bool done = false;
  while (ros::ok() && !done && ros::WallTime::now() < end) {
    ros::WallDuration(0.05).sleep();  // the poll's interval: the checked outputs, not the sleep, end the loop
    std::lock_guard<std::mutex> l(mutex);
    done = true;
    for (Stream& s : streams) {
      for (const auto& [stamp, g] : s.ground) {
        if (s.checked.count(stamp)) continue;
        auto in = s.input.find(stamp);
        auto ob = s.obstacles.find(stamp);
        if (in == s.input.end() || ob == s.obstacles.end()) continue;
        SCOPED_TRACE(s.ns);
        const PointCloud2& input = *in->second;
        for (const PointCloud2* out : {g.get(), ob->second.get()}) {
          EXPECT_EQ(out->header.frame_id, s.frame);
          EXPECT_EQ(out->header.stamp, input.header.stamp);
          EXPECT_EQ(out->point_step, input.point_step);
          ASSERT_EQ(out->fields.size(), input.fields.size());
          for (std::size_t f = 0; f < input.fields.size(); ++f) {
            EXPECT_EQ(out->fields[f].name, input.fields[f].name);
            EXPECT_EQ(out->fields[f].offset, input.fields[f].offset);
            EXPECT_EQ(out->fields[f].datatype, input.fields[f].datatype);
          }
          if (organized) {
            EXPECT_EQ(out->height, input.height);
            EXPECT_EQ(out->width, input.width);
          } else {
            EXPECT_EQ(out->height, 1U);
          }
        }
        const std::size_t valid = validReturns(input);
        std::size_t members = 0;
        for (const PointCloud2* out : {g.get(), ob->second.get()}) members += validReturns(*out);
        EXPECT_LE(members, valid) << "ground + obstacles hold more points than the input's valid ones";
        EXPECT_LE(static_cast<double>(valid - std::min(members, valid)),
                  max_dropped_fraction * static_cast<double>(valid))
            << "ground + obstacles (" << members << ") miss more valid input points (" << valid
            << ") than the reflections allowed";
        EXPECT_GE(static_cast<double>(validReturns(*g)), min_ground_fraction * static_cast<double>(valid));
        // Ground-truth field (simulated clouds): every valid input point's bytes arrive in one output.
        auto h_in = labelHistogram(input, true), h_g = labelHistogram(*g, false),
             h_o = labelHistogram(*ob->second, false);
        for (const auto& [lab, n] : h_o) h_g[lab] += n;
        EXPECT_EQ(h_in, h_g);
        std::printf("%s: cloud %.3f, %u x %u, %zu valid: ground %zu, obstacles %zu, frame %s\n", s.ns.c_str(),
                    stamp.toSec(), input.width, input.height, valid, validReturns(*g), validReturns(*ob->second),
                    g->header.frame_id.c_str());
        s.checked.insert(stamp);
      }
      if (s.checked.size() < static_cast<std::size_t>(clouds)) done = false;
    }
  }
  for (const Stream& s : streams) {
    EXPECT_GE(s.checked.size(), static_cast<std::size_t>(clouds)) << s.ns << ": too few matched clouds";
  }
  spinner.stop();
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_ros_outputs");
  return RUN_ALL_TESTS();
}
