// The package as a ROS user meets it before running anything: catkin_lint finds nothing at
// -W2, `roslaunch --ros-args` lists every argument of every launch file with a default
// (none "Required") and a doc string (none "undocumented"), rviz configs use relative topics.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

const std::string kSource = HFSD_SOURCE_DIR;

struct CommandResult {
  int status = -1;
  std::string output;  // stdout and stderr
};

CommandResult run(const std::string& command) {
  CommandResult r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::vector<std::string> linesWith(const std::string& text, const std::string& what) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.find(what) != std::string::npos) out.push_back(line);
  return out;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += "\n  " + l;
  return s;
}

// launch/offroad.launch's overrides win over the parameter file hfsd.launch loads first: the
// parameters the nodelet would read (roslaunch --dump-params needs no master).
TEST(Package, OffroadLaunchSetsItsOverrides) {
  const CommandResult r = run("roslaunch --dump-params '" + kSource + "/launch/offroad.launch'");
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* line : {"/hfsd/grid_terrain: free", "/hfsd/height_tolerance: 0.15", "/hfsd/grid_drop_height: 0.3",
                           "/hfsd/sensor: os1-64"}) {
    EXPECT_EQ(linesWith(r.output, line).size(), 1u) << line << " in\n" << r.output;
  }
}

}  // namespace

// rviz configs name topics relative to rviz's namespace, so an rviz started in a sensor's
// namespace (or in dual_ouster's root, with front/ and rear/ prefixes) shows that sensor.
TEST(Package, RvizConfigsUseRelativeTopics) {
  std::size_t configs = 0, topics = 0;
  for (const auto& e : std::filesystem::directory_iterator(kSource + "/rviz")) {
    if (e.path().extension() != ".rviz") continue;
    ++configs;
    std::ifstream in(e.path());
    for (std::string line; std::getline(in, line);) {
      const std::size_t k = line.find("Topic: ");
      if (k == std::string::npos) continue;
      ++topics;
      const std::string topic = line.substr(k + 7);
      EXPECT_NE(topic.rfind('/', 0), 0U) << e.path().filename() << ": absolute topic " << topic;
    }
  }
  EXPECT_GE(configs, 3U);
  EXPECT_GE(topics, 10U);
}

TEST(Package, CatkinLintFindsNothingAtW2) {
  // scripts/install_deps.sh installs catkin-lint: a missing tool is a failure, not a skip.
  ASSERT_EQ(run("command -v catkin_lint").status, 0) << "catkin_lint not found: apt-get install catkin-lint";
  // package_path_name compares the name of the directory the source was cloned into.
  const CommandResult r = run("catkin_lint -W2 --ignore package_path_name '" + kSource + "'");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("checked 1 packages and found 0 problems"), std::string::npos) << r.output;
  for (const char* kind : {": error:", ": warning:", ": notice:"})
    EXPECT_TRUE(linesWith(r.output, kind).empty()) << joined(linesWith(r.output, kind));
}

TEST(Package, EveryLaunchArgHasADefaultAndADoc) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(kSource + "/launch"))
    if (e.path().extension() == ".launch") files.push_back(e.path());
  ASSERT_GE(files.size(), 3u) << "launch files not found in " << kSource << "/launch";
  for (const auto& f : files) {
    SCOPED_TRACE(f.filename().string());
    const CommandResult r = run("roslaunch --ros-args '" + f.string() + "'");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_EQ(r.output.find("Required Arguments"), std::string::npos) << r.output;
    EXPECT_TRUE(linesWith(r.output, "undocumented").empty()) << joined(linesWith(r.output, "undocumented"));
    // Each argument is listed as `  name (default "value"): doc`.
    EXPECT_GE(linesWith(r.output, "(default \"").size(), 3u) << r.output;
  }
}
