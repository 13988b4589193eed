#include <algorithm>
#include <cmath>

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

void computeSurfaceNormals(const RangeImage& image, cv::Mat& normals, cv::Mat& has_normal, bool wrap_columns) {
  const int rows = image.rows();
  const int cols = image.cols();
  normals.create(rows, cols, CV_32FC3);
  has_normal.create(rows, cols, CV_8U);
  const cv::Rect inner(1, 1, cols, rows);

  // Eq. 3 and 4: Scharr derivatives of I_x, I_y, I_z along u and along v (six convolutions).
  cv::Mat du[3], dv[3];
  const cv::Mat* planes[3] = {&image.x, &image.y, &image.z};
  for (int k = 0; k < 3; ++k) {
    cv::Mat padded;
    padForStencil(*planes[k], padded, wrap_columns);
    cv::Scharr(padded, du[k], CV_32F, 1, 0);
    cv::Scharr(padded, dv[k], CV_32F, 0, 1);
    du[k] = du[k](inner);
    dv[k] = dv[k](inner);
  }
  // A pixel has a normal only when its whole 3x3 stencil is valid.
  cv::Mat padded_valid, stencil_valid;
  padForStencil(image.valid, padded_valid, wrap_columns);
  cv::erode(padded_valid, stencil_valid, cv::Mat::ones(3, 3, CV_8U));
  stencil_valid = stencil_valid(inner);

  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* ok = stencil_valid.ptr<std::uint8_t>(r);
    auto* n = normals.ptr<cv::Vec3f>(r);
    auto* hn = has_normal.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      const cv::Vec3f a(du[0].at<float>(r, c), du[1].at<float>(r, c), du[2].at<float>(r, c));
      const cv::Vec3f b(dv[0].at<float>(r, c), dv[1].at<float>(r, c), dv[2].at<float>(r, c));
      // Eq. 5: normalised cross product of the two tangent vectors.
      const cv::Vec3f cr = a.cross(b);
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

// ------------------------------------------------------------------------------------------
// The fused kernel: one sweep over the rows computes, per pixel, the Scharr stencils of
// I_x, I_y, I_z (the same sums as the separable filters above), the cross product, the
// normal's z in the target frame and the target-frame height. Planes are contiguous, so the
// inner loop over columns vectorises; the wrapped seam columns are done separately.
namespace {

struct RowPtrs {
  const float *x[3], *y[3], *z[3];
  const std::uint8_t* v[3];
};

struct KernelOut {
  float* nz;          // target-frame n_z (0 where none)
  std::uint8_t* has;  // 255 / 0
  float* zt;          // target-frame z (0 where invalid)
  float* n3;          // optional CV_32FC3 row (target frame), nullptr when not kept
};

struct Rot {
  float r00, r01, r02, r10, r11, r12, r20, r21, r22, tz;
};

// Pixel c with left neighbour column l and right neighbour column rr.
inline void stencil(const RowPtrs& p, int l, int c, int rr, const Rot& R, KernelOut& o) {
  // d/du (Scharr x): row differences, then [3 10 3] down the column (symmetric form).
  auto du = [&](const float* const* P) {
    const float d0 = P[0][rr] - P[0][l], d1 = P[1][rr] - P[1][l], d2 = P[2][rr] - P[2][l];
    return d1 * 10.0F + (d0 + d2) * 3.0F;
  };
  // d/dv (Scharr y): [3 10 3] along the row, then the difference down the column.
  auto dv = [&](const float* const* P) {
    const float h0 = P[0][c] * 10.0F + (P[0][l] + P[0][rr]) * 3.0F;
    const float h2 = P[2][c] * 10.0F + (P[2][l] + P[2][rr]) * 3.0F;
    return h2 - h0;
  };
  const float ax = du(p.x), ay = du(p.y), az = du(p.z);
  const float bx = dv(p.x), by = dv(p.y), bz = dv(p.z);
  const float nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
  const float len2 = nx * nx + ny * ny + nz * nz;
  const bool ok = (p.v[0][l] & p.v[0][c] & p.v[0][rr] & p.v[1][l] & p.v[1][c] & p.v[1][rr] & p.v[2][l] & p.v[2][c] &
                   p.v[2][rr]) != 0 &&
                  len2 > 0.0F && len2 < 3.0e38F;
  const float inv = ok ? 1.0F / std::sqrt(len2) : 0.0F;
  const float ux = nx * inv, uy = ny * inv, uz = nz * inv;
  o.nz[c] = R.r20 * ux + R.r21 * uy + R.r22 * uz;
  o.has[c] = ok ? 255 : 0;
  const bool valid = p.v[1][c] != 0;
  o.zt[c] = valid ? R.r20 * p.x[1][c] + R.r21 * p.y[1][c] + R.r22 * p.z[1][c] + R.tz : 0.0F;
  if (o.n3) {
    o.n3[3 * c + 0] = R.r00 * ux + R.r01 * uy + R.r02 * uz;
    o.n3[3 * c + 1] = R.r10 * ux + R.r11 * uy + R.r12 * uz;
    o.n3[3 * c + 2] = o.nz[c];
  }
}

}  // namespace

void computeNormalsInTarget(const RangeImage& image, const Eigen::Isometry3f& sensor_to_target, cv::Mat& normal_z,
                            cv::Mat& has_normal, cv::Mat& z_target, cv::Mat* normals) {
  const int rows = image.rows(), cols = image.cols();
  normal_z.create(rows, cols, CV_32F);
  has_normal.create(rows, cols, CV_8U);
  z_target.create(rows, cols, CV_32F);
  if (normals) normals->create(rows, cols, CV_32FC3);
  const Eigen::Matrix3f& M = sensor_to_target.linear();
  const Rot R{M(0, 0), M(0, 1), M(0, 2), M(1, 0), M(1, 1), M(1, 2), M(2, 0), M(2, 1), M(2, 2),
              sensor_to_target.translation().z()};
  for (int r = 0; r < rows; ++r) {
    const int ra = std::max(r - 1, 0), rb = std::min(r + 1, rows - 1);  // rows replicate
    RowPtrs p;
    const int rr[3] = {ra, r, rb};
    for (int k = 0; k < 3; ++k) {
      p.x[k] = image.x.ptr<float>(rr[k]);
      p.y[k] = image.y.ptr<float>(rr[k]);
      p.z[k] = image.z.ptr<float>(rr[k]);
      p.v[k] = image.valid.ptr<std::uint8_t>(rr[k]);
    }
    KernelOut o{normal_z.ptr<float>(r), has_normal.ptr<std::uint8_t>(r), z_target.ptr<float>(r),
                normals ? normals->ptr<float>(r) : nullptr};
    stencil(p, cols - 1, 0, 1, R, o);  // the seam wraps: column 0's left is w-1
    for (int c = 1; c + 1 < cols; ++c) stencil(p, c - 1, c, c + 1, R, o);
    stencil(p, cols - 2, cols - 1, 0, R, o);
  }
}

}  // namespace hfsd
