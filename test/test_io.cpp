// The file readers (src/io: readPcd, readKittiBin, readKittiLabels) on bad files: each kind
// (empty, header only, truncated, a wrong field count, junk in ascii data, sizes of billions,
// corrupt or over-claiming binary_compressed data, random bytes, a directory, a FIFO, a
// missing file, a file that may not be opened) is refused with a DataError naming the file
// and the problem in one line, and nothing the size of what the header declares is allocated;
// good files read the same in ascii, binary and binary_compressed, as PCL reads them.
// Its own executable: it replaces the global operator new to see the largest allocation.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include "bad_files.hpp"
#include "hfsd/pcl/pcd_check.h"
#include "io/kitti.hpp"
#include "io/pcd.hpp"

namespace {
std::atomic<std::size_t> g_largest{0};
std::atomic<bool> g_watching{false};
}  // namespace

void* operator new(std::size_t n) {
  if (g_watching.load(std::memory_order_relaxed)) {
    std::size_t seen = g_largest.load(std::memory_order_relaxed);
    while (n > seen && !g_largest.compare_exchange_weak(seen, n)) {
    }
  }
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

using hfsd::io::DataError;
using hfsd_test::BadFile;

// The message of the DataError `read` throws ("" when it throws none) and the largest single
// allocation meanwhile.
template <class Read>
std::string refusal(Read read, std::size_t& largest) {
  g_largest = 0;
  g_watching = true;
  std::string what;
  try {
    read();
  } catch (const DataError& e) {
    what = e.what();
  }
  g_watching = false;
  largest = g_largest;
  return what;
}

void expectRefused(const BadFile& f, const std::string& what_file, const std::string& message) {
  SCOPED_TRACE(f.kind + ": " + f.path);
  EXPECT_EQ(message.rfind(what_file + " '" + f.path + "': ", 0), 0U) << message;
  EXPECT_NE(message.find(f.problem), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

std::size_t fileSize(const std::string& path) {
  std::error_code ec;
  const auto n = std::filesystem::file_size(path, ec);
  return ec ? 0 : static_cast<std::size_t>(n);
}

TEST(Io, BadPcdFilesAreRefusedNamingFileAndProblem) {
  const std::string dir = hfsd_test::freshDir("io_pcd");
  const std::vector<BadFile> files = hfsd_test::badPcdFiles(dir);
  ASSERT_GE(files.size(), 20U);
  for (const BadFile& f : files) {
    std::size_t largest = 0;
    const std::string message = refusal([&] { hfsd::io::readPcd(f.path); }, largest);
    expectRefused(f, "PCD", message);
    // Refused before anything the size of the declared cloud is allocated: nothing much
    // bigger than the file (its bytes are read; LZF may expand them 88 times).
    EXPECT_LE(largest, 88 * fileSize(f.path) + 65536) << f.kind;
  }
}

TEST(Io, HugeDeclaredSizesAllocateNothingOfThatSize) {
  // The header claims 17 GB, the ascii one 4 billion points, the compressed one 4 GB of data:
  // the checks run on the file's few bytes.
  const std::string dir = hfsd_test::freshDir("io_huge");
  for (const BadFile& f : hfsd_test::badPcdFiles(dir)) {
    if (f.path.find("huge") == std::string::npos && f.path.find("size_claim") == std::string::npos) continue;
    std::size_t largest = 0;
    EXPECT_FALSE(refusal([&] { hfsd::io::readPcd(f.path); }, largest).empty());
    EXPECT_LT(largest, 1U << 20) << f.kind;
  }
}

TEST(Io, PclReadsTheRefusedHugeHeaderByAllocatingIt) {
  // Why the header is checked before PCL sees it: PCL's own header reader allocates what
  // POINTS declares (16 MB here for 1 M points in a 0-byte body) before it reads any data.
  const std::string path = hfsd_test::freshDir("io_pcl") + "/claims.pcd";
  {
    std::ofstream out(path);
    out << "FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 1000000\nHEIGHT 1\nPOINTS 1000000\nDATA binary\n";
  }
  pcl::PCLPointCloud2 blob;
  g_largest = 0;
  g_watching = true;
  pcl::PCDReader().readHeader(path, blob);
  g_watching = false;
  EXPECT_GE(g_largest.load(), 16000000U);
  EXPECT_NE(hfsd::checkPcdFile(path).find("truncated"), std::string::npos);
  std::size_t ours = 0;
  EXPECT_FALSE(refusal([&] { hfsd::io::readPcd(path); }, ours).empty());
  EXPECT_LT(ours, 1U << 20);
}

TEST(Io, BadKittiScansAreRefusedNamingFileAndProblem) {
  const std::string dir = hfsd_test::freshDir("io_kitti");
  for (const BadFile& f : hfsd_test::badKittiScans(dir)) {
    std::size_t largest = 0;
    expectRefused(f, "KITTI scan", refusal([&] { hfsd::io::readKittiBin(f.path); }, largest));
  }
}

TEST(Io, BadKittiLabelsAreRefusedNamingFileAndProblem) {
  const std::string dir = hfsd_test::freshDir("io_labels");
  std::vector<BadFile> files = {
      {"one label short", dir + "/short.label", "holds 99 labels but the scan has 100 points"},
      {"not 4 bytes per label", dir + "/odd.label", "size 401 bytes is not a multiple of 4"},
      {"empty", dir + "/empty.label", "holds 0 labels but the scan has 100 points"}};
  hfsd_test::writeBytes(files[0].path, std::vector<std::uint8_t>(396, 0));
  hfsd_test::writeBytes(files[1].path, std::vector<std::uint8_t>(401, 0));
  hfsd_test::writeBytes(files[2].path, {});
  for (const BadFile& p : hfsd_test::badPaths(dir, ".label")) files.push_back(p);
  for (const BadFile& f : files) {
    std::size_t largest = 0;
    expectRefused(f, "label file", refusal([&] { hfsd::io::readKittiLabels(f.path, 100); }, largest));
  }
  hfsd_test::writeBytes(dir + "/good.label", std::vector<std::uint8_t>(400, 7));
  const std::vector<std::uint32_t> labels = hfsd::io::readKittiLabels(dir + "/good.label", 100);
  ASSERT_EQ(labels.size(), 100U);
  EXPECT_EQ(labels[99], 0x07070707U);
}

// The reader in a child process run as uid/gid 65534 when this one is root (root may open any
// file); its DataError message comes back through a pipe.
std::string refusalWithoutPrivileges(const std::string& path, bool pcd) {
  int fds[2];
  if (::pipe(fds) != 0) return "pipe failed";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    std::string what = "no DataError";
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0))
      what = "setuid failed";
    else {
      try {
        if (pcd)
          hfsd::io::readPcd(path);
        else
          hfsd::io::readKittiBin(path);
      } catch (const DataError& e) {
        what = e.what();
      }
    }
    (void)!::write(fds[1], what.data(), what.size());
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string what;
  char buf[512];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) what.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return what;
}

TEST(Io, AFileThatMayNotBeOpenedIsRefused) {
  const std::string dir = hfsd_test::freshDir("io_perm");
  for (const bool pcd : {true, false}) {
    const BadFile f{"no read permission", hfsd_test::unreadableFile(dir, pcd ? "locked.pcd" : "locked.bin"),
                    "cannot open: Permission denied"};
    expectRefused(f, pcd ? "PCD" : "KITTI scan", refusalWithoutPrivileges(f.path, pcd));
  }
}

// The well-formed seeds: one cloud (4 x 64 points, the Ouster PCD's fields) in each DATA kind.
TEST(Io, GoodPcdFilesReadTheSameInEveryDataKind) {
  const pcl::console::VERBOSITY_LEVEL level = pcl::console::getVerbosityLevel();
  const std::string corpus = std::string(HFSD_SOURCE_DIR) + "/test/fuzz/corpus/pcd/organized_4x64_";
  const hfsd::io::PackedPoints binary = hfsd::io::readPcd(corpus + "binary");
  EXPECT_EQ(binary.width, 64U);
  EXPECT_EQ(binary.height, 4U);
  EXPECT_EQ(binary.point_step, 22U);
  ASSERT_EQ(binary.fields.size(), 6U);
  EXPECT_EQ(binary.fields[5].name, "range");
  EXPECT_EQ(binary.fields[5].offset, 18U);
  EXPECT_EQ(binary.bytes.size(), 64U * 4U * 22U);
  for (const char* kind : {"ascii", "binary_compressed"}) {
    SCOPED_TRACE(kind);
    const hfsd::io::PackedPoints p = hfsd::io::readPcd(corpus + kind);
    EXPECT_EQ(p.width, binary.width);
    EXPECT_EQ(p.height, binary.height);
    EXPECT_EQ(p.point_step, binary.point_step);
    EXPECT_EQ(p.row_step, binary.row_step);
    if (std::string(kind) == "ascii") {  // floats printed by PCL with 8 digits: equal as floats
      for (std::size_t i = 0; i < p.bytes.size() / 22; ++i) {
        float a[4], b[4];
        std::memcpy(a, &p.bytes[i * 22], 16);
        std::memcpy(b, &binary.bytes[i * 22], 16);
        for (int k = 0; k < 4; ++k) EXPECT_FLOAT_EQ(a[k], b[k]) << "point " << i;
        EXPECT_EQ(std::memcmp(&p.bytes[i * 22 + 16], &binary.bytes[i * 22 + 16], 6), 0) << "point " << i;
      }
    } else {
      EXPECT_EQ(p.bytes, binary.bytes);
    }
  }
  // PCL's console level is what it was (the reader quiets it while PCL reads).
  EXPECT_EQ(pcl::console::getVerbosityLevel(), level);
}

TEST(Io, RealPcdReadsAsPclReadsIt) {
  const std::string real = std::string(HFSD_SOURCE_DIR) + "/../shared/data/ouster/os1-32_1024.pcd";
  if (!std::filesystem::exists(real)) GTEST_SKIP() << "no dev data at " << real << " (../shared/data)";
  pcl::PCLPointCloud2 pcl_cloud;
  ASSERT_EQ(pcl::io::loadPCDFile(real, pcl_cloud), 0);
  const std::string dir = hfsd_test::freshDir("io_real");
  pcl::PCDWriter w;
  ASSERT_EQ(w.writeASCII(dir + "/a.pcd", pcl_cloud), 0);
  ASSERT_EQ(w.writeBinaryCompressed(dir + "/c.pcd", pcl_cloud), 0);
  for (const std::string& path : {real, dir + "/c.pcd", dir + "/a.pcd"}) {
    SCOPED_TRACE(path);
    EXPECT_EQ(hfsd::checkPcdFile(path), "");
    const hfsd::io::PackedPoints p = hfsd::io::readPcd(path);
    EXPECT_EQ(p.width, pcl_cloud.width);
    EXPECT_EQ(p.height, pcl_cloud.height);
    EXPECT_EQ(p.point_step, pcl_cloud.point_step);
    ASSERT_EQ(p.fields.size(), pcl_cloud.fields.size());
    for (std::size_t i = 0; i < p.fields.size(); ++i) {
      EXPECT_EQ(p.fields[i].name, pcl_cloud.fields[i].name);
      EXPECT_EQ(p.fields[i].offset, pcl_cloud.fields[i].offset);
      EXPECT_EQ(p.fields[i].datatype, pcl_cloud.fields[i].datatype);
    }
    if (path != dir + "/a.pcd")
      EXPECT_EQ(p.bytes, pcl_cloud.data);  // ascii rounds the floats
    else
      EXPECT_EQ(p.bytes.size(), pcl_cloud.data.size());
  }
}

}  // namespace
