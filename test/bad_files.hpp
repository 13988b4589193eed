// Bad input files for the readers' and the tools' tests (test_io, test_tool_files,
// ros/test_executables): every broken PCD of the fuzz seed corpus (test/fuzz/corpus/pcd,
// written by test/fuzz/make_file_seeds.cpp), broken KITTI scans and labels, and the path-level
// cases (a directory, a FIFO, a missing path), each with the words its refusal must contain;
// plus a file its reader may not open. Needs HFSD_SOURCE_DIR.
#pragma once

#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace hfsd_test {

struct BadFile {
  std::string kind;  ///< what is wrong, for the test's trace
  std::string path;
  std::string problem;  ///< words the refusal must contain
};

/// A new empty directory `name` under the test's temporary directory.
inline std::string freshDir(const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("hfsd_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

inline void writeBytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

/// A directory, a FIFO and a missing path named like a file of `ext` in `dir`.
inline std::vector<BadFile> badPaths(const std::string& dir, const std::string& ext) {
  const std::string folder = dir + "/folder" + ext, fifo = dir + "/fifo" + ext;
  std::filesystem::create_directories(folder);
  ::mkfifo(fifo.c_str(), 0644);
  return {{"a directory", folder, "is a directory"},
          {"a FIFO (would block a reader)", fifo, "not a regular file"},
          {"a missing file", dir + "/missing" + ext, "no such file"}};
}

/// The broken PCD files of the seed corpus, copied into `dir` as NAME.pcd, and badPaths.
inline std::vector<BadFile> badPcdFiles(const std::string& dir) {
  const std::vector<BadFile> corpus = {
      {"empty", "empty", "empty file"},
      {"header only", "header_only", "truncated: 10 points of 16 bytes need 160 bytes of data, the file has 0"},
      {"no DATA line", "no_data_line", "no DATA line"},
      {"truncated binary data", "truncated_binary", "truncated: 256 points of 22 bytes need 5632 bytes of data"},
      {"truncated binary_compressed data", "truncated_compressed", "compressed bytes declared, the file has"},
      {"wrong field count", "wrong_field_count", "SIZE has 2 values for 3 fields"},
      {"ascii line with a value missing", "ascii_wrong_value_count", "line 12 (point 2): 3 values, the fields need 4"},
      {"ascii with junk", "ascii_junk", "'abc' is not a valid value of field 'y'"},
      {"ascii with fewer points than declared", "ascii_short", "the header declares 3 points, the ascii data holds 1"},
      {"4 billion points declared", "huge_points", "a row of 4000000000 points of 16 bytes exceeds 4 GB"},
      {"1 billion points declared, organized", "huge_organized",
       "truncated: 1073741824 points of 16 bytes need 17179869184 bytes of data, the file has 16"},
      {"WIDTH x HEIGHT not POINTS", "width_height_not_points", "WIDTH 65536 x HEIGHT 65536 is not POINTS 1"},
      {"binary_compressed claiming 4 GB", "compressed_size_claim",
       "binary_compressed data of 4294967040 bytes, but 256 points of 22 bytes are 5632"},
      {"corrupt binary_compressed data", "compressed_corrupt", "corrupt LZF data"},
      {"random bytes", "random_bytes", "not a PCD file"},
      {"a 64-bit integer field", "int64_field", "TYPE 'U' with SIZE 8 is not supported"},
      {"TYPE before SIZE", "type_before_size", "no SIZE line before TYPE"},
      {"unknown DATA kind", "data_kind_unknown", "DATA must be ascii, binary or binary_compressed"},
  };
  std::filesystem::create_directories(dir);
  std::vector<BadFile> files;
  for (const BadFile& c : corpus) {
    std::ifstream in(std::string(HFSD_SOURCE_DIR) + "/test/fuzz/corpus/pcd/" + c.path, std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string path = dir + "/" + c.path + ".pcd";
    writeBytes(path, bytes);
    files.push_back({c.kind, path, c.problem});
  }
  for (const BadFile& p : badPaths(dir, ".pcd")) files.push_back(p);
  return files;
}

/// Broken KITTI scans in `dir`, and badPaths.
inline std::vector<BadFile> badKittiScans(const std::string& dir) {
  std::filesystem::create_directories(dir);
  std::vector<BadFile> files = {
      {"empty", dir + "/empty.bin", "empty file (no points)"},
      {"size not a multiple of 16", dir + "/odd.bin", "size 1615 bytes is not a multiple of 16"},
  };
  writeBytes(files[0].path, {});
  writeBytes(files[1].path, std::vector<std::uint8_t>(1615, 0));
  for (const BadFile& p : badPaths(dir, ".bin")) files.push_back(p);
  return files;
}

/// A good scan of 100 points at DIR/sequences/00/velodyne/000000.bin; the label file next
/// to it holds `labels` bytes.
inline void writeKittiFrame(const std::string& root, std::size_t label_bytes) {
  std::filesystem::create_directories(root + "/sequences/00/velodyne");
  std::filesystem::create_directories(root + "/sequences/00/labels");
  std::vector<std::uint8_t> bin(100 * 16, 0);
  for (std::size_t i = 0; i < 100; ++i) {
    const float p[4] = {5.0F + static_cast<float>(i) * 0.1F, 1.0F, -1.7F, 0.5F};
    std::memcpy(&bin[i * 16], p, 16);
  }
  writeBytes(root + "/sequences/00/velodyne/000000.bin", bin);
  writeBytes(root + "/sequences/00/labels/000000.label", std::vector<std::uint8_t>(label_bytes, 0));
}

/// `command` run as an unprivileged user when this process is root (root may open any file):
/// through setpriv as uid/gid 65534; "" when that is not possible (no setpriv).
inline std::string asUnprivileged(const std::string& command) {
  if (::geteuid() != 0) return command;
  if (std::system("setpriv --version >/dev/null 2>&1") != 0) return "";
  return "setpriv --reuid=65534 --regid=65534 --clear-groups " + command;
}

/// A file in `dir` nobody may read (mode 000), named NAME.
inline std::string unreadableFile(const std::string& dir, const std::string& name) {
  const std::string path = dir + "/" + name;
  writeBytes(path, {'x'});
  ::chmod(path.c_str(), 0);
  return path;
}

}  // namespace hfsd_test
