// What a user types first: `rostopic echo -n1 <output>` prints one message of every output of
// the nodelet and of /diagnostics (echo.test: demo.launch's replay of a simulated scene into
// hfsd/FreeSpaceNodelet in its own manager). The real rostopic runs as a child process: it
// needs the Python message packages (nav_msgs, pcl_msgs, visualization_msgs,
// diagnostic_msgs: scripts/install_deps.sh), and its subscription is what makes the lazy
// nodelet subscribe to the clouds and build that output, so each echo gets a message only if
// the output is built. The timeout only ends a hung echo.
#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <ros/ros.h>

#include "../child_process.hpp"
#include "ros/nodelet_outputs.hpp"

namespace {

using hfsd_test::Outcome;

struct Expected {
  std::string topic;
  std::vector<std::string> text;  // in the echoed message
  bool arrays;                    // print arrays (off: --noarr, big clouds and images)
};

const std::vector<std::string> kCloud = {"header:", "frame_id: ", "height: ", "width: ", "point_step: ", "is_dense: "};
const std::vector<std::string> kImage = {"header:", "frame_id: ", "height: ", "width: ", "encoding: ", "step: "};
const std::vector<std::string> kIndices = {"header:", "frame_id: ", "indices: "};

// Every output of the nodelet (src/ros/nodelet_outputs.hpp), its message's fields.
const std::vector<Expected> kOutputs = {
    {"ground", kCloud, false},
    {"obstacles", kCloud, false},
    {"drivable", kCloud, false},
    {"labels", kImage, false},
    {"labels_color", kImage, false},
    {"normals", kImage, false},
    {"free_space_grid", {"header:", "frame_id: ", "info:", "resolution: ", "origin:"}, false},
    {"obstacle_clusters", {"markers:", "header:", "frame_id: ", "ns: ", "pose:", "scale:"}, true},
    {"obstacle_clusters_cloud", kCloud, false},
    {"labelled", kCloud, false},
    {"drop_edges", kCloud, false},
    {"ground_indices", kIndices, false},
    {"obstacle_indices", kIndices, false},
};

std::string prefix() {
  std::string ns = ros::NodeHandle("~").param<std::string>("namespace", "/");
  if (ns.empty() || ns.back() != '/') ns += '/';
  return ns;
}

Outcome echo(const std::string& topic, bool arrays) {
  return hfsd_test::runCommand("rostopic echo -n1 " + std::string(arrays ? "" : "--noarr ") + topic, 180);
}

TEST(Echo, TheTableHasEveryOutputOfTheNodelet) {
  std::vector<std::string> outputs, table;
  hfsd::forEachOutput([&](std::size_t, const char* topic, auto, auto) { outputs.emplace_back(topic); });
  for (const Expected& e : kOutputs) table.push_back(e.topic);
  EXPECT_EQ(table, outputs);
  EXPECT_EQ(outputs.size(), hfsd::OutputPublishers::kCount);
}

TEST(Echo, EveryOutputPrintsOneMessage) {
  const std::string ns = prefix();
  for (const Expected& e : kOutputs) {
    const std::string topic = ns + e.topic;
    SCOPED_TRACE("rostopic echo -n1 " + topic);
    const Outcome r = echo(topic, e.arrays);
    ASSERT_NE(r.code, 124) << "no message on " << topic << " (ended by the timeout)\n" << r.out << r.err;
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    for (const std::string& text : e.text)
      EXPECT_NE(r.out.find(text), std::string::npos) << text << " in:\n" << r.out.substr(0, 4000);
    EXPECT_NE(r.out.find("\n---\n"), std::string::npos) << r.out.substr(0, 4000);  // the end of one message
  }
}

TEST(Echo, DiagnosticsPrintTheNodeletsStatus) {
  const std::string node = ros::NodeHandle("~").param<std::string>("nodelet", "hfsd");
  const Outcome r = echo("/diagnostics", true);
  ASSERT_NE(r.code, 124) << "no message on /diagnostics (ended by the timeout)\n" << r.out << r.err;
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  for (const char* text : {"header:", "status:", "level: ", "message: ", "hardware_id: ", "values:", "key: "})
    EXPECT_NE(r.out.find(text), std::string::npos) << text << " in:\n" << r.out;
  EXPECT_NE(r.out.find("name: \"" + node), std::string::npos) << r.out;
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_ros_echo");
  return RUN_ALL_TESTS();
}
