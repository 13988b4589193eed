#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/simd.hpp"
#include "bands.hpp"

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
      // A degenerate stencil (all points on a line) has a zero normal that no bound accepts.
      n[c] = ok[c] && len > 0.0F ? cr * (1.0F / len) : cv::Vec3f(0.0F, 0.0F, 0.0F);
      hn[c] = ok[c] ? 255 : 0;
    }
  }
}

// ------------------------------------------------------------------------------------------
// The fused kernel: one sweep over the rows computes, per pixel, the Scharr stencils of
// I_x, I_y, I_z (the same sums as the separable filters above), the cross product, the
// normal's z in the target frame and the target-frame height. Planes are contiguous and
// the inner loop has no branches, so it vectorises; the seam columns wrap.
namespace {

struct Rot {
  float r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz;
  float coherence;  // largest max/min range ratio in a stencil with a trusted normal
};

// Columns [c0, c1) of one row; column c's neighbours are c - 1 and c + 1 (the caller passes
// shifted pointers for the wrapped seam columns). Validity is range > 0 (an invalid pixel
// has range 0), so the loop is float-only.
template <bool kKeepNormals, bool kDistance>
HFSD_SIMD_CLONES void kernelRow(const float* const* X, const float* const* Y, const float* const* Z,
                                const float* const* Rg, int c0, int c1, int left_off, int right_off, const Rot& R,
                                float* __restrict nz_out, float* __restrict zt_out, float* __restrict n3_out,
                                float* __restrict dist_out) {
  const float *__restrict x0 = X[0], *__restrict x1 = X[1], *__restrict x2 = X[2];
  const float *__restrict y0 = Y[0], *__restrict y1 = Y[1], *__restrict y2 = Y[2];
  const float *__restrict z0 = Z[0], *__restrict z1 = Z[1], *__restrict z2 = Z[2];
  const float *__restrict g0 = Rg[0], *__restrict g1 = Rg[1], *__restrict g2 = Rg[2];
  for (int c = c0; c < c1; ++c) {
    const int l = c + left_off, r = c + right_off;
    // d/du (Scharr x): differences along the row, then [3 10 3] down the column.
    const float ax = (x1[r] - x1[l]) * 10.0F + ((x0[r] - x0[l]) + (x2[r] - x2[l])) * 3.0F;
    const float ay = (y1[r] - y1[l]) * 10.0F + ((y0[r] - y0[l]) + (y2[r] - y2[l])) * 3.0F;
    const float az = (z1[r] - z1[l]) * 10.0F + ((z0[r] - z0[l]) + (z2[r] - z2[l])) * 3.0F;
    // d/dv (Scharr y): [3 10 3] along the row, then the difference down the column.
    const float bx = (x2[c] * 10.0F + (x2[l] + x2[r]) * 3.0F) - (x0[c] * 10.0F + (x0[l] + x0[r]) * 3.0F);
    const float by = (y2[c] * 10.0F + (y2[l] + y2[r]) * 3.0F) - (y0[c] * 10.0F + (y0[l] + y0[r]) * 3.0F);
    const float bz = (z2[c] * 10.0F + (z2[l] + z2[r]) * 3.0F) - (z0[c] * 10.0F + (z0[l] + z0[r]) * 3.0F);
    // Eq. 5: cross product, normalised.
    const float nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
    const float len2 = nx * nx + ny * ny + nz * nz;
    const float gmin = std::min(std::min(std::min(g0[l], g0[c]), std::min(g0[r], g1[l])),
                                std::min(std::min(g1[c], g1[r]), std::min(std::min(g2[l], g2[c]), g2[r])));
    // Masks by arithmetic, not branches, so the loop vectorises: a valid range is >= 1e-30,
    // so min(range * 1e30, 1) is 1 for a complete stencil and 0 otherwise.
    const float gmax = std::max(std::max(std::max(g0[l], g0[c]), std::max(g0[r], g1[l])),
                                std::max(std::max(g1[c], g1[r]), std::max(std::max(g2[l], g2[c]), g2[r])));
    const float ok = std::min(gmin * 1e30F, 1.0F);
    const float inv = ok / std::sqrt(std::max(len2, 1e-30F));
    const float ux = nx * inv, uy = ny * inv, uz = nz * inv;
    const float nzt = R.r20 * ux + R.r21 * uy + R.r22 * uz;
    // A stencil across a depth jump mixes surfaces: its normal means nothing (0, "not up").
    const float trusted = gmax <= R.coherence * gmin ? nzt : 0.0F;
    nz_out[c] = ok > 0.5F ? trusted : std::numeric_limits<float>::quiet_NaN();  // NaN: no normal
    zt_out[c] = std::min(g1[c] * 1e30F, 1.0F) * (R.r20 * x1[c] + R.r21 * y1[c] + R.r22 * z1[c] + R.tz);
    if (kDistance) {  // horizontal distance in the target frame, -1 where invalid
      const float xt = R.r00 * x1[c] + R.r01 * y1[c] + R.r02 * z1[c] + R.tx;
      const float yt = R.r10 * x1[c] + R.r11 * y1[c] + R.r12 * z1[c] + R.ty;
      dist_out[c] = g1[c] > 0.0F ? std::sqrt(xt * xt + yt * yt) : -1.0F;
    }
    if (kKeepNormals) {
      n3_out[3 * c + 0] = R.r00 * ux + R.r01 * uy + R.r02 * uz;
      n3_out[3 * c + 1] = R.r10 * ux + R.r11 * uy + R.r12 * uz;
      n3_out[3 * c + 2] = nzt;
    }
  }
}

// has_normal of columns [c0, c1): the whole 3x3 stencil is valid (bytes are 255 or 0).
void stencilValidRow(const std::uint8_t* const* V, int c0, int c1, int left_off, int right_off,
                     std::uint8_t* __restrict has_out) {
  const std::uint8_t *__restrict v0 = V[0], *__restrict v1 = V[1], *__restrict v2 = V[2];
  for (int c = c0; c < c1; ++c) {
    const int l = c + left_off, r = c + right_off;
    has_out[c] = v0[l] & v0[c] & v0[r] & v1[l] & v1[c] & v1[r] & v2[l] & v2[c] & v2[r];
  }
}

}  // namespace

void computeNormalsInTarget(const RangeImage& image, const Eigen::Isometry3f& sensor_to_target, cv::Mat& normal_z,
                            cv::Mat& has_normal, cv::Mat& z_target, cv::Mat* normals, float max_range_ratio,
                            cv::Mat* horizontal_distance, int threads) {
  const int rows = image.rows(), cols = image.cols();
  for (const cv::Mat* m : {&image.y, &image.z, &image.range, &image.valid}) {
    if (m->rows != rows || m->cols != cols || !m->isContinuous()) {
      throw InvalidInput("range image planes x, y, z, range and valid must be continuous and of one size");
    }
  }
  normal_z.create(rows, cols, CV_32F);
  has_normal.create(rows, cols, CV_8U);
  z_target.create(rows, cols, CV_32F);
  if (normals) normals->create(rows, cols, CV_32FC3);
  if (horizontal_distance) horizontal_distance->create(rows, cols, CV_32F);
  const Eigen::Matrix3f& M = sensor_to_target.linear();
  const Eigen::Vector3f& t = sensor_to_target.translation();
  const Rot R{M(0, 0), M(0, 1), M(0, 2), M(1, 0), M(1, 1), M(1, 2), M(2, 0), M(2, 1), M(2, 2), t.x(), t.y(), t.z(),
              max_range_ratio > 0.0F ? max_range_ratio : std::numeric_limits<float>::infinity()};
  forBands(rows, threads, [&](int r_begin, int r_end) {
  for (int r = r_begin; r < r_end; ++r) {
    const int rr[3] = {std::max(r - 1, 0), r, std::min(r + 1, rows - 1)};  // rows replicate
    const float *X[3], *Y[3], *Z[3], *G[3];
    const std::uint8_t* V[3];
    for (int k = 0; k < 3; ++k) {
      X[k] = image.x.ptr<float>(rr[k]);
      Y[k] = image.y.ptr<float>(rr[k]);
      Z[k] = image.z.ptr<float>(rr[k]);
      G[k] = image.range.ptr<float>(rr[k]);
      V[k] = image.valid.ptr<std::uint8_t>(rr[k]);
    }
    float* nz = normal_z.ptr<float>(r);
    std::uint8_t* has = has_normal.ptr<std::uint8_t>(r);
    float* zt = z_target.ptr<float>(r);
    float* n3 = normals ? normals->ptr<float>(r) : nullptr;
    float* dist = horizontal_distance ? horizontal_distance->ptr<float>(r) : nullptr;
    const auto run = n3 ? (dist ? kernelRow<true, true> : kernelRow<true, false>)
                        : (dist ? kernelRow<false, true> : kernelRow<false, false>);
    if (cols == 1) {
      run(X, Y, Z, G, 0, 1, 0, 0, R, nz, zt, n3, dist);
      stencilValidRow(V, 0, 1, 0, 0, has);
      continue;
    }
    // The seam wraps: column 0's left neighbour is w - 1, column w - 1's right is 0.
    run(X, Y, Z, G, 0, 1, cols - 1, 1, R, nz, zt, n3, dist);
    run(X, Y, Z, G, 1, cols - 1, -1, 1, R, nz, zt, n3, dist);
    run(X, Y, Z, G, cols - 1, cols, -1, 1 - cols, R, nz, zt, n3, dist);
    stencilValidRow(V, 0, 1, cols - 1, 1, has);
    stencilValidRow(V, 1, cols - 1, -1, 1, has);
    stencilValidRow(V, cols - 1, cols, -1, 1 - cols, has);
  }
  });
}

}  // namespace hfsd
