// The fused normals kernel the detector runs (surface_normals.cpp): the Scharr stencils,
// cross product and seam handling of hfsd::computeSurfaceNormals in one sweep that also
// transforms into the target frame, with the local method's horizontal distances and ground
// height histogram counted from the pixels it has just written. Internal to hfsd_core.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "height_histogram.hpp"
#include "hfsd/range_image.hpp"

namespace hfsd {
namespace detail {

/// How the kernel runs.
struct NormalsOptions {
  /// > 0: a stencil whose largest range exceeds that many times its smallest (a depth jump:
  /// the stencil mixes surfaces) gets normal_z = 0, "not up", although has_normal is set.
  float max_range_ratio = 0.0F;
  int threads = 1;  ///< > 1: bands of rows on OpenCV's thread pool (same results)
};

/// What it writes, each image created (or reused) at the range image's size.
struct NormalsOutputs {
  cv::Mat& normal_z;           ///< CV_32F, z of the unit normal in the target frame, NaN where none
  cv::Mat& has_normal;         ///< CV_8U 255/0 (a pixel is valid where its range is > 0)
  cv::Mat& z_target;           ///< CV_32F, target-frame height of each valid pixel
  cv::Mat* normals = nullptr;  ///< not null: CV_32FC3 unit normals in the target frame
  /// not null: CV_32F, sqrt(x^2 + y^2) of each valid pixel in the target frame, -1 where invalid
  cv::Mat* horizontal_distance = nullptr;
  /// not null (with horizontal_distance): band b of `threads` counted into
  /// counts + b * kHistogramCopies * stride()
  const HeightHistogram* histogram = nullptr;
};

/// Normals, heights (and what `out` asks for) of `image` in the frame of `sensor_to_target`.
/// Throws InvalidInput when the image's planes differ in size or are not continuous.
void computeNormalsInTarget(const RangeImage& image, const Eigen::Isometry3f& sensor_to_target,
                            const NormalsOptions& options, const NormalsOutputs& out);

}  // namespace detail
}  // namespace hfsd
