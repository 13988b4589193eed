// The shared points' window test of FreeSpaceDetector's labels (a projected cloud, method
// local), in its own header so that test_simd can run both paths, and the list of those points
// that the projection writes. Internal to hfsd_core.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "hfsd/range_image.hpp"
#include "simd.hpp"

namespace hfsd {
namespace detail {

/// A point of a projected cloud that is not the one its pixel holds.
struct SharedPoint {
  std::int32_t index;  ///< in cloud order
  float x, y, z;       ///< sensor frame
};

/// buildRangeImage, with the list of the points that share a pixel with a nearer one kept by
/// the caller: its first out.n_shared entries, each such point once with its sensor-frame
/// coordinates (projected images only). The vector only grows.
void buildRangeImage(const CloudView& cloud, const Params& params, RangeImage& out, std::vector<SharedPoint>& shared);

/// The window of FreeSpaceDetector::promoteSharedPoints. Each shared point labelled
/// kObstacle becomes kGround when its target-frame height is within `tol` of a ground height
/// at most 1 row and 4 columns (the seam wraps through the margins) from its pixel.
struct SharedWindow {
  const SharedPoint* shared;        ///< the image's shared points
  const std::int32_t* point_pixel;  ///< point -> pixel (row * cols + column), >= 0 for a shared point
  const float* ground_z;            ///< ground height of each pixel, NaN elsewhere: row 0, column -4
  std::size_t ground_step;          ///< floats from one row of ground_z to the next (>= cols + 8)
  int rows, cols;
  float zrow[4];               ///< the z row of sensor_to_target
  float tol;                   ///< Params::tight_tolerance
  std::uint8_t* point_labels;  ///< per point: kObstacle -> kGround where promoted
};

/// The shared points [begin, end) of w; returns how many became ground. Every path gives the
/// same labels.
std::size_t promoteShared(const SharedWindow& w, std::size_t begin, std::size_t end, SimdPath path);

}  // namespace detail
}  // namespace hfsd
