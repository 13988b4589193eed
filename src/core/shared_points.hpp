// The shared points' window test of FreeSpaceDetector's labels (a projected cloud, method
// local), in its own header so that test_simd can run both paths. Internal to hfsd_core.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hfsd/range_image.hpp"
#include "simd.hpp"

namespace hfsd {
namespace detail {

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
