// The command-line tools agree: the simulated frames' spacing has one default everywhere
// (hfsd::sim::kDefaultFrameStep: hfsd_sim --step, hfsd_eval --sim --step; hfsd_replay's
// ~sim_step is checked in test_executables), they name the sensor --sensor, and hfsd_eval's
// error for a bad --method lists every method it takes, and --list-params prints the detector's
// rows of the parameter table. The tools run as child processes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <sstream>
#include <string>

#include "child_process.hpp"
#include "hfsd/param_table.hpp"
#include "sim/defaults.hpp"

namespace {

struct Outcome {
  int code = -1;
  std::string out;  // stdout and stderr
};

Outcome run(const std::string& command) {
  Outcome r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string formatted(float v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

/// hfsd_sim's per-frame table rows without the timing column, and its RESULT line.
std::string simRows(const std::string& output) {
  std::istringstream in(output);
  std::string rows;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("RESULT", 0) == 0) {
      rows += line + "\n";
    } else if (!line.empty() && line[0] >= '0' && line[0] <= '9') {
      std::string row = line.substr(0, line.find_last_of(' '));  // the timing column off
      row.erase(row.find_last_not_of(' ') + 1);                  // and its padding (its width varies)
      rows += row + "\n";
    }
  }
  return rows;
}

const std::string kSim = HFSD_SIM_TOOL;
const std::string kEval = HFSD_EVAL;
const std::string kSegmentPcd = HFSD_SEGMENT_PCD;
const std::string kBench = HFSD_BENCH;

// Every tool: --help prints its usage on stdout and exits 0, nothing on stderr; an unknown
// option is named on stderr with exit 2 (usage), nothing on stdout.
TEST(ToolFlags, EveryToolAnswersHelpAndNamesAnUnknownOption) {
  const std::pair<std::string, std::string> tools[] = {
      {kSim, "hfsd_sim"}, {kEval, "hfsd_eval"}, {kBench, "hfsd_bench"}, {kSegmentPcd, "hfsd_segment_pcd"}};
  for (const auto& [exe, name] : tools) {
    SCOPED_TRACE(name);
    for (const char* flag : {"--help", "-h"}) {
      const hfsd_test::Outcome h = hfsd_test::runCommand(exe + " " + flag, 120);
      EXPECT_EQ(h.code, 0) << flag;
      EXPECT_EQ(h.out.rfind("usage: " + name, 0), 0U) << h.out;
      EXPECT_EQ(h.err, "") << flag;
    }
    const hfsd_test::Outcome u = hfsd_test::runCommand(exe + " --bogus", 120);
    EXPECT_EQ(u.code, 2);
    EXPECT_NE(u.err.find(name + ": "), std::string::npos) << u.err;
    EXPECT_NE(u.err.find("unknown option '--bogus'"), std::string::npos) << u.err;
  }
}

TEST(ToolFlags, OneDefaultFrameSpacing) {
  EXPECT_EQ(hfsd::sim::kDefaultFrameStep, 1.0F);
  const std::string step = formatted(hfsd::sim::kDefaultFrameStep);
  const Outcome sim_help = run(kSim + " --help");
  EXPECT_EQ(sim_help.code, 0);
  EXPECT_NE(sim_help.out.find("--step M            m the vehicle moves along x from one scan to the next (default " +
                              step + ")"),
            std::string::npos)
      << sim_help.out;
  const Outcome eval_help = run(kEval + " --help");
  EXPECT_EQ(eval_help.code, 0);
  EXPECT_NE(eval_help.out.find("M = " + step + " by default"), std::string::npos) << eval_help.out;
}

TEST(ToolFlags, SimFramesMoveByTheDefaultStep) {
  // Without --step the frames are those of --step <default>, and not those of another step.
  const std::string base = kSim + " --scene hall --sensor vlp16 --frames 3";
  const Outcome by_default = run(base);
  const Outcome explicit_default = run(base + " --step " + formatted(hfsd::sim::kDefaultFrameStep));
  const Outcome half = run(base + " --step 0.5");
  ASSERT_EQ(by_default.code, 0) << by_default.out;
  ASSERT_EQ(explicit_default.code, 0) << explicit_default.out;
  ASSERT_EQ(half.code, 0) << half.out;
  const std::string rows = simRows(by_default.out);
  ASSERT_NE(rows.find("RESULT"), std::string::npos) << by_default.out;
  EXPECT_EQ(rows, simRows(explicit_default.out));
  EXPECT_NE(rows, simRows(half.out));
  const Outcome bad = run(kSim + " --step nowhere");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("hfsd_sim: error: --step needs a number, got 'nowhere'"), std::string::npos) << bad.out;
}

// --sim with --mount-height: the sensor simulated that high, and tf says so; --sensor-height
// then sets what tf says (a wrong mount). --mount-height without --sim is refused.
TEST(ToolFlags, SimMountHeightAndTheHeightTheDetectorIsTold) {
  const Outcome raised = run(kEval + " --sim flat --mount-height 2.6");
  EXPECT_EQ(raised.code, 0) << raised.out;
  EXPECT_NE(raised.out.find("sensor_to_target translation (0, 0, 2.6)"), std::string::npos) << raised.out;
  const Outcome told = run(kEval + " --sim flat --mount-height 2.6 --sensor-height 1.73");
  EXPECT_EQ(told.code, 0) << told.out;
  EXPECT_NE(told.out.find("sensor_to_target translation (0, 0, 1.73)"), std::string::npos) << told.out;
  const Outcome by_default = run(kBench + " --sim flat --repeat 1 --warmup 0 --no-ransac --mount-height 2.6");
  EXPECT_EQ(by_default.code, 0) << by_default.out;
  const Outcome alone = run(kEval + " --pcd /nonexistent.pcd --mount-height 2.6");
  EXPECT_EQ(alone.code, 2) << alone.out;
  EXPECT_NE(alone.out.find("--mount-height goes with --sim"), std::string::npos) << alone.out;
  EXPECT_EQ(run(kEval + " --sim flat --mount-height 0").code, 2);
}

TEST(ToolFlags, EvalMethodErrorListsEveryMethod) {
  const Outcome r = run(kEval + " --sim flat --method nonsense");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("unknown --method 'nonsense' (known: local, paper, ransac)"), std::string::npos) << r.out;
}

TEST(ToolFlags, SegmentPcdTakesSensor) {
  const Outcome r = run(kSegmentPcd + " --help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("[--sensor NAME (kitti)]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--preset NAME: the old name of --sensor, deprecated"), std::string::npos) << r.out;
  // The value is checked like any sensor name (test_pcl runs both names on a scan).
  const Outcome bad = run(kSegmentPcd + " /nonexistent.pcd --sensor os9");
  EXPECT_NE(bad.code, 0) << bad.out;
}

// --list-params (hfsd_eval, hfsd_segment_pcd; hfsd_bench shares hfsd_eval's) prints every
// detector row of the table with its default and range, from the table; segment_pcd's
// --param goes through the table too.
TEST(ToolFlags, ListParamsIsTheTable) {
  for (const std::string& tool : {kEval, kSegmentPcd}) {
    const Outcome r = run(tool + " --list-params");
    EXPECT_EQ(r.code, 0) << tool << ": " << r.out;
    int rows = 0;
    for (const hfsd::ParamSpec& p : hfsd::paramTable()) {
      if (std::string(p.group) != "detector") continue;
      ++rows;
      std::string line = "  " + std::string(p.name) + " = " + p.default_text;
      EXPECT_NE(r.out.find(line), std::string::npos) << tool << " lists no '" << line << "'";
      if (p.type == hfsd::ParamType::Double || p.type == hfsd::ParamType::Int) {
        EXPECT_NE(r.out.find(hfsd::paramRangeText(p)), std::string::npos) << tool << ": " << p.name << "'s range";
      }
    }
    EXPECT_GT(rows, 30);
    EXPECT_EQ(r.out.find("grid_size"), std::string::npos) << tool << ": --param takes detector rows only";
  }
  EXPECT_NE(run(kEval + " --list-params").out.find("ransac_iterations = 100"), std::string::npos);
  const Outcome bad = run(kSegmentPcd + " /nonexistent.pcd --param normal_z_min=1.5");
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_NE(bad.out.find("normal_z_min: 1.5 is outside [0, 1]"), std::string::npos) << bad.out;
}

}  // namespace
