#include "hfsd/range_image.hpp"

#include <cmath>
#include <algorithm>
#include <cstring>
#include <limits>

namespace hfsd {

namespace {
constexpr float kPi = 3.14159265358979323846F;
constexpr float kDeg = kPi / 180.0F;
}  // namespace

SphericalProjection::SphericalProjection(const SensorModel& m) : rows_(m.rows), cols_(m.cols) {
  const float fov_up = m.fov_up_deg * kDeg;
  const float fov = (m.fov_up_deg - m.fov_down_deg) * kDeg;
  delta_phi_ = -2.0F * kPi / static_cast<float>(cols_);
  c_phi_ = 0.5F * static_cast<float>(cols_);
  delta_theta_ = -fov / static_cast<float>(rows_);
  c_theta_ = fov_up / fov * static_cast<float>(rows_);
}

bool SphericalProjection::project(float x, float y, float z, int& row, int& col) const {
  const float r = std::sqrt(x * x + y * y + z * z);
  if (!(r > 0.0F)) return false;
  float u, v;
  anglesToImage(std::atan2(y, x), std::asin(z / r), u, v);
  col = static_cast<int>(std::floor(u));
  if (col >= cols_) col -= cols_;  // phi == -pi lands on column w: wrap
  if (col < 0) col += cols_;
  row = static_cast<int>(std::floor(v));
  if (row < 0) row = 0;
  if (row >= rows_) row = rows_ - 1;
  return true;
}

cv::Mat RangeImage::xyz() const {
  cv::Mat out;
  if (x.empty()) return out;
  const cv::Mat planes[3] = {x, y, z};
  cv::merge(planes, 3, out);
  return out;
}

namespace {

// atan2 with |error| < 2e-5 rad (odd minimax polynomial on [0, 1] plus octant folding).
// Callers re-evaluate std::atan2 where the result is this close to a pixel border, so the
// pixel is the one the exact formula gives.
inline float fastAtan2(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float mx = std::max(ax, ay), mn = std::min(ax, ay);
  const float a = mx > 0.0F ? mn / mx : 0.0F;
  const float s = a * a;
  float r = ((((-0.0117212F * s + 0.05265332F) * s - 0.11643287F) * s + 0.19354346F) * s - 0.33262347F) * s * a +
            0.99997726F * a;
  if (ay > ax) r = 1.57079637F - r;
  if (x < 0.0F) r = 3.14159274F - r;
  return y < 0.0F ? -r : r;
}
constexpr float kFastAtanMaxErr = 2.0e-5F;

// Reads x, y, z of one point: a fast path for the common float32 "x y z" run.
struct Reader {
  const CloudView& c;
  bool packed_f32;
  explicit Reader(const CloudView& cloud)
      : c(cloud),
        packed_f32(cloud.x.type == FieldType::Float32 && cloud.y.type == FieldType::Float32 &&
                   cloud.z.type == FieldType::Float32 && cloud.y.offset == cloud.x.offset + 4 &&
                   cloud.z.offset == cloud.x.offset + 8) {}
  void operator()(const std::uint8_t* pt, float& x, float& y, float& z) const {
    if (packed_f32) {
      float v[3];
      std::memcpy(v, pt + c.x.offset, sizeof v);
      x = v[0];
      y = v[1];
      z = v[2];
    } else {
      x = readField(pt, c.x);
      y = readField(pt, c.y);
      z = readField(pt, c.z);
    }
  }
};

// Column (and inclination row) of a projected point, identical to SphericalProjection::project
// but with the exact functions evaluated only near pixel borders.
struct FastProjector {
  const SphericalProjection& p;
  float inv_dphi, inv_dtheta, guard_u, guard_v;
  explicit FastProjector(const SphericalProjection& proj)
      : p(proj),
        inv_dphi(1.0F / proj.deltaPhi()),
        inv_dtheta(1.0F / proj.deltaTheta()),
        guard_u(4.0F * kFastAtanMaxErr * std::abs(inv_dphi) + 1e-4F),
        guard_v(4.0F * kFastAtanMaxErr * std::abs(inv_dtheta) + 1e-4F) {}

  static bool nearBorder(float u, float guard) { return std::abs(u - std::nearbyint(u)) < guard; }

  int col(float x, float y) const {
    float u = fastAtan2(y, x) * inv_dphi + p.cPhi();
    if (nearBorder(u, guard_u)) u = std::atan2(y, x) / p.deltaPhi() + p.cPhi();
    int c = static_cast<int>(std::floor(u));
    if (c >= p.cols()) c -= p.cols();
    if (c < 0) c += p.cols();
    return c;
  }
  int row(float x, float y, float z, float r) const {
    float v = fastAtan2(z, std::sqrt(x * x + y * y)) * inv_dtheta + p.cTheta();
    if (nearBorder(v, guard_v)) v = std::asin(z / r) / p.deltaTheta() + p.cTheta();
    int rr = static_cast<int>(std::floor(v));
    if (rr < 0) rr = 0;
    if (rr >= p.rows()) rr = p.rows() - 1;
    return rr;
  }
};

void allocate(RangeImage& out, int rows, int cols) {
  for (cv::Mat* m : {&out.x, &out.y, &out.z, &out.range}) {
    m->create(rows, cols, CV_32F);
    m->setTo(cv::Scalar::all(0));
  }
  out.valid.create(rows, cols, CV_8U);
  out.valid.setTo(cv::Scalar::all(0));
}

// Spherical projection of every point; rows from the firing order when `use_order`.
// Returns false (image incomplete) when the firing order gives more rings than rows.
bool project(const CloudView& cloud, const Params& params, bool use_order, int& rings, RangeImage& out) {
  const SphericalProjection proj(params.sensor);
  const FastProjector fast(proj);
  const Reader read(cloud);
  const int rows = proj.rows(), cols = proj.cols();
  float* X = out.x.ptr<float>();
  float* Y = out.y.ptr<float>();
  float* Z = out.z.ptr<float>();
  float* range = out.range.ptr<float>();
  std::uint8_t* valid = out.valid.ptr<std::uint8_t>();
  std::int32_t* pixel = out.point_pixel.data();

  int ring = 0;
  bool have_prev = false;
  float prev_x = 0.0F, prev_y = 0.0F;
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    const std::uint8_t* pt = cloud.point(r, 0);
    for (std::uint32_t c = 0; c < cloud.width; ++c, ++i, pt += cloud.point_step) {
      float x, y, z, rng;
      read(pt, x, y, z);
      if (!isValidReturn(x, y, z, params.min_range, params.max_range, rng)) {
        pixel[i] = -1;
        continue;
      }
      int row;
      if (use_order) {
        // A new ring starts where the sweep crosses straight ahead (+x) from right to left.
        if (have_prev && prev_y < 0.0F && y >= 0.0F && prev_x > 0.0F && x > 0.0F) {
          if (++ring >= rows) return false;
        }
        prev_x = x;
        prev_y = y;
        have_prev = true;
        row = ring;
      } else {
        row = fast.row(x, y, z, rng);
      }
      const int pix = row * cols + fast.col(x, y);
      pixel[i] = pix;
      if (valid[pix] && range[pix] <= rng) continue;  // nearest range wins (Methods A)
      X[pix] = x;
      Y[pix] = y;
      Z[pix] = z;
      range[pix] = rng;
      valid[pix] = 255;
    }
  }
  rings = have_prev ? ring + 1 : 0;
  return true;
}

void copyOrganized(const CloudView& cloud, const Params& params, RangeImage& out) {
  const Reader read(cloud);
  const int cols = out.cols();
  float* X = out.x.ptr<float>();
  float* Y = out.y.ptr<float>();
  float* Z = out.z.ptr<float>();
  float* range = out.range.ptr<float>();
  std::uint8_t* valid = out.valid.ptr<std::uint8_t>();
  std::int32_t* pixel = out.point_pixel.data();
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    const std::uint8_t* pt = cloud.point(r, 0);
    for (std::uint32_t c = 0; c < cloud.width; ++c, ++i, pt += cloud.point_step) {
      float x, y, z, rng;
      read(pt, x, y, z);
      if (!isValidReturn(x, y, z, params.min_range, params.max_range, rng)) {
        pixel[i] = -1;
        continue;
      }
      const int pix = params.organized_transposed ? static_cast<int>(c) * cols + static_cast<int>(r)
                                                  : static_cast<int>(i);
      X[pix] = x;
      Y[pix] = y;
      Z[pix] = z;
      range[pix] = rng;
      valid[pix] = 255;
      pixel[i] = pix;
    }
  }
}

}  // namespace

void buildRangeImage(const CloudView& cloud, const Params& params, RangeImage& out) {
  validateCloud(cloud);
  const bool organized_input = cloud.height > 1;
  bool spherical = false;
  switch (params.projection) {
    case ProjectionMode::Auto: spherical = !organized_input; break;
    case ProjectionMode::Spherical: spherical = true; break;
    case ProjectionMode::Organized:
      if (!organized_input) {
        throw InvalidInput("projection 'organized' needs an organized cloud, got height 1 (width " +
                           std::to_string(cloud.width) + ")");
      }
      break;
  }
  out.point_pixel.resize(cloud.size());
  out.projected = spherical;
  out.rows_from_order = false;

  if (!spherical) {
    const bool t = params.organized_transposed;
    allocate(out, static_cast<int>(t ? cloud.width : cloud.height), static_cast<int>(t ? cloud.height : cloud.width));
    copyOrganized(cloud, params, out);
    return;
  }

  allocate(out, params.sensor.rows, params.sensor.cols);
  if (params.row_source != RowSource::Inclination) {
    int rings = 0;
    const bool fits = project(cloud, params, /*use_order=*/true, rings, out);
    if (fits && rings == params.sensor.rows) {
      out.rows_from_order = true;
      return;
    }
    if (params.row_source == RowSource::FiringOrder) {
      throw InvalidInput("row_source 'firing_order': the point order gives " +
                         (fits ? std::to_string(rings) : std::string("more than ") + std::to_string(params.sensor.rows)) +
                         " rings, the image has " + std::to_string(params.sensor.rows) + " rows");
    }
    allocate(out, params.sensor.rows, params.sensor.cols);  // not in firing order: start again
  }
  int rings = 0;
  project(cloud, params, /*use_order=*/false, rings, out);
}

}  // namespace hfsd
