// Surface normals of a range image (paper eq. 2-5): the reference computation (the detector
// runs a fused kernel of the same stencils, internal to hfsd_core). Pure C++ (OpenCV +
// Eigen), no ROS.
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
void computeSurfaceNormals(const RangeImage& image, cv::Mat& normals, cv::Mat& has_normal, bool wrap_columns = true);

}  // namespace hfsd
