// Surface normals of a range image (paper eq. 2-5): the reference computation and the fused
// kernel the detector runs. Pure C++ (OpenCV + Eigen), no ROS.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "hfsd/range_image.hpp"

namespace hfsd {

/// Surface normals of a range image (eq. 2-5): Scharr derivatives of I_x, I_y, I_z along
/// u (columns) and v (rows), n = dP/du x dP/dv, normalised. The 360-degree seam wraps
/// (column 0 and w-1 are neighbours); the top and bottom rows replicate their border.
/// A pixel whose 3x3 stencil touches an invalid pixel gets no normal.
/// `normals` is CV_32FC3 in the sensor frame (zeros where none), `has_normal` CV_8U (255/0).
/// `wrap_columns` false: columns 0 and w-1 are image borders (a non-360-degree image).
void computeSurfaceNormals(const RangeImage& image, cv::Mat& normals, cv::Mat& has_normal,
                           bool wrap_columns = true);

/// The fused kernel used by the detector: the same Scharr stencils, cross product and seam
/// handling as computeSurfaceNormals, but in one sweep that also transforms into the target
/// frame. Writes the normal's z in the target frame (`normal_z`, NaN where none), `has_normal`
/// (255/0; a pixel is valid where its range is > 0, as buildRangeImage keeps the planes), the
/// target-frame height of each valid pixel (`z_target`), and, when `normals` is
/// not null, the unit normals in the target frame (CV_32FC3). With `max_range_ratio` > 0, a
/// stencil whose largest range exceeds that many times its smallest (a depth jump: the
/// stencil mixes surfaces) gets normal_z = 0, "not up", although has_normal is set.
/// `horizontal_distance`, when not null: CV_32F, sqrt(x^2 + y^2) of each valid pixel in the
/// target frame, -1 where the pixel is invalid. `threads` > 1: bands of rows run on OpenCV's
/// thread pool (same results).
void computeNormalsInTarget(const RangeImage& image, const Eigen::Isometry3f& sensor_to_target, cv::Mat& normal_z,
                            cv::Mat& has_normal, cv::Mat& z_target, cv::Mat* normals, float max_range_ratio = 0.0F,
                            cv::Mat* horizontal_distance = nullptr, int threads = 1);

}  // namespace hfsd
