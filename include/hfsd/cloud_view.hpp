// Read-only view over a point buffer of any layout (no ROS, no PCL).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

namespace hfsd {

/// Error in the input (cloud layout or parameters). The message names the problem.
class InvalidInput : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Coordinates and the intensity are Float32 or Float64; the ring field may be any of these.
enum class FieldType : std::uint8_t { Float32, Float64, Int8, UInt8, Int16, UInt16, Int32, UInt32 };

struct FieldLayout {
  std::uint32_t offset = 0;
  FieldType type = FieldType::Float32;
  bool present = false;  ///< false: the field is missing in the cloud

  std::uint32_t size() const {
    switch (type) {
      case FieldType::Float64: return 8U;
      case FieldType::Int8:
      case FieldType::UInt8: return 1U;
      case FieldType::Int16:
      case FieldType::UInt16: return 2U;
      default: return 4U;
    }
  }
  bool isFloat() const { return type == FieldType::Float32 || type == FieldType::Float64; }
};

/// The FieldType of a sensor_msgs/PointField (and PCD reader) datatype code: INT8 = 1,
/// UINT8 = 2, INT16 = 3, UINT16 = 4, INT32 = 5, UINT32 = 6, FLOAT32 = 7, FLOAT64 = 8.
/// False for any other code.
inline bool fieldTypeOfDatatype(std::uint8_t code, FieldType& type) {
  static constexpr FieldType kTypes[8] = {FieldType::Int8,  FieldType::UInt8,  FieldType::Int16,   FieldType::UInt16,
                                          FieldType::Int32, FieldType::UInt32, FieldType::Float32, FieldType::Float64};
  if (code < 1 || code > 8) return false;
  type = kTypes[code - 1];
  return true;
}

/// A read-only view of `height` rows of `width` points, each `point_step` bytes,
/// rows `row_step` bytes apart. Nothing about the layout is assumed: x, y, z may
/// sit at any offset (KITTI: 16-byte points, Ouster PCD: 22, ouster-ros: 48).
struct CloudView {
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;  ///< bytes available at `data`
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint32_t point_step = 0;
  std::uint32_t row_step = 0;
  FieldLayout x, y, z;
  /// Optional return strength (`intensity`, KITTI remission, Ouster reflectivity) in any
  /// scale: the detector only compares it with the ground under the vehicle in the same
  /// cloud (the terrain cue). Not present: that cue is left out.
  FieldLayout intensity;
  /// Optional beam index (`ring`: velodyne_pointcloud, Hesai and Ouster drivers), any integer
  /// type or a float; the image row with row_source ring / auto (RowSource).
  FieldLayout ring;
  bool is_bigendian = false;

  std::size_t size() const { return static_cast<std::size_t>(width) * height; }
  bool organized() const { return height > 1; }

  /// Pointer to the first byte of point (row, col); no bounds check.
  const std::uint8_t* point(std::uint32_t row, std::uint32_t col) const {
    return data + static_cast<std::size_t>(row) * row_step + static_cast<std::size_t>(col) * point_step;
  }
};

namespace detail {
template <typename T>
inline double readAs(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return static_cast<double>(v);
}
}  // namespace detail

/// Reads a field of one point at full precision (unaligned-safe), any FieldType.
inline double readFieldDouble(const std::uint8_t* pt, const FieldLayout& f) {
  const std::uint8_t* p = pt + f.offset;
  switch (f.type) {
    case FieldType::Float32: return detail::readAs<float>(p);
    case FieldType::Float64: return detail::readAs<double>(p);
    case FieldType::Int8: return detail::readAs<std::int8_t>(p);
    case FieldType::UInt8: return detail::readAs<std::uint8_t>(p);
    case FieldType::Int16: return detail::readAs<std::int16_t>(p);
    case FieldType::UInt16: return detail::readAs<std::uint16_t>(p);
    case FieldType::Int32: return detail::readAs<std::int32_t>(p);
    case FieldType::UInt32: return detail::readAs<std::uint32_t>(p);
  }
  return 0.0;
}

/// Reads a coordinate field of one point (unaligned-safe).
inline float readField(const std::uint8_t* pt, const FieldLayout& f) {
  return static_cast<float>(readFieldDouble(pt, f));
}

/// Checks a view. Returns an empty string when it is usable, otherwise a message
/// naming the problem ("field 'z' missing", "point_step 8 < 12 bytes needed", ...).
std::string checkCloud(const CloudView& cloud);

/// Like checkCloud, but throws InvalidInput with the message.
void validateCloud(const CloudView& cloud);

/// Convenience: view of a packed float array with `floats_per_point` floats per
/// point and x, y, z as the first three (e.g. KITTI .bin: 4); with 4 or more floats the
/// fourth is the intensity (KITTI's remission).
CloudView packedFloatView(const float* data, std::size_t n_points, std::uint32_t floats_per_point = 3,
                          std::uint32_t height = 1);

}  // namespace hfsd
