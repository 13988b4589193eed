// hfsd_replay and hfsd_demo_monitor say why they stopped: --help prints the usage and exits 0,
// an unknown argument prints the usage and exits 2, a failure prints one line on stderr naming
// it and exits 1; demo.launch ends with that line when the replay dies, and by itself, without
// a died-process banner, after a normal run. The executables run as
// child processes against the master rostest started (executables.test).
#include <sys/wait.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../bad_files.hpp"
#include "../child_process.hpp"

namespace {

using hfsd_test::Outcome;

/// Runs `command` through the shell under `timeout` (only ends a hung process).
Outcome run(const std::string& command, int timeout_s = 120) { return hfsd_test::runCommand(command, timeout_s); }

/// The stderr lines of `err` that start with `prefix` (what the executable wrote itself; a
/// sanitizer build may add its own report after them).
std::vector<std::string> linesOf(const std::string& err, const std::string& prefix) {
  std::vector<std::string> lines;
  std::stringstream in(err);
  for (std::string l; std::getline(in, l);) {
    if (l.rfind(prefix, 0) == 0) lines.push_back(l);
  }
  return lines;
}

const std::string kReplay = HFSD_REPLAY;
const std::string kMonitor = HFSD_DEMO_MONITOR;

TEST(Executables, HelpPrintsTheUsageAndExits0) {
  for (const std::string& exe : {kReplay, kMonitor}) {
    const std::string name = exe.substr(exe.rfind('/') + 1);
    for (const char* flag : {"--help", "-h"}) {
      SCOPED_TRACE(name + " " + flag);
      const Outcome r = run(exe + " " + flag);
      EXPECT_EQ(r.code, 0);
      EXPECT_EQ(r.out.rfind("usage: " + name, 0), 0U) << r.out;
      EXPECT_NE(r.out.find("Exit: 0 done, 1 a failure"), std::string::npos) << r.out;
      EXPECT_EQ(r.err, "");
    }
  }
  // The simulated frames' spacing is the one hfsd_sim and hfsd_eval --sim use (1 m).
  EXPECT_NE(run(kReplay + " --help").out.find(" _sim_step:=1 "), std::string::npos);
}

// The nodelet's own process, the label image view and the manager check answer the same way
// (no master needed for --help: hfsd_node starts nothing).
TEST(Executables, EveryRosExecutableAnswersHelpAndNamesAnUnknownOption) {
  for (const std::string& exe :
       {std::string(HFSD_NODE), std::string(HFSD_LABEL_VIEW), std::string(HFSD_MANAGER_CHECK), kReplay, kMonitor}) {
    const std::string name = exe.substr(exe.rfind('/') + 1);
    SCOPED_TRACE(name);
    const Outcome h = run(exe + " --help");
    EXPECT_EQ(h.code, 0);
    EXPECT_EQ(h.out.rfind("usage: " + name, 0), 0U) << h.out;
    EXPECT_EQ(h.err, "");
    const Outcome u = run(exe + " --bogus");
    EXPECT_EQ(u.code, 2);
    EXPECT_EQ(u.err.rfind(name + ": unknown option '--bogus'\nusage: " + name, 0), 0U) << u.err;
    EXPECT_EQ(u.out, "");
  }
}

TEST(Executables, UnknownArgumentPrintsTheUsageAndExits2) {
  for (const std::string& exe : {kReplay, kMonitor}) {
    const std::string name = exe.substr(exe.rfind('/') + 1);
    for (const char* arg : {"--bogus", "mall"}) {
      SCOPED_TRACE(name + " " + arg);
      const Outcome r = run(exe + " " + arg);
      EXPECT_EQ(r.code, 2);
      const std::string what = arg[0] == '-' ? "option" : "argument";
      EXPECT_EQ(r.err.rfind(name + ": unknown " + what + " '" + arg + "'\nusage: " + name, 0), 0U) << r.err;
      EXPECT_EQ(r.out, "");
    }
  }
}

// Each run has its own node name: private parameters stay on the master.
TEST(Executables, ReplayFailuresAreNamedOnStderrExit1) {
  const struct {
    std::string args, line;
  } cases[] = {
      {"_scene:=mall __name:=replay_mall",
       "hfsd_replay: unknown scene 'mall' (known: flat, hall, yard, dock, hall_pit, trail)"},
      {"_sim_sensor:=os9 __name:=replay_os9",
       "hfsd_replay: unknown sensor 'os9' (known: hdl64, os0-128, os1-128, os0-64, vlp16, pandar64, pandar40p, vlp32c, "
       "hdl32, os1-32-g, kitti)"},
      {"_path:=/nonexistent/hfsd_clouds __name:=replay_missing",
       "hfsd_replay: no .bin or .pcd file at '/nonexistent/hfsd_clouds'"},
      {"_sim_layout:=xyz99 __name:=replay_layout", "hfsd_replay: unknown sim_layout 'xyz99'"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args);
    const Outcome r = run(kReplay + " " + c.args);
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err.rfind(c.line + "\n", 0), 0U) << r.err;
    EXPECT_EQ(linesOf(r.err, "hfsd_replay:"), std::vector<std::string>{c.line}) << r.err;
  }
}

// Every kind of bad file (../bad_files.hpp) as _path: refused at start-up, before waiting for
// a subscriber, with one line naming the file and the problem, exit 1 (a hang ends in
// `timeout` and fails). A directory is a folder of clouds to the replay: one without any.
TEST(Executables, ReplayRefusesBadFilesAtStartUpExit1) {
  const std::string dir = hfsd_test::freshDir("replay_bad");
  std::vector<hfsd_test::BadFile> files = hfsd_test::badPcdFiles(dir + "/pcd");
  for (const hfsd_test::BadFile& f : hfsd_test::badKittiScans(dir + "/kitti")) files.push_back(f);
  int n = 0;
  for (const hfsd_test::BadFile& f : files) {
    SCOPED_TRACE(f.kind + ": " + f.path);
    const Outcome r = run(kReplay + " _path:=" + f.path + " __name:=replay_bad_" + std::to_string(++n), 30);
    ASSERT_NE(r.code, 124) << "hung";
    EXPECT_EQ(r.code, 1) << r.err;
    const std::vector<std::string> lines = linesOf(r.err, "hfsd_replay:");
    ASSERT_EQ(lines.size(), 1U) << r.err;
    const bool folder = f.problem == "is a directory" || f.problem == "no such file";
    EXPECT_NE(lines[0].find(folder ? "no .bin or .pcd file at '" + f.path + "'" : "'" + f.path + "': "),
              std::string::npos)
        << lines[0];
    if (!folder) EXPECT_NE(lines[0].find(f.problem), std::string::npos) << lines[0];
  }
}

// A file the replay may not open (run unprivileged when the test is root, who may open any).
TEST(Executables, ReplayRefusesAFileItMayNotOpenExit1) {
  const std::string dir = hfsd_test::freshDir("replay_locked");
  const std::string locked = hfsd_test::unreadableFile(dir, "locked.pcd");
  const std::string home = dir + "/ros_home";  // logs of the unprivileged user
  std::filesystem::create_directories(home);
  std::filesystem::permissions(home, std::filesystem::perms::all);
  const std::string command = hfsd_test::asUnprivileged("env ROS_HOME=" + home + " ROS_LOG_DIR=" + home + " " +
                                                        kReplay + " _path:=" + locked + " __name:=replay_locked");
  if (command.empty()) GTEST_SKIP() << "running as root without setpriv: cannot drop the privilege to open any file";
  const Outcome r = run(command, 30);
  ASSERT_NE(r.code, 124) << "hung";
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(linesOf(r.err, "hfsd_replay:"),
            std::vector<std::string>{"hfsd_replay: PCD '" + locked + "': cannot open: Permission denied"})
      << r.err;
}

// A bad file among good ones is skipped (logged), the good one published.
TEST(Executables, ReplaySkipsABadFileInAFolder) {
  const std::string dir = hfsd_test::freshDir("replay_mixed");
  hfsd_test::writeBytes(dir + "/a_empty.pcd", {});
  std::filesystem::copy_file(std::string(HFSD_SOURCE_DIR) + "/test/fuzz/corpus/pcd/organized_4x64_binary",
                             dir + "/b_good.pcd");
  const Outcome r =
      run(kReplay + " _path:=" + dir + " _wait_for_subscriber:=false _max_clouds:=1 __name:=replay_mixed", 60);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(linesOf(r.err, "hfsd_replay:"), std::vector<std::string>{}) << r.err;
  EXPECT_NE((r.out + r.err).find("2 file(s) from " + dir), std::string::npos) << r.out << r.err;
}

TEST(Executables, MonitorWithoutCloudsNamesTheTimeoutExit1) {
  const Outcome r = run(kMonitor + " _timeout:=0.5 _out_dir:=" + ::testing::TempDir() + " __name:=monitor_timeout");
  EXPECT_EQ(r.code, 1);
  const std::string line = "hfsd_demo_monitor: no ground/obstacles cloud within the timeout (0.5 s)";
  EXPECT_EQ(r.err.rfind(line + "\n", 0), 0U) << r.err;
  EXPECT_EQ(linesOf(r.err, "hfsd_demo_monitor:"), std::vector<std::string>{line}) << r.err;
}

// demo.launch with a scene that does not exist: the replay (required) dies and the launch ends
// with its line, instead of the monitor waiting for clouds that never come. (bond:=false: see
// test/ros/manager.test.)
TEST(Executables, DemoLaunchStopsWhenTheReplayDies) {
  const Outcome r =
      run("roslaunch hfsd demo.launch bond:=false scene:=mall clouds:=3 out_dir:=" + ::testing::TempDir(), 300);
  const std::string all = r.out + r.err;
  ASSERT_NE(r.code, 124) << "demo.launch did not stop after the replay died:\n" << all;
  EXPECT_NE(all.find("hfsd_replay: unknown scene 'mall' (known: flat, hall, yard, dock, hall_pit, trail)"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("REQUIRED process [replay"), std::string::npos) << all;
}

// demo.launch's normal end: the monitor prints its summary after its clouds and ends the
// launch itself (end_launch), so no process "has died" and no REQUIRED banner follows; the
// launch exits 0 by itself.
TEST(Executables, DemoLaunchEndsCleanlyAfterItsClouds) {
  const Outcome r =
      run("env ROSCONSOLE_STDOUT_LINE_BUFFERED=1 roslaunch hfsd demo.launch bond:=false clouds:=2 log_clouds:=false "
          "out_dir:=" +
              ::testing::TempDir(),
          300);
  const std::string all = r.out + r.err;
  ASSERT_NE(r.code, 124) << "demo.launch did not end after the monitor's clouds:\n" << all;
  EXPECT_EQ(r.code, 0) << all;
  const std::size_t summary = r.out.find("monitor hall: done, 2 clouds, ground ");
  ASSERT_NE(summary, std::string::npos) << all;
  EXPECT_NE(r.out.find("monitor hall #2: "), std::string::npos) << all;
  EXPECT_LT(r.out.find("monitor hall #2: "), summary) << all;
  EXPECT_EQ(all.find("REQUIRED process"), std::string::npos) << all;
  EXPECT_EQ(all.find("has died"), std::string::npos) << all;
  EXPECT_EQ(all.find("hfsd_demo_monitor:"), std::string::npos) << all;  // no failure, no end_launch warning
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
