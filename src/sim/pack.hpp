// Packing a simulated cloud into the byte layouts real drivers produce, and writing it as
// KITTI .bin / SemanticKITTI .label files.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hfsd/cloud_view.hpp"
#include "io/points.hpp"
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

/// A packed cloud is the I/O unit's packed points (fields, bytes, view()).
using PackedCloud = hfsd::io::PackedPoints;

/// Name of the simulated clouds' ground-truth field: the SemanticKITTI class of each point.
/// Not "label", which is what the detector's `labelled` output appends (its own label).
constexpr const char* kGroundTruthField = "gt_label";

/// Packs a cloud. with_label_field appends a uint32 ground-truth field (kGroundTruthField,
/// the point's SemanticKITTI class) at the end of each point (point_step + 4). No-return points have x y z intensity
/// range = 0 (ring and t kept).
PackedCloud pack(const SimCloud& cloud, PointLayout layout, bool with_label_field = false);

// ------------------------------------------------------------------------------ writers

/// float32 x y z intensity per point, in cloud order (organized no-returns included as
/// zeros, so the file stays aligned with writeLabels). Throws io::DataError on I/O.
void writeKittiBin(const std::string& path, const SimCloud& cloud);
/// uint32 label per point, in cloud order (SemanticKITTI .label, instance 0).
void writeLabels(const std::string& path, const SimCloud& cloud);

}  // namespace sim
}  // namespace hfsd
