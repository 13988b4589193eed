#include <opencv2/imgproc.hpp>

#include "hfsd/free_space_detector.hpp"

namespace hfsd {

namespace {

// One-pixel border: columns wrap around the 360-degree seam (or replicate), rows replicate.
void padForStencil(const cv::Mat& src, cv::Mat& dst, bool wrap_columns) {
  cv::Mat tmp;
  cv::copyMakeBorder(src, tmp, 0, 0, 1, 1, wrap_columns ? cv::BORDER_WRAP : cv::BORDER_REPLICATE);
  cv::copyMakeBorder(tmp, dst, 1, 1, 0, 0, cv::BORDER_REPLICATE);
}

}  // namespace

void computeSurfaceNormals(const RangeImage& image, cv::Mat& normals, cv::Mat& has_normal,
                           bool wrap_columns) {
  const int rows = image.rows();
  const int cols = image.cols();
  normals.create(rows, cols, CV_32FC3);
  has_normal.create(rows, cols, CV_8U);

  cv::Mat padded_xyz, padded_valid;
  padForStencil(image.xyz, padded_xyz, wrap_columns);
  padForStencil(image.valid, padded_valid, wrap_columns);
  const cv::Rect inner(1, 1, cols, rows);

  // Eq. 3 and 4: Scharr derivatives of I_x, I_y, I_z along u and along v (six convolutions).
  cv::Mat du, dv;
  cv::Scharr(padded_xyz, du, CV_32F, 1, 0);
  cv::Scharr(padded_xyz, dv, CV_32F, 0, 1);
  // A pixel has a normal only when its whole 3x3 stencil is valid.
  cv::Mat stencil_valid;
  cv::erode(padded_valid, stencil_valid, cv::Mat::ones(3, 3, CV_8U));

  const cv::Mat du_in = du(inner), dv_in = dv(inner), sv_in = stencil_valid(inner);
  for (int r = 0; r < rows; ++r) {
    const auto* a = du_in.ptr<cv::Vec3f>(r);
    const auto* b = dv_in.ptr<cv::Vec3f>(r);
    const auto* ok = sv_in.ptr<std::uint8_t>(r);
    auto* n = normals.ptr<cv::Vec3f>(r);
    auto* hn = has_normal.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      // Eq. 5: normalised cross product of the two tangent vectors.
      const cv::Vec3f cr = a[c].cross(b[c]);
      const float len = std::sqrt(cr.dot(cr));
      if (ok[c] && len > 0.0F && std::isfinite(len)) {
        n[c] = cr * (1.0F / len);
        hn[c] = 255;
      } else {
        n[c] = cv::Vec3f(0.0F, 0.0F, 0.0F);
        hn[c] = 0;
      }
    }
  }
}

}  // namespace hfsd
