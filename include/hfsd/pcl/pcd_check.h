// Checks a PCD file before PCL's reader sees it. pcl::PCDReader trusts the header: an empty or
// header-less file, a header whose POINTS promises more than the file holds, or a bad
// binary_compressed size makes it crash or allocate what the header claims (POINTS 300000000
// is 3.6 GB before a byte of data is read). checkPcd() parses the header strictly (the order
// and keywords PCL writes, every number in range, sizes that match their types) and checks the
// data against it (binary: enough bytes; binary_compressed: sizes consistent and within what
// LZF can expand to; ascii: every line has one valid number per value), so that when it
// accepts a file PCL reads exactly the cloud the header declares, allocating no more than a
// small multiple of the file's size. Plain C++ (no PCL library needed).
//
//   if (const std::string problem = hfsd::checkPcdFile(path); !problem.empty()) {
//     std::cerr << path << ": " << problem << '\n';   // e.g. "empty file", "is a directory"
//   } else {
//     pcl::io::loadPCDFile(path, cloud);
//   }
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hfsd {

/// The cloud a PCD header declares, as PCL's reader lays it out (fields packed in header order).
struct PcdLayout {
  enum class Data { Ascii, Binary, BinaryCompressed };
  struct Field {
    std::string name;
    std::uint32_t offset = 0;
    std::uint8_t datatype = 0;  ///< sensor_msgs/PointField codes (INT8 = 1 ... FLOAT64 = 8)
    std::uint32_t size = 0;     ///< bytes of one value
    std::uint32_t count = 1;
  };
  std::vector<Field> fields;
  std::uint32_t width = 0, height = 0, point_step = 0;
  Data data = Data::Ascii;
  std::size_t data_offset = 0;  ///< the first byte after the DATA line
  /// width * height
  std::uint64_t points() const { return static_cast<std::uint64_t>(width) * height; }
};

/// The largest point (sum of SIZE * COUNT) accepted, bytes.
constexpr std::uint32_t kPcdMaxPointStep = 1U << 20;

/// "" when the bytes of a PCD file can be read by pcl::PCDReader as declared; otherwise the
/// problem in a few words ("empty file", "no DATA line: ...", "truncated: ..."). Fills `layout`
/// (when given) on success. Reads nothing outside [data, data + size); allocates nothing
/// proportional to the sizes the header declares.
std::string checkPcd(const std::uint8_t* data, std::size_t size, PcdLayout* layout = nullptr);

/// Reads a whole regular file into `bytes`: "" or the problem ("no such file", "is a
/// directory", "not a regular file", "cannot open: Permission denied", ...).
std::string readFileBytes(const std::string& path, std::vector<std::uint8_t>& bytes);

/// readFileBytes, then checkPcd: "" when pcl::io::loadPCDFile can read the file as declared.
std::string checkPcdFile(const std::string& path);

}  // namespace hfsd
