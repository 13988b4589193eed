// The tools that read files (hfsd_eval, hfsd_bench, hfsd_segment_pcd) answer every kind of bad
// file (test/bad_files.hpp: empty, header only, truncated, wrong field count, junk in ascii,
// sizes of billions, bad binary_compressed data, random bytes, a directory, a FIFO, a missing
// file, one that may not be opened) with exit 1 and one line on stderr naming the file and the
// problem, nothing on stdout. The tools run as child processes under `timeout` (a hang guard
// only: a tool that hangs fails the test instead of blocking it).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "bad_files.hpp"
#include "child_process.hpp"

namespace {

using hfsd_test::BadFile;

using hfsd_test::Outcome;

Outcome run(const std::string& command) { return hfsd_test::runCommand(command, 30); }

const std::string kEval = HFSD_EVAL;
const std::string kBench = HFSD_BENCH;
const std::string kSegmentPcd = HFSD_SEGMENT_PCD;

// `command` (reading f) exits 1 with exactly one stderr line: `prefix` + "'" + path + "': ...".
void expectOneLineRefusal(const std::string& command, const std::string& prefix, const BadFile& f) {
  SCOPED_TRACE(f.kind + ": " + command);
  const Outcome r = run(command);
  EXPECT_NE(r.code, 124) << "hung (ended by timeout after 30 s)";
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.out, "");
  const std::string start = prefix + "'" + f.path + "': ";
  EXPECT_EQ(r.err.rfind(start, 0), 0U) << r.err;
  EXPECT_NE(r.err.find(f.problem), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
}

TEST(ToolFiles, BadPcdFilesAreOneLineExit1) {
  const std::string dir = hfsd_test::freshDir("tools_pcd");
  const std::vector<BadFile> files = hfsd_test::badPcdFiles(dir);
  ASSERT_GE(files.size(), 20U);
  for (const BadFile& f : files) {
    expectOneLineRefusal(kEval + " --pcd " + f.path, "hfsd_eval: error: PCD ", f);
    expectOneLineRefusal(kBench + " --pcd " + f.path, "hfsd_bench: error: PCD ", f);
    expectOneLineRefusal(kSegmentPcd + " " + f.path, "hfsd_segment_pcd: ", f);
  }
}

TEST(ToolFiles, BadKittiScansAreOneLineExit1) {
  const std::string dir = hfsd_test::freshDir("tools_kitti");
  int n = 0;
  for (const BadFile& f : hfsd_test::badKittiScans(dir)) {
    expectOneLineRefusal(kBench + " --kitti " + f.path, "hfsd_bench: error: KITTI scan ", f);
    // hfsd_eval reads scans from a SemanticKITTI tree: the bad file as its frame 0.
    const std::string root = dir + "/root_" + std::to_string(++n);
    hfsd_test::writeKittiFrame(root, 400);
    const std::string bin = root + "/sequences/00/velodyne/000000.bin";
    std::filesystem::remove(bin);
    if (std::filesystem::exists(std::filesystem::symlink_status(f.path))) std::filesystem::rename(f.path, bin);
    expectOneLineRefusal(kEval + " --root " + root + " --sequence 00 --first 0 --last 0",
                         "hfsd_eval: error: KITTI scan ", BadFile{f.kind, bin, f.problem});
  }
}

TEST(ToolFiles, BadKittiLabelsAreOneLineExit1) {
  const std::string root = hfsd_test::freshDir("tools_labels");
  const std::string label = root + "/sequences/00/labels/000000.label";
  const struct {
    std::size_t bytes;
    std::string problem;
  } cases[] = {{396, "holds 99 labels but the scan has 100 points"}, {401, "size 401 bytes is not a multiple of 4"}};
  for (const auto& c : cases) {
    hfsd_test::writeKittiFrame(root, c.bytes);
    expectOneLineRefusal(kEval + " --root " + root + " --sequence 00 --first 0 --last 0",
                         "hfsd_eval: error: label file ",
                         BadFile{std::to_string(c.bytes) + " bytes of labels", label, c.problem});
  }
  hfsd_test::writeKittiFrame(root, 400);  // the frame itself is fine
  const Outcome good = run(kEval + " --root " + root + " --sequence 00 --first 0 --last 0");
  EXPECT_EQ(good.code, 0) << good.err;
}

TEST(ToolFiles, AFileThatMayNotBeOpenedIsOneLineExit1) {
  const std::string dir = hfsd_test::freshDir("tools_perm");
  const std::string pcd = hfsd_test::unreadableFile(dir, "locked.pcd");
  const std::string bin = hfsd_test::unreadableFile(dir, "locked.bin");
  if (hfsd_test::asUnprivileged("true").empty())
    GTEST_SKIP() << "running as root without setpriv: cannot drop the privilege to open any file";
  const std::string problem = "cannot open: Permission denied";
  expectOneLineRefusal(hfsd_test::asUnprivileged(kEval + " --pcd " + pcd), "hfsd_eval: error: PCD ",
                       {"no permission", pcd, problem});
  expectOneLineRefusal(hfsd_test::asUnprivileged(kBench + " --pcd " + pcd), "hfsd_bench: error: PCD ",
                       {"no permission", pcd, problem});
  expectOneLineRefusal(hfsd_test::asUnprivileged(kSegmentPcd + " " + pcd),
                       "hfsd_segment_pcd: ", {"no permission", pcd, problem});
  expectOneLineRefusal(hfsd_test::asUnprivileged(kBench + " --kitti " + bin), "hfsd_bench: error: KITTI scan ",
                       {"no permission", bin, problem});
}

TEST(ToolFiles, GoodFilesOfEveryDataKindAreRead) {
  // The counterpart: the well-formed seeds (ascii, binary, binary_compressed) pass every tool.
  for (const char* kind : {"ascii", "binary", "binary_compressed"}) {
    const std::string f = std::string(HFSD_SOURCE_DIR) + "/test/fuzz/corpus/pcd/organized_4x64_" + kind;
    SCOPED_TRACE(f);
    const Outcome bench = run(kBench + " --pcd " + f + " --repeat 1 --warmup 0");
    EXPECT_EQ(bench.code, 0) << bench.err;
    EXPECT_NE(bench.out.find("RESULT input=pcd clouds=1 points=256"), std::string::npos) << bench.out;
    const Outcome seg = run(kSegmentPcd + " " + f + " --out-dir " + ::testing::TempDir());
    EXPECT_EQ(seg.code, 0) << seg.err;
    EXPECT_NE(seg.out.find("points=256 "), std::string::npos) << seg.out;
  }
}

// hfsd_segment_pcd's output folder: a missing one is refused before the input is read, one it
// cannot write into gets the file named; one line each, exit 1.
TEST(ToolFiles, SegmentPcdNamesAnOutputItCannotWrite) {
  const std::string f = std::string(HFSD_SOURCE_DIR) + "/test/fuzz/corpus/pcd/organized_4x64_binary";
  const Outcome missing = run(kSegmentPcd + " " + f + " --out-dir /nonexistent/hfsd_out");
  EXPECT_EQ(missing.code, 1);
  EXPECT_EQ(missing.err, "hfsd_segment_pcd: --out-dir '/nonexistent/hfsd_out': no such directory\n");
  const std::string dir = hfsd_test::freshDir("segment_out");
  std::filesystem::create_directory(dir + "/ground.pcd");  // a folder where the file should go
  const Outcome blocked = run(kSegmentPcd + " " + f + " --out-dir " + dir);
  EXPECT_EQ(blocked.code, 1);
  EXPECT_EQ(blocked.err, "hfsd_segment_pcd: cannot write '" + dir + "/ground.pcd'\n");
}

}  // namespace
