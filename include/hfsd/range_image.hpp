// Range image I_xyz and the paper's spherical projection (K matrix, Methods A).
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "hfsd/cloud_view.hpp"
#include "hfsd/params.hpp"

namespace hfsd {

/// The paper's projection model u = K [phi, theta, 1]^T:
///   u = phi / delta_phi + c_phi,   v = theta / delta_theta + c_theta
/// with phi = atan2(y, x) the azimuth and theta = asin(z / r) the inclination from the
/// xy-plane. delta_phi = -2 pi / w and c_phi = w / 2 put azimuth 0 (straight ahead, +x) in the
/// middle column and let azimuth grow to the left of the image (+y is column < w/2);
/// delta_theta = -(fov_up - fov_down) / h and c_theta = fov_up / (fov_up - fov_down) * h
/// put fov_up on the top edge of row 0.
class SphericalProjection {
 public:
  explicit SphericalProjection(const SensorModel& model);

  /// Whether this projection is the one of `model` (same rows, columns, field of view, table).
  bool sameModel(const SensorModel& m) const {
    return m.rows == model_.rows && m.cols == model_.cols && m.fov_up_deg == model_.fov_up_deg &&
           m.fov_down_deg == model_.fov_down_deg && m.beam_elevation_deg == model_.beam_elevation_deg;
  }

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  float deltaPhi() const { return delta_phi_; }
  float deltaTheta() const { return delta_theta_; }
  float cPhi() const { return c_phi_; }
  float cTheta() const { return c_theta_; }

  /// Continuous image coordinates of a direction (pixel centres at k + 0.5).
  void anglesToImage(float phi, float theta, float& u, float& v) const {
    u = phi / delta_phi_ + c_phi_;
    v = theta / delta_theta_ + c_theta_;
  }
  /// Angles of the centre of pixel (row, col); with a beam table theta is the row's beam.
  void pixelToAngles(int row, int col, float& phi, float& theta) const {
    phi = (static_cast<float>(col) + 0.5F - c_phi_) * delta_phi_;
    theta = beams_.empty() ? (static_cast<float>(row) + 0.5F - c_theta_) * delta_theta_
                           : beams_[static_cast<std::size_t>(row)];
  }
  /// Whether the rows are the beams of SensorModel::beam_elevation_deg (it has `rows` entries).
  bool beamTable() const { return !beams_.empty(); }
  /// The row of an inclination (radians): the K matrix's row clamped to the image, or with a
  /// beam table the row of the nearest beam (a lookup table over the inclination, built once,
  /// corrected against the borders between beams: exact).
  int rowOfInclination(float theta) const;
  /// With a beam table: the inclinations (radians) halfway between neighbouring beams, falling
  /// (rows - 1 of them); empty otherwise.
  const std::vector<float>& rowBorders() const { return borders_; }
  /// Pixel of a point; rows outside the field of view are clamped to the first/last
  /// row, the azimuth wraps. Returns false for a point at the origin or a non-finite one.
  bool project(float x, float y, float z, int& row, int& col) const;

 private:
  SensorModel model_;
  int rows_, cols_;
  float delta_phi_, delta_theta_, c_phi_, c_theta_;
  std::vector<float> beams_, borders_;  ///< radians, falling; empty without a beam table
  std::vector<std::uint16_t> lut_;      ///< row at the top of each inclination bin (beam table only)
  float lut_lo_ = 0.0F, lut_inv_w_ = 0.0F;
};

/// I_xyz of one cloud: the sensor-frame points as an image plus bookkeeping. The three
/// channels are kept as planes I_x, I_y, I_z (contiguous, so the stencils vectorise).
struct RangeImage {
  cv::Mat x, y, z;  ///< CV_32F each, sensor frame, zeros where invalid
  cv::Mat valid;    ///< CV_8U, 255 where a valid return is stored, 0 elsewhere
  cv::Mat range;    ///< CV_32F, Euclidean range of the stored point (0 where invalid)
  /// For every input point (in cloud order: row-major), the pixel index row*cols+col it
  /// landed on, or -1 when the point itself is invalid (NaN, Inf, 0,0,0, out of range).
  /// A valid point that lost the "nearest range wins" contest still maps to its pixel.
  std::vector<std::int32_t> point_pixel;
  /// Projected images only (CV_32S): the index of the point stored at each pixel, the
  /// nearest of those that landed there; defined where some point's point_pixel names the
  /// pixel. Not used for organized images (one point per pixel).
  cv::Mat pixel_point;
  /// Projected images only: how many valid points share a pixel with a nearer one (they take
  /// its label unless the detector decides otherwise; the detector keeps their list).
  std::size_t n_shared = 0;
  /// Projected and organized (not transposed) images of clouds with an intensity field, when
  /// the detector uses it (wantsIntensity): CV_32F, the intensity of the point stored at each
  /// pixel (defined where a point is stored). Empty otherwise.
  cv::Mat intensity;
  /// The projection of the last projected cloud, kept while the sensor model stays the same (a
  /// beam table's lookup is built once, not per cloud).
  std::optional<SphericalProjection> projection;
  bool projected = false;        ///< true when built by spherical projection
  bool rows_from_order = false;  ///< true when the rows came from the firing order
  bool rows_from_ring = false;   ///< true when the rows came from the cloud's ring field
  /// Projections with rows from the ring field: valid returns whose ring is no image row
  /// (>= rows, negative, not a whole number, NaN); they are invalid (point_pixel -1).
  std::size_t bad_rings = 0;
  /// Organized and not transposed: point i is pixel i (point_pixel[i] is i, or -1 where the
  /// point is invalid), so per-pixel results are the per-point ones as they are.
  bool identity = false;

  int rows() const { return x.rows; }
  int cols() const { return x.cols; }
  /// I_xyz as one CV_32FC3 image (a copy; for display and tests).
  cv::Mat xyz() const;
};

/// True for a return the sensor reports as "no return" or a range outside the limits.
inline bool isValidReturn(float x, float y, float z, float min_range, float max_range, float& r) {
  const float r2 = x * x + y * y + z * z;
  if (!(r2 > 0.0F && r2 < 3.0e38F)) return false;  // zero (no return), NaN or Inf
  r = std::sqrt(r2);
  return r >= min_range && r <= max_range;
}

/// Whether buildRangeImage fills RangeImage::intensity: a cloud with an intensity field
/// (projected, or organized and not transposed), method local with the surface class's
/// intensity cue on.
bool wantsIntensity(const CloudView& cloud, const Params& params);

/// Builds the range image: organized clouds as they are (or transposed), unorganized
/// ones through SphericalProjection with nearest range winning per pixel.
/// `out` buffers are reused when their size fits (and, per thread, the list of the points that
/// share a pixel). Throws InvalidInput on a bad cloud.
void buildRangeImage(const CloudView& cloud, const Params& params, RangeImage& out);

}  // namespace hfsd
