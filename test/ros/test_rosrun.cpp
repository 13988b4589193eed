// Every executable of the package runs through the real `rosrun hfsd <exe>` after the README's
// steps (scripts/build.sh, `source devel/setup.bash`; scripts/test.sh runs the tests in that
// environment): `--help` exits 0 with the usage on stdout, and the file rosrun runs is the one
// this build made (rosrun skips everything below the package's build/, so an executable put
// there, or a stale copy elsewhere, fails). rosrun is Debian's /usr/bin/rosrun (package
// rosbash), found on PATH as a user's shell finds it. No master is needed: --help starts none.
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../child_process.hpp"

namespace {

using hfsd_test::Outcome;

struct Executable {
  std::string name, file;  // the name rosrun is given; the file the build made
  std::string usage;       // the program name its usage line starts with
};

// Every executable the package builds into its devel space (cmake/*.cmake), by the name the
// README and docs/ros.md use.
const std::vector<Executable> kExecutables = {
    {"hfsd_node", HFSD_NODE, "hfsd_node"},
    {"hfsd_replay", HFSD_REPLAY, "hfsd_replay"},
    {"hfsd_sim", HFSD_SIM, "hfsd_sim"},
    {"hfsd_eval", HFSD_EVAL, "hfsd_eval"},
    {"hfsd_bench", HFSD_BENCH, "hfsd_bench"},
    // examples/segment_pcd, also built outside the package as `segment_pcd`: its usage names the
    // program as it was started
    {"hfsd_segment_pcd", HFSD_SEGMENT_PCD, "hfsd_segment_pcd"},
    {"hfsd_label_view", HFSD_LABEL_VIEW, "hfsd_label_view"},
    {"hfsd_manager_check", HFSD_MANAGER_CHECK, "hfsd_manager_check"},
    {"hfsd_demo_monitor", HFSD_DEMO_MONITOR, "hfsd_demo_monitor"},
};

bool sanitizeBuild() {
#ifdef HFSD_SANITIZE_BUILD
  return true;
#else
  return false;
#endif
}

TEST(Rosrun, IsOnPath) {
  const Outcome r = hfsd_test::runCommand("sh -c 'command -v rosrun'", 30);
  ASSERT_EQ(r.code, 0) << "rosrun is not on PATH (" << (std::getenv("PATH") ? std::getenv("PATH") : "") << "): "
                       << "Debian's package rosbash installs /usr/bin/rosrun (scripts/install_deps.sh)";
  EXPECT_NE(r.out.find("rosrun"), std::string::npos) << r.out;
}

TEST(Rosrun, EveryExecutableAnswersHelp) {
  if (sanitizeBuild()) {
    GTEST_SKIP() << "sanitize build: its devel space is below build/, which rosrun skips (the README's rosrun "
                    "is about scripts/build.sh's devel/)";
  }
  for (const Executable& e : kExecutables) {
    SCOPED_TRACE("rosrun hfsd " + e.name + " --help");
    const Outcome r = hfsd_test::runCommand("rosrun hfsd " + e.name + " --help", 60);
    EXPECT_EQ(r.code, 0) << "stdout:\n" << r.out << "stderr:\n" << r.err;
    EXPECT_EQ(r.out.rfind("usage: " + e.usage + " ", 0), 0U) << "stdout:\n" << r.out << "stderr:\n" << r.err;
  }
}

// rosrun --debug names the file it runs ("[rosrun] Running  <file> <args>"): this build's.
TEST(Rosrun, RunsTheFilesOfThisBuild) {
  if (sanitizeBuild()) {
    GTEST_SKIP() << "sanitize build: its devel space is below build/, which rosrun skips (the README's rosrun "
                    "is about scripts/build.sh's devel/)";
  }
  for (const Executable& e : kExecutables) {
    SCOPED_TRACE("rosrun --debug hfsd " + e.name + " --help");
    const Outcome r = hfsd_test::runCommand("rosrun --debug hfsd " + e.name + " --help", 60);
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("[rosrun] Running  " + e.file + " --help\n"), std::string::npos)
        << "rosrun did not run " << e.file << ":\n"
        << r.out << r.err;
  }
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
