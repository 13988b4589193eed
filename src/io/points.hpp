// Packed points: a point buffer with the description a sensor_msgs/PointCloud2 would carry
// (fields by name, offset and datatype), without ROS. What the readers return, the simulator
// packs into and the ROS side turns into a message.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "hfsd/cloud_view.hpp"

namespace hfsd {
namespace io {

/// A data problem (missing or unreadable file, wrong size, bad fields). The message names
/// the file and the problem.
class DataError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PackedPoints {
  /// sensor_msgs/PointField datatype codes.
  enum : std::uint8_t { INT8 = 1, UINT8 = 2, INT16 = 3, UINT16 = 4, INT32 = 5, UINT32 = 6, FLOAT32 = 7, FLOAT64 = 8 };
  struct Field {
    std::string name;
    std::uint32_t offset;
    std::uint8_t datatype;
    std::uint32_t count;
  };

  std::vector<std::uint8_t> bytes;
  std::vector<Field> fields;
  std::uint32_t width = 0, height = 0, point_step = 0, row_step = 0;
  bool is_bigendian = false;

  /// The field with this name, nullptr when absent.
  const Field* field(const std::string& name) const;
  /// A view of `bytes` (valid while this object lives and is not modified); x, y, z as their
  /// fields say (FLOAT64 or else FLOAT32), absent ones marked not present.
  hfsd::CloudView view() const;
};

}  // namespace io
}  // namespace hfsd
