// Packing a simulated cloud into the byte layouts real drivers produce, and writing it as
// KITTI .bin / SemanticKITTI .label files.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hfsd/cloud_view.hpp"
#include "sim/simulate.hpp"

namespace hfsd {
namespace sim {

// ------------------------------------------------------------------------------ packing

enum class PointLayout {
  Xyz12,        ///< x y z float32
  Kitti16,      ///< x y z intensity float32
  OusterPcd22,  ///< x y z intensity f32, ring u16 @16, range u32 @18 (22 bytes, unaligned)
  OusterRos48,  ///< ouster-ros: xyz @0 (+pad), intensity f32 @16, t u32 @20, reflectivity u16 @24,
                ///< ring u16 @26, ambient u16 @28, range u32 @32, padded to 48
  Float64Xyz,   ///< x y z float64 (24 bytes)
};

/// Name of a layout ("xyz12", "kitti16", "ouster_pcd22", "ouster_ros48", "float64_xyz").
const char* toString(PointLayout layout);
/// All layouts, for tests that loop over them.
std::vector<PointLayout> allPointLayouts();

/// A point buffer with the description a sensor_msgs/PointCloud2 would carry.
struct PackedCloud {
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

  /// The field with this name, nullptr when absent.
  const Field* field(const std::string& name) const;
  /// A view of `bytes` (valid while this object lives and is not modified).
  hfsd::CloudView view() const;
};

/// Packs a cloud. with_label_field appends a uint32 "label" at the end of each point
/// (point_step + 4). No-return points have x y z intensity range = 0 (ring and t kept).
PackedCloud pack(const SimCloud& cloud, PointLayout layout, bool with_label_field = false);

// ------------------------------------------------------------------------------ writers

/// float32 x y z intensity per point, in cloud order (organized no-returns included as
/// zeros, so the file stays aligned with writeLabels). Throws std::runtime_error on I/O.
void writeKittiBin(const std::string& path, const SimCloud& cloud);
/// uint32 label per point, in cloud order (SemanticKITTI .label, instance 0).
void writeLabels(const std::string& path, const SimCloud& cloud);

}  // namespace sim
}  // namespace hfsd
