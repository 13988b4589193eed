#include "io/kitti.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>


namespace hfsd {
namespace io {
namespace {

namespace fs = std::filesystem;

// Size of a regular file; throws DataError naming it when it is missing or not a file.
std::uintmax_t fileSize(const std::string& path, const char* what) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw DataError(std::string(what) + " '" + path + "': no such file");
  if (!fs::is_regular_file(st)) throw DataError(std::string(what) + " '" + path + "': not a regular file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw DataError(std::string(what) + " '" + path + "': cannot get size: " + ec.message());
  return size;
}

void readAll(const std::string& path, const char* what, void* dst, std::size_t bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(std::string(what) + " '" + path + "': cannot open: " + std::strerror(errno));
  in.read(static_cast<char*>(dst), static_cast<std::streamsize>(bytes));
  if (static_cast<std::size_t>(in.gcount()) != bytes) {
    std::ostringstream s;
    s << what << " '" << path << "': read " << in.gcount() << " of " << bytes << " bytes";
    throw DataError(s.str());
  }
}

std::string frameName(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d", index);
  return buf;
}

}  // namespace

std::vector<float> readKittiBin(const std::string& path) {
  const std::uintmax_t size = fileSize(path, "KITTI scan");
  const std::uintmax_t point_bytes = kKittiFloatsPerPoint * sizeof(float);
  if (size == 0) throw DataError("KITTI scan '" + path + "': empty file (no points)");
  if (size % point_bytes != 0) {
    std::ostringstream s;
    s << "KITTI scan '" << path << "': size " << size << " bytes is not a multiple of " << point_bytes
      << " (float32 x, y, z, remission per point)";
    throw DataError(s.str());
  }
  std::vector<float> data(static_cast<std::size_t>(size / sizeof(float)));
  readAll(path, "KITTI scan", data.data(), static_cast<std::size_t>(size));
  return data;
}

void writeKittiBin(const std::string& path, const std::vector<float>& xyzi) {
  if (xyzi.size() % kKittiFloatsPerPoint != 0) {
    throw DataError("KITTI scan '" + path + "': " + std::to_string(xyzi.size()) +
                    " floats is not a multiple of 4");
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
  p.fields = {{"x", 0, PackedPoints::FLOAT32, 1}, {"y", 4, PackedPoints::FLOAT32, 1},
              {"z", 8, PackedPoints::FLOAT32, 1}, {"intensity", 12, PackedPoints::FLOAT32, 1}};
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

std::vector<std::uint32_t> readKittiLabels(const std::string& path, std::size_t expected_points) {
  const std::uintmax_t size = fileSize(path, "label file");
  if (size % sizeof(std::uint32_t) != 0) {
    std::ostringstream s;
    s << "label file '" << path << "': size " << size << " bytes is not a multiple of 4 (uint32 per point)";
    throw DataError(s.str());
  }
  const std::uintmax_t n = size / sizeof(std::uint32_t);
  if (n != expected_points) {
    std::ostringstream s;
    s << "label file '" << path << "': holds " << n << " labels but the scan has " << expected_points
      << " points (wrong file or truncated)";
    throw DataError(s.str());
  }
  std::vector<std::uint32_t> labels(static_cast<std::size_t>(n));
  if (n > 0) readAll(path, "label file", labels.data(), static_cast<std::size_t>(size));
  return labels;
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
