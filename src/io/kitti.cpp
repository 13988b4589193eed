#include "io/kitti.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hfsd/pcl/pcd_check.h"  // readFileBytes

namespace hfsd {
namespace io {
namespace {

namespace fs = std::filesystem;

// The bytes of a file; DataError "<what> '<path>': <problem>" when it cannot be read.
std::vector<std::uint8_t> fileBytes(const std::string& path, const char* what) {
  std::vector<std::uint8_t> bytes;
  if (const std::string problem = readFileBytes(path, bytes); !problem.empty()) {
    throw DataError(std::string(what) + " '" + path + "': " + problem);
  }
  return bytes;
}

std::string frameName(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d", index);
  return buf;
}

}  // namespace

std::vector<float> parseKittiBin(const std::uint8_t* data, std::size_t size, const std::string& name) {
  const std::size_t point_bytes = kKittiFloatsPerPoint * sizeof(float);
  if (size == 0) throw DataError("KITTI scan '" + name + "': empty file (no points)");
  if (size % point_bytes != 0) {
    std::ostringstream s;
    s << "KITTI scan '" << name << "': size " << size << " bytes is not a multiple of " << point_bytes
      << " (float32 x, y, z, remission per point)";
    throw DataError(s.str());
  }
  std::vector<float> xyzi(size / sizeof(float));
  std::memcpy(xyzi.data(), data, size);
  return xyzi;
}

std::vector<float> readKittiBin(const std::string& path) {
  const std::vector<std::uint8_t> bytes = fileBytes(path, "KITTI scan");
  return parseKittiBin(bytes.data(), bytes.size(), path);
}

void writeKittiBin(const std::string& path, const std::vector<float>& xyzi) {
  if (xyzi.size() % kKittiFloatsPerPoint != 0) {
    throw DataError("KITTI scan '" + path + "': " + std::to_string(xyzi.size()) + " floats is not a multiple of 4");
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw DataError("KITTI scan '" + path + "': cannot create: " + std::strerror(errno));
  out.write(reinterpret_cast<const char*>(xyzi.data()), static_cast<std::streamsize>(xyzi.size() * sizeof(float)));
  if (!out) throw DataError("KITTI scan '" + path + "': write failed");
}

PackedPoints kittiPoints(const std::vector<float>& xyzi) {
  PackedPoints p;
  const std::size_t n = xyzi.size() / kKittiFloatsPerPoint;
  p.width = static_cast<std::uint32_t>(n);
  p.height = 1;
  p.point_step = kKittiFloatsPerPoint * sizeof(float);
  p.row_step = p.width * p.point_step;
  p.fields = {{"x", 0, PackedPoints::FLOAT32, 1},
              {"y", 4, PackedPoints::FLOAT32, 1},
              {"z", 8, PackedPoints::FLOAT32, 1},
              {"intensity", 12, PackedPoints::FLOAT32, 1}};
  p.bytes.resize(n * p.point_step);
  if (!p.bytes.empty()) std::memcpy(p.bytes.data(), xyzi.data(), p.bytes.size());
  return p;
}

void writeKittiLabels(const std::string& path, const std::vector<std::uint32_t>& labels) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw DataError("label file '" + path + "': cannot create: " + std::strerror(errno));
  out.write(reinterpret_cast<const char*>(labels.data()),
            static_cast<std::streamsize>(labels.size() * sizeof(std::uint32_t)));
  if (!out) throw DataError("label file '" + path + "': write failed");
}

std::vector<std::uint32_t> parseKittiLabels(const std::uint8_t* data, std::size_t size, std::size_t expected_points,
                                            const std::string& name) {
  if (size % sizeof(std::uint32_t) != 0) {
    std::ostringstream s;
    s << "label file '" << name << "': size " << size << " bytes is not a multiple of 4 (uint32 per point)";
    throw DataError(s.str());
  }
  const std::size_t n = size / sizeof(std::uint32_t);
  if (n != expected_points) {
    std::ostringstream s;
    s << "label file '" << name << "': holds " << n << " labels but the scan has " << expected_points
      << " points (wrong file or truncated)";
    throw DataError(s.str());
  }
  std::vector<std::uint32_t> labels(n);
  if (n > 0) std::memcpy(labels.data(), data, size);
  return labels;
}

std::vector<std::uint32_t> readKittiLabels(const std::string& path, std::size_t expected_points) {
  const std::vector<std::uint8_t> bytes = fileBytes(path, "label file");
  return parseKittiLabels(bytes.data(), bytes.size(), expected_points, path);
}

std::string kittiScanPath(const std::string& root, const std::string& sequence, int index) {
  return (fs::path(root) / "sequences" / sequence / "velodyne" / (frameName(index) + ".bin")).string();
}

std::string kittiLabelPath(const std::string& root, const std::string& sequence, int index) {
  return (fs::path(root) / "sequences" / sequence / "labels" / (frameName(index) + ".label")).string();
}

void checkKittiSequence(const std::string& root, const std::string& sequence) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw DataError("KITTI root '" + root + "': no such directory");
  const fs::path dir = fs::path(root) / "sequences" / sequence / "velodyne";
  if (!fs::is_directory(dir, ec)) {
    throw DataError("KITTI sequence '" + sequence + "': directory '" + dir.string() + "' does not exist");
  }
}

}  // namespace io
}  // namespace hfsd
