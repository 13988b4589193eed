// The detector's entry to the fused normals kernel (surface_normals.cpp): the public
// computeNormalsInTarget plus the ground height histogram of the local method, counted from
// the pixels the kernel has just written. Internal to hfsd_core.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "height_histogram.hpp"
#include "hfsd/range_image.hpp"

namespace hfsd {
namespace detail {

/// computeNormalsInTarget, counting `histogram` (when not null, with horizontal_distance) from
/// the pixels it makes: band b of `threads` into counts + b * kHistogramCopies * stride().
void computeNormalsInTarget(const RangeImage& image, const Eigen::Isometry3f& sensor_to_target, cv::Mat& normal_z,
                            cv::Mat& has_normal, cv::Mat& z_target, cv::Mat* normals, float max_range_ratio,
                            cv::Mat* horizontal_distance, int threads, const HeightHistogram* histogram);

}  // namespace detail
}  // namespace hfsd
