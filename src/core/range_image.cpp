#include "hfsd/range_image.hpp"
#include "simd.hpp"
#include "bands.hpp"
#include "shared_points.hpp"

#include <cmath>
#include <algorithm>
#include <cstring>
#include <limits>

namespace hfsd {

namespace {
constexpr float kPi = 3.14159265358979323846F;
constexpr float kDeg = kPi / 180.0F;

// theta = asin(z / r). Rounding can make |z| / r exceed 1 for a point straight up or down
// (r is computed from rounded squares): that is +-90 degrees, not NaN.
inline float inclination(float z, float r) { return std::asin(std::min(1.0F, std::max(-1.0F, z / r))); }

// The sensor's rows are the beams of its table.
inline bool hasBeamTable(const SensorModel& m) {
  return !m.beam_elevation_deg.empty() && static_cast<int>(m.beam_elevation_deg.size()) == m.rows;
}

// floor(v) clamped to the rows [0, rows - 1], without converting a float that an int cannot
// hold (undefined behaviour; NaN goes to row 0).
inline int clampedRow(float v, int rows) {
  if (!(v >= 0.0F)) return 0;
  if (v >= static_cast<float>(rows)) return rows - 1;
  return static_cast<int>(v);
}
}  // namespace

SphericalProjection::SphericalProjection(const SensorModel& m) : model_(m), rows_(m.rows), cols_(m.cols) {
  const float fov_up = m.fov_up_deg * kDeg;
  const float fov = (m.fov_up_deg - m.fov_down_deg) * kDeg;
  delta_phi_ = -2.0F * kPi / static_cast<float>(cols_);
  c_phi_ = 0.5F * static_cast<float>(cols_);
  delta_theta_ = -fov / static_cast<float>(rows_);
  c_theta_ = fov_up / fov * static_cast<float>(rows_);
  // A beam table (one elevation per row, descending: checkParams) replaces the uniform rows.
  if (!m.beam_elevation_deg.empty() && static_cast<int>(m.beam_elevation_deg.size()) == rows_) {
    beams_.reserve(m.beam_elevation_deg.size());
    for (float e : m.beam_elevation_deg) beams_.push_back(e * kDeg);
    borders_.reserve(beams_.size() - 1);
    for (std::size_t i = 0; i + 1 < beams_.size(); ++i) borders_.push_back(0.5F * (beams_[i] + beams_[i + 1]));
    // A lookup table over the inclination: bins of half the smallest gap between borders (at
    // most 65536 bins), each holding the row at its top; rowOfInclination corrects the guess.
    if (!borders_.empty()) {
      const float hi = borders_.front(), lo = borders_.back();
      float gap = hi - lo;
      for (std::size_t i = 0; i + 1 < borders_.size(); ++i) gap = std::min(gap, borders_[i] - borders_[i + 1]);
      float w = 0.5F * gap;
      const float span = hi - lo + 2.0F * w;
      if (!(w > 0.0F) || span / w > 65535.0F) w = span / 65535.0F;
      if (!(w > 0.0F)) w = 1.0F;  // one border: any width
      lut_lo_ = lo - w;
      lut_inv_w_ = 1.0F / w;
      const auto bins = static_cast<std::size_t>(std::ceil(span / w)) + 1;
      lut_.resize(bins);
      for (std::size_t k = 0; k < bins; ++k) {
        const float top = lut_lo_ + static_cast<float>(k + 1) * w;
        lut_[k] = static_cast<std::uint16_t>(
            std::lower_bound(borders_.begin(), borders_.end(), top, [](float b, float t) { return b > t; }) -
            borders_.begin());
      }
    }
  }
}

int SphericalProjection::rowOfInclination(float theta) const {
  if (beams_.empty()) return clampedRow(theta / delta_theta_ + c_theta_, rows_);
  // The nearest beam: the number of borders above theta (they fall). The bin's row is a guess
  // that the two loops make exact (a step or none: a bin holds at most one border).
  if (std::isnan(theta) || borders_.empty()) return 0;
  const float u = (theta - lut_lo_) * lut_inv_w_;
  const std::size_t last = lut_.size() - 1;
  const std::size_t k = !(u >= 0.0F) ? 0 : u >= static_cast<float>(last) ? last : static_cast<std::size_t>(u);
  int r = lut_[k];
  const int n = static_cast<int>(borders_.size());
  while (r > 0 && !(borders_[static_cast<std::size_t>(r - 1)] > theta)) --r;
  while (r < n && borders_[static_cast<std::size_t>(r)] > theta) ++r;
  return r;
}

bool SphericalProjection::project(float x, float y, float z, int& row, int& col) const {
  const float r = std::sqrt(x * x + y * y + z * z);
  if (!(r > 0.0F) || !std::isfinite(r)) return false;
  float u, v;
  const float theta = inclination(z, r);
  anglesToImage(std::atan2(y, x), theta, u, v);
  col = static_cast<int>(std::floor(u));
  if (col >= cols_) col -= cols_;  // phi == -pi lands on column w: wrap
  if (col < 0) col += cols_;
  row = beams_.empty() ? clampedRow(v, rows_) : rowOfInclination(theta);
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

// atan2 within 4.8e-7 rad of std::atan2 (measured over the circle: 7e7 points, the folds
// included): an odd polynomial of degree 15 on [0, 1] (least squares with Lawson weights,
// 1.3e-7 rad in float arithmetic) plus octant folding, whose float roundings near pi are most
// of the error. Callers re-evaluate std::atan2 where the result is this close to a pixel
// border, so the pixel is the one the exact formula gives; the closer the polynomial, the
// fewer points take that path (degree 11, 1.9e-6 rad, sent 1.1 % of a KITTI scan there).
inline float fastAtan2(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float mx = std::max(ax, ay), mn = std::min(ax, ay);
  const float a = mx > 0.0F ? mn / mx : 0.0F;
  const float s = a * a;
  float r =
      ((((((-0.00405456517F * s + 0.0218629554F) * s - 0.0559123329F) * s + 0.0964219876F) * s - 0.139086307F) * s +
        0.199465661F) *
           s -
       0.333298608F) *
          s * a +
      0.999999336F * a;
  if (ay > ax) r = 1.57079637F - r;
  if (x < 0.0F) r = 3.14159274F - r;
  return y < 0.0F ? -r : r;
}
constexpr float kFastAtanMaxErr = 1.0e-6F;  // twice the measured maximum

// x, y, z of n consecutive points `kStep` bytes apart, float32 at byte offsets 0, 4, 8 of
// `s`: a fixed stride lets the loads vectorise (memcpy: any alignment, no aliasing).
template <std::uint32_t kStep>
HFSD_SIMD_CLONES void gatherFixed(const std::uint8_t* __restrict s, int n, float* __restrict x, float* __restrict y,
                                  float* __restrict z) {
  for (int k = 0; k < n; ++k) {
    std::memcpy(x + k, s + static_cast<std::size_t>(k) * kStep, 4);
    std::memcpy(y + k, s + static_cast<std::size_t>(k) * kStep + 4, 4);
    std::memcpy(z + k, s + static_cast<std::size_t>(k) * kStep + 8, 4);
  }
}

#if defined(HFSD_AVX512)  // simd.hpp's x86 paths
// x, y, z of the first n - n % 8 of n points `kStep` bytes apart, as gatherFixed, eight at a
// time: each point's first 16 bytes (x, y, z and the next float, inside the point as
// kStep >= 16) are one load, and two rounds of shuffles transpose them into x, y and z. A
// compiler turns gatherFixed's strided loads into one scalar load and insert per value, so
// this reads the cloud in a third of the instructions. Each step also asks for the cache
// lines kPrefetchAhead bytes on (a prefetch never faults, also past the cloud's end): with
// the cloud out of cache, the hardware prefetcher alone leaves the loop waiting on memory.
// Returns how many points it did.
constexpr std::size_t kPrefetchAhead = 4096;

template <std::uint32_t kStep>
HFSD_AVX2_TARGET int gatherTransposed(const std::uint8_t* __restrict s, int n, float* __restrict x, float* __restrict y,
                                      float* __restrict z, float* __restrict w) {
  int k = 0;
  for (; k + 8 <= n; k += 8) {
    const std::uint8_t* p = s + static_cast<std::size_t>(k) * kStep;
    for (std::uint32_t line = 0; line < 8 * kStep; line += 64) __builtin_prefetch(p + kPrefetchAhead + line, 0, 2);
    __m256 vx, vy, vz, vw;
    detail::loadXyzw8<kStep>(p, vx, vy, vz, vw);
    _mm256_storeu_ps(x + k, vx);
    _mm256_storeu_ps(y + k, vy);
    _mm256_storeu_ps(z + k, vz);
    if (w != nullptr) _mm256_storeu_ps(w + k, vw);
  }
  return k;
}
#define HFSD_TRANSPOSED_GATHER 1
#endif

// n points `kStep` bytes apart: transposed eight at a time where the CPU has AVX2 and a
// point's 16 bytes from x on lie inside it, the rest one by one. The same values either way.
// `w` (or nullptr): the float after z of the points the transposed loads read. Returns how
// many points have their w.
template <std::uint32_t kStep>
int gatherRun(const std::uint8_t* s, std::uint32_t x_offset, int n, float* x, float* y, float* z, float* w) {
  int k = 0;
#if defined(HFSD_TRANSPOSED_GATHER)
  if constexpr (kStep >= 16) {
    if (x_offset + 16 <= kStep && detail::haveAvx2()) k = gatherTransposed<kStep>(s, n, x, y, z, w);
  }
#endif
  (void)x_offset;
  const int with_w = w != nullptr ? k : 0;
  if (k < n) gatherFixed<kStep>(s + static_cast<std::size_t>(k) * kStep, n - k, x + k, y + k, z + k);
  return with_w;
}

// Reads x, y, z of one point, or of a run of points of one cloud row: fast paths for the
// common float32 "x y z" run and the usual point sizes.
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
  // n consecutive points of one cloud row, the first at `pt`; with `in`, their intensities.
  void run(const std::uint8_t* pt, int n, float* x, float* y, float* z, float* in = nullptr) const {
    int done = 0;  // points whose intensity is in `in`
    if (packed_f32) {
      const std::uint8_t* s = pt + c.x.offset;
      const std::uint32_t o = c.x.offset;
      // The intensity right after z (KITTI) comes with the transposed loads.
      float* w = in != nullptr && c.intensity.type == FieldType::Float32 && c.intensity.offset == o + 12 ? in : nullptr;
      bool fixed = true;
      switch (c.point_step) {
        case 12: gatherRun<12>(s, o, n, x, y, z, nullptr); break;
        case 16: done = gatherRun<16>(s, o, n, x, y, z, w); break;  // KITTI, PointXYZI-style
        case 32: done = gatherRun<32>(s, o, n, x, y, z, w); break;  // PCL's padded points
        case 48: done = gatherRun<48>(s, o, n, x, y, z, w); break;  // ouster-ros
        default: fixed = false; break;
      }
      if (fixed) {
        if (in != nullptr && done < n)
          intensities(pt + static_cast<std::size_t>(done) * c.point_step, n - done, in + done);
        return;
      }
    }
    for (int k = 0; k < n; ++k, pt += c.point_step) (*this)(pt, x[k], y[k], z[k]);
    if (in != nullptr) intensities(pt - static_cast<std::size_t>(n) * c.point_step, n, in);
  }
  void intensities(const std::uint8_t* pt, int n, float* in) const;
};

// n intensities of consecutive points `step` bytes apart, the first at `pt` (a float32 field
// read as floats at a fixed step where it can, so the loop vectorises).
template <std::uint32_t kStep>
HFSD_SIMD_CLONES void intensityRunFixed(const std::uint8_t* __restrict pt, int n, float* __restrict in) {
  for (int k = 0; k < n; ++k) std::memcpy(in + k, pt + static_cast<std::size_t>(k) * kStep, sizeof(float));
}

void Reader::intensities(const std::uint8_t* pt, int n, float* in) const {
  if (c.intensity.type == FieldType::Float32) {
    const std::uint8_t* s = pt + c.intensity.offset;
    switch (c.point_step) {
      case 16: intensityRunFixed<16>(s, n, in); return;
      case 32: intensityRunFixed<32>(s, n, in); return;
      case 48: intensityRunFixed<48>(s, n, in); return;
      default: break;
    }
  }
  for (int k = 0; k < n; ++k, pt += c.point_step) in[k] = readField(pt, c.intensity);
}

// Column (and inclination row) of a projected point, identical to SphericalProjection::project
// but with the exact functions evaluated only near pixel borders.
struct FastProjector {
  const SphericalProjection& p;
  float inv_dphi, inv_dtheta, guard_u, guard_v, guard_theta;
  explicit FastProjector(const SphericalProjection& proj)
      : p(proj),
        inv_dphi(1.0F / proj.deltaPhi()),
        inv_dtheta(1.0F / proj.deltaTheta()),
        guard_u(4.0F * kFastAtanMaxErr * std::abs(inv_dphi) + 5e-4F),
        guard_v(4.0F * kFastAtanMaxErr * std::abs(inv_dtheta) + 5e-4F),
        guard_theta(4.0F * kFastAtanMaxErr + 1e-6F) {}

  // The exact formulas of SphericalProjection::project, for points near a pixel border.
  int colExact(float x, float y) const {
    const float u = std::atan2(y, x) / p.deltaPhi() + p.cPhi();
    int c = static_cast<int>(std::floor(u));
    if (c >= p.cols()) c -= p.cols();
    if (c < 0) c += p.cols();
    return c;
  }
  int rowExact(float z, float r) const {
    if (p.beamTable()) return p.rowOfInclination(inclination(z, r));
    return clampedRow(inclination(z, r) / p.deltaTheta() + p.cTheta(), p.rows());
  }
};

// Bytes 0x7F make the float 3.39e38: the squared range of a pixel no point landed on yet.
constexpr float kEmpty = 3.0e38F;

// Sizes the planes. `projecting`: clear x, y, z and mark every pixel empty for the
// nearest-range contest (memset, not Mat::setTo: setTo allocates a temporary every call).
void allocate(RangeImage& out, int rows, int cols, bool projecting) {
  for (cv::Mat* m : {&out.x, &out.y, &out.z, &out.range, &out.valid})
    m->create(rows, cols, m == &out.valid ? CV_8U : CV_32F);
  // The winner of a pixel is written with its point (every pixel a point maps to has one).
  if (projecting) out.pixel_point.create(rows, cols, CV_32S);
  // Only the range plane: x, y, z of the pixels no point lands on are zeroed afterwards
  // (finishProjection), while the lines are in cache from the scatter.
  if (projecting) std::memset(out.range.data, 0x7F, out.range.total() * out.range.elemSize());
}

// The projection runs in blocks: the per-point maths (range, validity, fast atan2, pixel
// border test) is branch-free over small contiguous arrays so it vectorises; the scatter
// into the image (nearest range wins) stays scalar.
constexpr int kBlock = 256;

struct Block {
  float x[kBlock], y[kBlock], z[kBlock], r2[kBlock], in[kBlock], theta[kBlock];
  std::int32_t ok[kBlock], col[kBlock], row[kBlock], exact_u[kBlock], exact_v[kBlock];
};

struct BlockParams {
  float min2, max2, inv_dphi, c_phi, guard_u, inv_dtheta, c_theta, guard_v;
  std::int32_t cols, rows;
};

template <bool kRowsFromInclination>
HFSD_SIMD_CLONES void blockMaths(Block& b, int n, const BlockParams& q) {
  for (int i = 0; i < n; ++i) {
    const float r2 = b.x[i] * b.x[i] + b.y[i] * b.y[i] + b.z[i] * b.z[i];
    const bool ok = (r2 > 0.0F) & (r2 < 3.0e38F) & (r2 >= q.min2) & (r2 <= q.max2);
    b.r2[i] = r2;
    b.ok[i] = ok ? 1 : 0;
    const float x = ok ? b.x[i] : 1.0F, y = ok ? b.y[i] : 0.0F, z = ok ? b.z[i] : 0.0F;  // no NaN below
    const float u = fastAtan2(y, x) * q.inv_dphi + q.c_phi;
    const int iu = static_cast<int>(u);  // u is within [0, cols] up to the atan2 error
    const float fu = u - static_cast<float>(iu);
    b.col[i] = iu >= q.cols ? iu - q.cols : iu;  // used only where exact_u is 0
    b.exact_u[i] = ((u < q.guard_u) | (fu < q.guard_u) | (fu > 1.0F - q.guard_u)) ? 1 : 0;
    if (kRowsFromInclination) {
      const float v = fastAtan2(z, std::sqrt(x * x + y * y)) * q.inv_dtheta + q.c_theta;
      const float vc = std::min(1.0e9F, std::max(0.0F, v));  // int-convertible (NaN: 0)
      const float fv = vc - static_cast<float>(static_cast<int>(vc));
      b.exact_v[i] = ((v >= 1.0F - q.guard_v) & ((fv < q.guard_v) | (fv > 1.0F - q.guard_v))) ? 1 : 0;
      // clampedRow(v): NaN and v < 0 are row 0 (vc = 0), v >= rows the last row.
      b.row[i] = std::min(static_cast<int>(std::min(vc, static_cast<float>(q.rows))), q.rows - 1);
    }
  }
}

// Whether every point of a block is valid.
HFSD_SIMD_CLONES bool allValid(const Block& b, int n) {
  std::int32_t all = 1;
  for (int i = 0; i < n; ++i) all &= b.ok[i];
  return all != 0;
}

// Ring starts of a block whose points are all valid (flags into `start`): the sweep crosses
// straight ahead (+x) from right to left between the previous point and this one. Returns
// whether the block has any.
HFSD_SIMD_CLONES bool ringStarts(const Block& b, int n, float prev_x, float prev_y, std::int32_t* __restrict start) {
  std::int32_t any = (prev_y < 0.0F) & (b.y[0] >= 0.0F) & (prev_x > 0.0F) & (b.x[0] > 0.0F);
  start[0] = any;
  for (int i = 1; i < n; ++i) {
    const std::int32_t s = (b.y[i - 1] < 0.0F) & (b.y[i] >= 0.0F) & (b.x[i - 1] > 0.0F) & (b.x[i] > 0.0F);
    start[i] = s;
    any |= s;
  }
  return any != 0;
}

// Pixel index of each point of a block: -1 for an invalid point, -2 where the exact
// formulas must decide (near a pixel border).
template <bool kExactRows>
HFSD_SIMD_CLONES void blockPixels(const Block& b, int n, std::int32_t cols, std::int32_t* __restrict pixel) {
  for (int i = 0; i < n; ++i) {
    const std::int32_t exact = kExactRows ? (b.exact_u[i] | b.exact_v[i]) : b.exact_u[i];
    pixel[i] = !b.ok[i] ? -1 : exact ? -2 : b.row[i] * cols + b.col[i];
  }
}

// The row of each of n consecutive points of one cloud row (the first at `pt`) from its ring
// field, -1 where the ring is no row: not finite, negative, not a whole number or >= rows.
// `up`: ring 0 is the lowest beam (velodyne_pointcloud), so row = rows - 1 - ring; else ring 0
// is the highest (Hesai's channel 1, Ouster), row = ring.
void ringRows(const CloudView& c, const std::uint8_t* pt, int n, int rows, bool up, std::int32_t* row) {
  for (int k = 0; k < n; ++k, pt += c.point_step) {
    const double v = readFieldDouble(pt, c.ring);
    const bool ok = v >= 0.0 && v < static_cast<double>(rows) && v == std::floor(v);  // NaN fails v >= 0
    const int r = ok ? static_cast<int>(v) : -1;
    row[k] = !ok ? -1 : up ? rows - 1 - r : r;
  }
}

// The fast inclination of each point of a block (vectorised; invalid points: 0).
HFSD_SIMD_CLONES void inclinations(const Block& b, int n, float* __restrict theta) {
  for (int i = 0; i < n; ++i) {
    const bool ok = b.ok[i] != 0;
    const float x = ok ? b.x[i] : 1.0F, y = ok ? b.y[i] : 0.0F, z = ok ? b.z[i] : 0.0F;
    theta[i] = fastAtan2(z, std::sqrt(x * x + y * y));
  }
}

// Rows of a block from the beam table: the nearest beam of the fast inclination, with the
// exact formula deciding near a border between two beams (b.exact_v).
void tableRows(Block& b, int n, const SphericalProjection& proj, float guard) {
  const std::vector<float>& borders = proj.rowBorders();
  const int last = proj.rows() - 1;
  float* const theta_of = b.theta;
  inclinations(b, n, theta_of);
  for (int i = 0; i < n; ++i) {
    const float theta = theta_of[i];
    const int r = proj.rowOfInclination(theta);
    b.row[i] = r;
    const bool near_up = r > 0 && borders[static_cast<std::size_t>(r - 1)] - theta < guard;
    const bool near_down = r < last && theta - borders[static_cast<std::size_t>(r)] < guard;
    b.exact_v[i] = (near_up || near_down) ? 1 : 0;
  }
}

// Where the rows of a projection come from.
enum class Rows {
  Uniform,  ///< the K matrix's inclination rows
  Table,    ///< the nearest beam of the sensor's beam table
  Order,    ///< the ring index recovered from the point order
  Ring,     ///< the cloud's ring field (RingOrder says which way it counts)
};

// Spherical projection of every point, rows as `kRows` says; with `kIntensity` the stored
// point's intensity goes to out.intensity. `ring_up`: with Rows::Ring, ring 0 is the lowest
// beam (the last row); points whose ring is no row are invalid (counted in out.bad_rings).
// Returns false (image incomplete) when the firing order gives more rings than rows.
// The range plane holds squared ranges (kEmpty where no point is) until finishProjection().
template <Rows kRows, bool kIntensity>
bool project(const CloudView& cloud, const Params& params, int& rings, RangeImage& out,
             std::vector<detail::SharedPoint>& shared, bool ring_up = false) {
  constexpr bool kUseOrder = kRows == Rows::Order;
  constexpr bool kExactRows = kRows == Rows::Uniform || kRows == Rows::Table;
  const SphericalProjection& proj = *out.projection;  // set by buildRangeImage
  const FastProjector fast(proj);
  const Reader read(cloud);
  const int rows = proj.rows(), cols = proj.cols();
  float* X = out.x.ptr<float>();
  float* Y = out.y.ptr<float>();
  float* Z = out.z.ptr<float>();
  float* R2 = out.range.ptr<float>();
  std::int32_t* W = out.pixel_point.ptr<std::int32_t>();
  float* INT = kIntensity ? out.intensity.ptr<float>() : nullptr;
  // The shared points' list grows as needed (about a tenth of a KITTI scan; a point adds at
  // most one entry) and never shrinks.
  detail::SharedPoint* S = shared.data();
  std::size_t n_shared = 0;
  std::int32_t* pixel = out.point_pixel.data();
  const BlockParams q{params.min_range * params.min_range,
                      params.max_range * params.max_range,
                      fast.inv_dphi,
                      proj.cPhi(),
                      fast.guard_u,
                      fast.inv_dtheta,
                      proj.cTheta(),
                      fast.guard_v,
                      cols,
                      rows};

  Block b;
  std::size_t bad_rings = 0;
  int ring = 0;
  bool have_prev = false;
  // The previous valid point; y = 1 makes the first point no ring start.
  float prev_x = 0.0F, prev_y = 1.0F;
  const std::size_t n_points = cloud.size();
  const std::uint8_t* row_base = cloud.data;
  std::uint32_t col_in_row = 0;
  for (std::size_t first = 0; first < n_points; first += kBlock) {
    const int n = static_cast<int>(std::min<std::size_t>(kBlock, n_points - first));
    if (shared.size() < n_shared + static_cast<std::size_t>(n)) {  // room for the whole block
      shared.resize(std::max<std::size_t>(2 * shared.size(), n_shared + 4096));
      S = shared.data();
    }
    for (int k = 0; k < n;) {  // gather the block, a cloud row at a time (row_step honoured)
      const int m =
          static_cast<int>(std::min<std::uint32_t>(static_cast<std::uint32_t>(n - k), cloud.width - col_in_row));
      read.run(row_base + static_cast<std::size_t>(col_in_row) * cloud.point_step, m, b.x + k, b.y + k, b.z + k,
               kIntensity ? b.in + k : nullptr);
      if (kRows == Rows::Ring)
        ringRows(cloud, row_base + static_cast<std::size_t>(col_in_row) * cloud.point_step, m, rows, ring_up,
                 b.row + k);
      k += m;
      col_in_row += static_cast<std::uint32_t>(m);
      if (col_in_row == cloud.width) {
        col_in_row = 0;
        row_base += cloud.row_step;
      }
    }
    blockMaths<kRows == Rows::Uniform>(b, n, q);
    if (kRows == Rows::Table) tableRows(b, n, proj, fast.guard_theta);
    if (kRows == Rows::Ring) {
      for (int k = 0; k < n; ++k) {  // a point without a usable ring is invalid
        const bool bad = b.ok[k] != 0 && b.row[k] < 0;
        bad_rings += bad ? 1 : 0;
        b.ok[k] = bad ? 0 : b.ok[k];
      }
    }
    if (kUseOrder && allValid(b, n)) {
      // A new ring starts where the sweep crosses straight ahead (+x) from right to left,
      // between two valid points: here every point's predecessor is valid, so the starts are
      // one vector pass, and a block seldom holds one (64 rings in 500 blocks of a scan).
      if (ringStarts(b, n, prev_x, prev_y, b.row)) {
        for (int k = 0; k < n; ++k) b.row[k] = ring += b.row[k];
      } else {
        std::fill(b.row, b.row + n, ring);
      }
      prev_x = b.x[n - 1];
      prev_y = b.y[n - 1];
      have_prev = true;
      if (ring >= rows) return false;  // before any of these points is written
    } else if (kUseOrder) {
      // The same with invalid points in the block: they keep the previous valid point.
      for (int k = 0; k < n; ++k) {
        const bool ok = b.ok[k] != 0;
        const float x = b.x[k], y = b.y[k];
        ring += static_cast<int>(ok & (prev_y < 0.0F) & (y >= 0.0F) & (prev_x > 0.0F) & (x > 0.0F));
        b.row[k] = ring;
        prev_x = ok ? x : prev_x;
        prev_y = ok ? y : prev_y;
        have_prev |= ok;
      }
      if (ring >= rows) return false;  // before any of these points is written
    }
    std::int32_t* const pix = pixel + first;
    blockPixels<kExactRows>(b, n, cols, pix);
    for (int k = 0; k < n; ++k) {
      std::int32_t p = pix[k];
      if (p < 0) {  // rare: invalid, or the exact formulas are needed
        if (p == -1) continue;
        // Too close to a pixel border for the fast formulas.
        const int col = b.exact_u[k] ? fast.colExact(b.x[k], b.y[k]) : b.col[k];
        const int row = kExactRows && b.exact_v[k] ? fast.rowExact(b.z[k], std::sqrt(b.r2[k])) : b.row[k];
        p = row * cols + col;
        pix[k] = p;
      }
      // Nearest range wins (Methods A); empty pixels hold kEmpty. A branch, taken for most
      // points: masked store addresses measured slower (every store then waits for the
      // compare, and the next point's load for the stores).
      // A point that does not keep the pixel (it arrived farther, or a nearer one displaced it)
      // goes on the list of shared points, with its coordinates.
      const float r2 = b.r2[k];
      const std::int32_t index = static_cast<std::int32_t>(first) + k;  // a validated cloud has < 2^31 points
      if (r2 < R2[p]) {
        if (R2[p] < kEmpty) S[n_shared++] = {W[p], X[p], Y[p], Z[p]};
        X[p] = b.x[k];
        Y[p] = b.y[k];
        Z[p] = b.z[k];
        R2[p] = r2;
        W[p] = index;
        if (kIntensity) INT[p] = b.in[k];
      } else {
        S[n_shared++] = {index, b.x[k], b.y[k], b.z[k]};
      }
    }
  }
  rings = have_prev ? ring + 1 : 0;
  out.n_shared = n_shared;
  out.bad_rings = bad_rings;
  return true;
}

// After the projection: squared ranges to ranges, empty pixels (kEmpty) to 0 (x, y, z as
// well), and the validity mask. Vectorised.
HFSD_SIMD_CLONES void finishPixels(float* __restrict X, float* __restrict Y, float* __restrict Z, float* __restrict R,
                                   std::uint8_t* __restrict V, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const bool hit = R[i] < kEmpty;
    R[i] = hit ? std::sqrt(R[i]) : 0.0F;
    X[i] = hit ? X[i] : 0.0F;
    Y[i] = hit ? Y[i] : 0.0F;
    Z[i] = hit ? Z[i] : 0.0F;
    V[i] = hit ? 255 : 0;  // a hit's range is > 0: it passed r2 > 0
  }
}

void finishProjection(RangeImage& out, int threads) {
  forBands(out.rows(), threads, [&out](int r0, int r1) {
    const std::size_t n = static_cast<std::size_t>(r1 - r0) * static_cast<std::size_t>(out.cols());
    finishPixels(out.x.ptr<float>(r0), out.y.ptr<float>(r0), out.z.ptr<float>(r0), out.range.ptr<float>(r0),
                 out.valid.ptr<std::uint8_t>(r0), n);
  });
}

// Validity and range of n pixels of one image row from the points' x, y, z (xi, yi, zi):
// x, y, z (zeroed where invalid) into X, Y, Z, the range into R, 255 / 0 into V, the point's
// pixel index or -1 into `pixel`. Branch-free, so it vectorises.
HFSD_SIMD_CLONES void finishRow(const float* __restrict xi, const float* __restrict yi, const float* __restrict zi,
                                float* __restrict X, float* __restrict Y, float* __restrict Z, float* __restrict R,
                                std::uint8_t* __restrict V, std::int32_t* __restrict pixel, int n,
                                std::int32_t first_pixel, float min2, float max2) {
  for (int c = 0; c < n; ++c) {
    const float x = xi[c], y = yi[c], z = zi[c];
    const float r2 = x * x + y * y + z * z;
    const bool ok = (r2 > 0.0F) & (r2 < 3.0e38F) & (r2 >= min2) & (r2 <= max2);
    X[c] = ok ? x : 0.0F;
    Y[c] = ok ? y : 0.0F;
    Z[c] = ok ? z : 0.0F;
    R[c] = ok ? std::sqrt(r2) : 0.0F;  // > 0 where ok: r2 > 0
    V[c] = ok ? 255 : 0;
    pixel[c] = ok ? first_pixel + c : -1;
  }
}

constexpr int kCopyChunk = 512;

void copyOrganized(const CloudView& cloud, const Params& params, RangeImage& out) {
  const Reader read(cloud);
  const int cols = out.cols();
  float* X = out.x.ptr<float>();
  float* Y = out.y.ptr<float>();
  float* Z = out.z.ptr<float>();
  float* range = out.range.ptr<float>();
  std::uint8_t* valid = out.valid.ptr<std::uint8_t>();
  std::int32_t* pixel = out.point_pixel.data();
  float* INT = out.intensity.empty() ? nullptr : out.intensity.ptr<float>();
  if (!params.organized_transposed) {
    // Every cloud row is an image row: gathered and finished (one vector pass) kCopyChunk
    // points at a time through buffers that stay in L1, so every plane is written once.
    const float min2 = params.min_range * params.min_range, max2 = params.max_range * params.max_range;
    const int width = static_cast<int>(cloud.width);
    forBands(static_cast<int>(cloud.height), params.threads, [&](int r0, int r1) {
      alignas(64) float tx[kCopyChunk], ty[kCopyChunk], tz[kCopyChunk];
      for (int r = r0; r < r1; ++r) {
        const std::uint8_t* src = cloud.point(static_cast<std::uint32_t>(r), 0);
        for (int c0 = 0; c0 < width; c0 += kCopyChunk) {
          const int m = std::min(kCopyChunk, width - c0);
          const std::size_t o =
              static_cast<std::size_t>(r) * static_cast<std::size_t>(width) + static_cast<std::size_t>(c0);
          read.run(src + static_cast<std::size_t>(c0) * cloud.point_step, m, tx, ty, tz,
                   INT != nullptr ? INT + o : nullptr);
          finishRow(tx, ty, tz, X + o, Y + o, Z + o, range + o, valid + o, pixel + o, m, static_cast<std::int32_t>(o),
                    min2, max2);
        }
      }
    });
    return;
  }
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    const std::uint8_t* pt = cloud.point(r, 0);
    for (std::uint32_t c = 0; c < cloud.width; ++c, ++i, pt += cloud.point_step) {
      float x, y, z, rng;
      read(pt, x, y, z);
      const int pix = static_cast<int>(c) * cols + static_cast<int>(r);
      const bool ok = isValidReturn(x, y, z, params.min_range, params.max_range, rng);
      X[pix] = ok ? x : 0.0F;
      Y[pix] = ok ? y : 0.0F;
      Z[pix] = ok ? z : 0.0F;
      range[pix] = ok ? rng : 0.0F;
      valid[pix] = ok ? 255 : 0;
      pixel[i] = ok ? pix : -1;
    }
  }
}

// The ring values of a cloud: how many valid returns have a ring that is no image row, and
// which way the rings count: `up` when the mean inclination of the lowest ring is below that
// of the highest (velodyne_pointcloud: ring 0 is the lowest beam); Hesai and Ouster count from
// the top. One ring only (or none): up.
struct RingSurvey {
  std::size_t bad = 0;
  bool up = true;
};

RingSurvey surveyRings(const CloudView& c, const Params& params) {
  RingSurvey s;
  const int rows = params.sensor.rows;
  // The lowest and the highest ring seen so far, with their inclination sums (no allocation).
  int lo = rows, hi = -1;
  double sum_lo = 0.0, sum_hi = 0.0;
  std::size_t n_lo = 0, n_hi = 0;
  const Reader read(c);
  for (std::uint32_t r = 0; r < c.height; ++r) {
    const std::uint8_t* pt = c.point(r, 0);
    for (std::uint32_t k = 0; k < c.width; ++k, pt += c.point_step) {
      float x, y, z, range;
      read(pt, x, y, z);
      if (!isValidReturn(x, y, z, params.min_range, params.max_range, range)) continue;
      const double v = readFieldDouble(pt, c.ring);
      if (!(v >= 0.0 && v < static_cast<double>(rows) && v == std::floor(v))) {
        ++s.bad;
        continue;
      }
      const int ring = static_cast<int>(v);
      const double incl = static_cast<double>(z / range);
      if (ring < lo) {
        lo = ring;
        sum_lo = 0.0;
        n_lo = 0;
      }
      if (ring > hi) {
        hi = ring;
        sum_hi = 0.0;
        n_hi = 0;
      }
      if (ring == lo) {
        sum_lo += incl;
        ++n_lo;
      }
      if (ring == hi) {
        sum_hi += incl;
        ++n_hi;
      }
    }
  }
  if (n_lo > 0 && n_hi > 0 && lo != hi) s.up = sum_lo / static_cast<double>(n_lo) < sum_hi / static_cast<double>(n_hi);
  return s;
}

}  // namespace

bool wantsIntensity(const CloudView& cloud, const Params& params) {
  return cloud.intensity.present && params.method == Method::Local && params.terrain_class &&
         params.terrain_intensity_power > 0;
}

void buildRangeImage(const CloudView& cloud, const Params& params, RangeImage& out) {
  thread_local std::vector<detail::SharedPoint> shared;  // kept: no allocation per cloud once grown
  detail::buildRangeImage(cloud, params, out, shared);
}

void detail::buildRangeImage(const CloudView& cloud, const Params& params, RangeImage& out,
                             std::vector<SharedPoint>& shared) {
  validateCloud(cloud);
  if (cloud.size() > static_cast<std::size_t>(params.max_points)) {
    throw InvalidInput("cloud of " + std::to_string(cloud.width) + " x " + std::to_string(cloud.height) + " = " +
                       std::to_string(cloud.size()) + " points exceeds max_points " +
                       std::to_string(params.max_points));
  }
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
  out.n_shared = 0;
  out.projected = spherical;
  out.rows_from_order = false;
  out.rows_from_ring = false;
  out.bad_rings = 0;
  out.identity = !spherical && !params.organized_transposed;

  if (!spherical) {
    const bool t = params.organized_transposed;
    // Every pixel is written: no clearing.
    allocate(out, static_cast<int>(t ? cloud.width : cloud.height), static_cast<int>(t ? cloud.height : cloud.width),
             false);
    // The intensities as for a projection, taken with the points' x, y, z (not transposed).
    if (!t && wantsIntensity(cloud, params)) {
      out.intensity.create(out.rows(), out.cols(), CV_32F);
    } else {
      out.intensity.release();
    }
    copyOrganized(cloud, params, out);
    return;
  }

  allocate(out, params.sensor.rows, params.sensor.cols, true);
  if (!out.projection || !out.projection->sameModel(params.sensor)) out.projection.emplace(params.sensor);
  // The surface class's intensity cue reads the stored points' intensities: taken here, where
  // each point is read anyway, instead of gathered from the cloud later.
  const bool intensity = wantsIntensity(cloud, params);
  if (intensity) {
    out.intensity.create(params.sensor.rows, params.sensor.cols, CV_32F);
  } else {
    out.intensity.release();
  }
  const auto run = [&](Rows mode, int& rings, bool up) {
    switch (mode) {
      case Rows::Order:
        return intensity ? project<Rows::Order, true>(cloud, params, rings, out, shared)
                         : project<Rows::Order, false>(cloud, params, rings, out, shared);
      case Rows::Ring:
        return intensity ? project<Rows::Ring, true>(cloud, params, rings, out, shared, up)
                         : project<Rows::Ring, false>(cloud, params, rings, out, shared, up);
      case Rows::Table:
        return intensity ? project<Rows::Table, true>(cloud, params, rings, out, shared)
                         : project<Rows::Table, false>(cloud, params, rings, out, shared);
      case Rows::Uniform: break;
    }
    return intensity ? project<Rows::Uniform, true>(cloud, params, rings, out, shared)
                     : project<Rows::Uniform, false>(cloud, params, rings, out, shared);
  };
  // The ring field: used by row_source ring, and by auto when every point's ring is a row.
  if (params.row_source == RowSource::Ring || (params.row_source == RowSource::Auto && cloud.ring.present)) {
    if (!cloud.ring.present) {
      throw InvalidInput("row_source 'ring': the cloud has no ring field");
    }
    const RingSurvey survey = surveyRings(cloud, params);
    if (params.row_source == RowSource::Ring || survey.bad == 0) {
      int rings = 0;
      run(Rows::Ring, rings, survey.up);
      out.rows_from_ring = true;
      finishProjection(out, params.threads);
      return;
    }
  }
  if (params.row_source == RowSource::FiringOrder || params.row_source == RowSource::Auto) {
    int rings = 0;
    const bool fits = run(Rows::Order, rings, false);
    if (fits && rings == params.sensor.rows) {
      out.rows_from_order = true;
      finishProjection(out, params.threads);
      return;
    }
    if (params.row_source == RowSource::FiringOrder) {
      throw InvalidInput(
          "row_source 'firing_order': the point order gives " +
          (fits ? std::to_string(rings) : std::string("more than ") + std::to_string(params.sensor.rows)) +
          " rings, the image has " + std::to_string(params.sensor.rows) + " rows");
    }
    allocate(out, params.sensor.rows, params.sensor.cols, true);  // not in firing order: start again
  }
  int rings = 0;
  run(hasBeamTable(params.sensor) ? Rows::Table : Rows::Uniform, rings, false);
  out.bad_rings = 0;
  finishProjection(out, params.threads);
}

}  // namespace hfsd
