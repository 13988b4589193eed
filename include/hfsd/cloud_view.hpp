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

enum class FieldType : std::uint8_t { Float32, Float64 };

struct FieldLayout {
  std::uint32_t offset = 0;
  FieldType type = FieldType::Float32;
  bool present = false;  ///< false: the field is missing in the cloud

  std::uint32_t size() const { return type == FieldType::Float64 ? 8U : 4U; }
};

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
  bool is_bigendian = false;

  std::size_t size() const { return static_cast<std::size_t>(width) * height; }
  bool organized() const { return height > 1; }

  /// Pointer to the first byte of point (row, col); no bounds check.
  const std::uint8_t* point(std::uint32_t row, std::uint32_t col) const {
    return data + static_cast<std::size_t>(row) * row_step +
           static_cast<std::size_t>(col) * point_step;
  }
};

/// Reads a coordinate field of one point at full precision (unaligned-safe).
inline double readFieldDouble(const std::uint8_t* pt, const FieldLayout& f) {
  if (f.type == FieldType::Float32) {
    float v;
    std::memcpy(&v, pt + f.offset, sizeof v);
    return v;
  }
  double v;
  std::memcpy(&v, pt + f.offset, sizeof v);
  return v;
}

/// Reads a coordinate field of one point (unaligned-safe).
inline float readField(const std::uint8_t* pt, const FieldLayout& f) { return static_cast<float>(readFieldDouble(pt, f)); }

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
