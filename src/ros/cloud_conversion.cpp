#include "ros/cloud_conversion.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <sstream>

#include <sensor_msgs/PointField.h>

#include "hfsd/free_space_detector.hpp"
#include "core/simd.hpp"  // haveAvx2, loadXyzw8 (header-only)

namespace hfsd {
namespace ros_conversion {

using sensor_msgs::PointField;

std::string printable(const std::string& name, std::size_t max_bytes) {
  static const char* const hex = "0123456789abcdef";
  std::string out;
  const std::size_t n = std::min(name.size(), max_bytes);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(name[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  if (name.size() > max_bytes) out += "...(" + std::to_string(name.size()) + " bytes)";
  return out;
}

std::string datatypeName(std::uint8_t datatype) {
  switch (datatype) {
    case PointField::INT8: return "INT8";
    case PointField::UINT8: return "UINT8";
    case PointField::INT16: return "INT16";
    case PointField::UINT16: return "UINT16";
    case PointField::INT32: return "INT32";
    case PointField::UINT32: return "UINT32";
    case PointField::FLOAT32: return "FLOAT32";
    case PointField::FLOAT64: return "FLOAT64";
    default: return "unknown (" + std::to_string(static_cast<int>(datatype)) + ")";
  }
}

sensor_msgs::PointField pointField(const std::string& name, std::uint32_t offset, std::uint8_t datatype) {
  sensor_msgs::PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = datatype;
  f.count = 1;
  return f;
}

std::uint32_t datatypeSize(std::uint8_t datatype) {
  switch (datatype) {
    case PointField::INT8:
    case PointField::UINT8: return 1;
    case PointField::INT16:
    case PointField::UINT16: return 2;
    case PointField::INT32:
    case PointField::UINT32:
    case PointField::FLOAT32: return 4;
    case PointField::FLOAT64: return 8;
    default: return 0;
  }
}

namespace {

constexpr std::size_t kListedFields = 16;  // a "missing" error lists at most this many fields

// Parses the field list into x/y/z layouts; returns "" or the first problem found. Field
// names from the wire are quoted printable().
std::string parseFields(const sensor_msgs::PointCloud2& msg, CloudView& view) {
  const char* names[3] = {"x", "y", "z"};
  FieldLayout* layouts[3] = {&view.x, &view.y, &view.z};
  for (const PointField& f : msg.fields) {
    const std::uint32_t size = datatypeSize(f.datatype);
    if (size == 0) {
      return "field '" + printable(f.name) + "' has " + datatypeName(f.datatype) + " datatype";
    }
    // Every field must lie inside the point: outputs copy whole points and promise the
    // input's field list, so a field hanging over the end would describe bytes we do not have.
    const std::uint64_t end = static_cast<std::uint64_t>(f.offset) + static_cast<std::uint64_t>(size) * f.count;
    if (end > msg.point_step) {
      std::ostringstream s;
      s << "field '" << printable(f.name) << "' at offset " << f.offset << " (" << f.count << " x " << size
        << " bytes) does not fit in point_step " << msg.point_step;
      return s.str();
    }
    // The beam index (velodyne_pointcloud, Hesai, Ouster drivers): the first "ring" field.
    if (f.name == "ring" && f.count == 1 && !view.ring.present && fieldTypeOfDatatype(f.datatype, view.ring.type)) {
      view.ring.offset = f.offset;
      view.ring.present = true;
    }
    for (int k = 0; k < 3; ++k) {
      if (f.name != names[k]) continue;
      if (layouts[k]->present) {
        std::ostringstream s;
        s << "field '" << f.name << "' appears twice (offsets " << layouts[k]->offset << " and " << f.offset << ")";
        return s.str();
      }
      if (f.count != 1) {
        return "field '" + f.name + "' has count " + std::to_string(f.count) + ", 1 needed";
      }
      if (f.datatype != PointField::FLOAT32 && f.datatype != PointField::FLOAT64) {
        return "field '" + f.name + "' has datatype " + datatypeName(f.datatype) + ", FLOAT32 or FLOAT64 needed";
      }
      layouts[k]->offset = f.offset;
      layouts[k]->type = f.datatype == PointField::FLOAT64 ? FieldType::Float64 : FieldType::Float32;
      layouts[k]->present = true;
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (layouts[k]->present) continue;
    std::string have;
    std::size_t listed = 0;
    for (const PointField& f : msg.fields) {
      if (listed == kListedFields) {
        have += " ... (" + std::to_string(msg.fields.size()) + " fields)";
        break;
      }
      have += (have.empty() ? "" : " ") + printable(f.name);
      ++listed;
    }
    return std::string("field '") + names[k] + "' missing (fields: " + (have.empty() ? "none" : have) + ")";
  }
  return {};
}

CloudView unchecked(const sensor_msgs::PointCloud2& msg) {
  CloudView v;
  v.data = msg.data.data();
  v.data_size = msg.data.size();
  v.width = msg.width;
  v.height = msg.height;
  v.point_step = msg.point_step;
  v.row_step = msg.row_step;
  v.is_bigendian = msg.is_bigendian != 0;
  return v;
}

std::string check(const sensor_msgs::PointCloud2& msg, CloudView& view) {
  view = unchecked(msg);
  std::string e = parseFields(msg, view);
  if (e.empty()) e = checkCloud(view);
  return e;
}

void writeCoordinate(std::uint8_t* pt, const FieldLayout& f, double v) {
  if (f.type == FieldType::Float32) {
    const float fv = static_cast<float>(v);
    std::memcpy(pt + f.offset, &fv, sizeof fv);
  } else {
    std::memcpy(pt + f.offset, &v, sizeof v);
  }
}

double readCoordinate(const std::uint8_t* pt, const FieldLayout& f) { return readFieldDouble(pt, f); }

void prepareOutput(const sensor_msgs::PointCloud2& in, const OutputOptions& o, std::size_t n_members,
                   sensor_msgs::PointCloud2& out) {
  out.header = in.header;
  if (!o.frame_id.empty()) out.header.frame_id = o.frame_id;
  out.fields = in.fields;
  out.is_bigendian = in.is_bigendian;
  out.point_step = in.point_step;
  if (o.organized) {
    out.height = in.height;
    out.width = in.width;
    out.is_dense = false;
  } else {
    out.height = 1;
    out.width = static_cast<std::uint32_t>(n_members);
    out.is_dense = true;
  }
  out.row_step = out.width * out.point_step;
  // Every byte is written by the caller. A recycled message of about the size already has the
  // bytes (only growth is zero-filled once); a fresh one is zero-filled once here.
  out.data.resize(static_cast<std::size_t>(out.row_step) * out.height);
}

#if defined(HFSD_AVX512)  // simd.hpp's x86 paths
// One output coordinate of eight points: ((e0 x + e1 y) + e2 z) + t, the scalar loop's order.
HFSD_AVX2_TARGET inline __m256 mapRow(__m256 e0, __m256 e1, __m256 e2, __m256 t, __m256 x, __m256 y, __m256 z) {
  return _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(e0, x), _mm256_mul_ps(e1, y)), _mm256_mul_ps(e2, z)),
                       t);
}

// The float map of PointMapper::apply on points `kStep` bytes apart whose 16 bytes from x on
// lie inside the point, eight at a time: each point's (x y z w) is one load, two rounds of
// shuffles give eight x, y and z, the map runs on them with the scalar loop's multiplies and
// adds in its order (no FMA: AVX2 alone does not contract them), so every value is the same
// bit for bit, and the inverse shuffles put (x' y' z' w) back. Returns how many points it did.
template <std::size_t kStep>
HFSD_AVX2_TARGET std::size_t mapEight(std::uint8_t* q, std::size_t count, const float* m) {
  static_assert(kStep >= 16, "a point's first 16 bytes are read and written");
  const __m256 r00 = _mm256_set1_ps(m[0]), r01 = _mm256_set1_ps(m[1]), r02 = _mm256_set1_ps(m[2]);
  const __m256 r10 = _mm256_set1_ps(m[3]), r11 = _mm256_set1_ps(m[4]), r12 = _mm256_set1_ps(m[5]);
  const __m256 r20 = _mm256_set1_ps(m[6]), r21 = _mm256_set1_ps(m[7]), r22 = _mm256_set1_ps(m[8]);
  const __m256 t0 = _mm256_set1_ps(m[9]), t1 = _mm256_set1_ps(m[10]), t2 = _mm256_set1_ps(m[11]);
  std::size_t k = 0;
  for (; k + 8 <= count; k += 8, q += 8 * kStep) {
    const auto at = [q](int i) { return reinterpret_cast<float*>(q + static_cast<std::size_t>(i) * kStep); };
    __m256 x, y, z, w;
    detail::loadXyzw8<kStep>(q, x, y, z, w);
    const __m256 xo = mapRow(r00, r01, r02, t0, x, y, z), yo = mapRow(r10, r11, r12, t1, x, y, z);
    const __m256 zo = mapRow(r20, r21, r22, t2, x, y, z);
    // Back: (x y z w) per point, points 0-3 in lane 0 and 4-7 in lane 1.
    const __m256 xy_lo = _mm256_unpacklo_ps(xo, yo);  // x0 y0 x1 y1 | x4 y4 x5 y5
    const __m256 xy_hi = _mm256_unpackhi_ps(xo, yo);  // x2 y2 x3 y3 | x6 y6 x7 y7
    const __m256 zw_lo = _mm256_unpacklo_ps(zo, w);   // z0 w0 z1 w1 | z4 w4 z5 w5
    const __m256 zw_hi = _mm256_unpackhi_ps(zo, w);
    const __m256 p0 = _mm256_shuffle_ps(xy_lo, zw_lo, 0x44);  // point 0 | point 4
    const __m256 p1 = _mm256_shuffle_ps(xy_lo, zw_lo, 0xEE);  // point 1 | point 5
    const __m256 p2 = _mm256_shuffle_ps(xy_hi, zw_hi, 0x44);
    const __m256 p3 = _mm256_shuffle_ps(xy_hi, zw_hi, 0xEE);
    _mm_storeu_ps(at(0), _mm256_castps256_ps128(p0));
    _mm_storeu_ps(at(1), _mm256_castps256_ps128(p1));
    _mm_storeu_ps(at(2), _mm256_castps256_ps128(p2));
    _mm_storeu_ps(at(3), _mm256_castps256_ps128(p3));
    _mm_storeu_ps(at(4), _mm256_extractf128_ps(p0, 1));
    _mm_storeu_ps(at(5), _mm256_extractf128_ps(p1, 1));
    _mm_storeu_ps(at(6), _mm256_extractf128_ps(p2, 1));
    _mm_storeu_ps(at(7), _mm256_extractf128_ps(p3, 1));
  }
  return k;
}
#endif

// x/y/z of `count` consecutive points at `p` (point_step apart), mapped in place by T. Float
// maths for the common float32 "x y z" run (the values are float anyway), double otherwise.
class PointMapper {
 public:
  PointMapper(const CloudView& view, const Eigen::Isometry3d& T)
      : view_(view),
        R_(T.linear()),
        t_(T.translation()),
        Rf_(R_.cast<float>()),
        tf_(t_.cast<float>()),
        packed_(view.x.type == FieldType::Float32 && view.y.type == FieldType::Float32 &&
                view.z.type == FieldType::Float32 && view.y.offset == view.x.offset + 4 &&
                view.z.offset == view.x.offset + 8) {}

  void apply(std::uint8_t* p, std::size_t count) const {
    const std::size_t step = view_.point_step;
    if (packed_) {
      // In locals: the stores through a byte pointer could alias the members (reloads).
      const float r00 = Rf_(0, 0), r01 = Rf_(0, 1), r02 = Rf_(0, 2), r10 = Rf_(1, 0), r11 = Rf_(1, 1);
      const float r12 = Rf_(1, 2), r20 = Rf_(2, 0), r21 = Rf_(2, 1), r22 = Rf_(2, 2);
      const float t0 = tf_[0], t1 = tf_[1], t2 = tf_[2];
      std::uint8_t* q = p + view_.x.offset;
#if defined(HFSD_AVX512)
      if (view_.x.offset + 16 <= step && detail::haveAvx2()) {
        const float m[12] = {r00, r01, r02, r10, r11, r12, r20, r21, r22, t0, t1, t2};
        std::size_t done = 0;
        switch (step) {  // the usual point sizes: KITTI / PointXYZI, PCL's padded points, ouster-ros
          case 16: done = mapEight<16>(q, count, m); break;
          case 32: done = mapEight<32>(q, count, m); break;
          case 48: done = mapEight<48>(q, count, m); break;
          default: break;
        }
        q += done * step;
        count -= done;
      }
#endif
      for (; count > 0; --count, q += step) {
        // Each float loaded and stored on its own: a 12-byte array through the stack made
        // GCC store three floats and load them back as 8 + 4 bytes, which stalls every point.
        float px, py, pz;
        std::memcpy(&px, q, 4);
        std::memcpy(&py, q + 4, 4);
        std::memcpy(&pz, q + 8, 4);
        const float x = r00 * px + r01 * py + r02 * pz + t0;
        const float y = r10 * px + r11 * py + r12 * pz + t1;
        const float z = r20 * px + r21 * py + r22 * pz + t2;
        std::memcpy(q, &x, 4);
        std::memcpy(q + 4, &y, 4);
        std::memcpy(q + 8, &z, 4);
      }
      return;
    }
    for (; count > 0; --count, p += step) {
      const Eigen::Vector3d q =
          R_ * Eigen::Vector3d(readCoordinate(p, view_.x), readCoordinate(p, view_.y), readCoordinate(p, view_.z)) + t_;
      writeCoordinate(p, view_.x, q.x());
      writeCoordinate(p, view_.y, q.y());
      writeCoordinate(p, view_.z, q.z());
    }
  }

 private:
  const CloudView& view_;
  Eigen::Matrix3d R_;
  Eigen::Vector3d t_;
  Eigen::Matrix3f Rf_;
  Eigen::Vector3f tf_;
  bool packed_;
};

// The first index in [c, n) whose label is not `cls` (n when none): eight labels a word.
inline std::uint32_t runEnd(const std::uint8_t* lab, std::uint32_t c, std::uint32_t n, std::uint8_t cls) {
#if defined(__GNUC__) && defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  const std::uint64_t all = 0x0101010101010101ULL * cls;
  for (; c + 8 <= n; c += 8) {
    std::uint64_t w;
    std::memcpy(&w, lab + c, sizeof w);
    const std::uint64_t diff = w ^ all;  // little-endian: byte i of the word is label c + i
    if (diff != 0) return c + static_cast<std::uint32_t>(__builtin_ctzll(diff) / 8);
  }
#endif
  while (c < n && lab[c] == cls) ++c;
  return c;
}

// Dense outputs in one pass over the labels: each run of consecutive points (within a row) of
// one class is one memcpy into each output it belongs to, mapped (`mapper`, may be null)
// while it is still in cache. `dst[k]` is where the next point of output k goes (null: not
// built): 0 ground (kGround and kTerrain), 1 obstacles, 2 drivable (kGround).
void copyRuns(const CloudView& view, const std::vector<std::uint8_t>& labels, std::uint8_t* dst[3],
              const PointMapper* mapper) {
  const std::size_t step = view.point_step;
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < view.height; ++r, i += view.width) {
    const std::uint8_t* row = view.point(r, 0);
    const std::uint8_t* lab = labels.data() + i;
    std::uint32_t c = 0;
    while (c < view.width) {
      const std::uint8_t cls = lab[c];
      const std::uint32_t begin = c;
      c = runEnd(lab, c + 1, view.width, cls);
      std::uint8_t** targets[2] = {nullptr, nullptr};
      if (cls == kGround) {
        targets[0] = &dst[0];
        targets[1] = &dst[2];
      } else if (cls == kTerrain) {
        targets[0] = &dst[0];
      } else if (cls == kObstacle) {
        targets[0] = &dst[1];
      }
      const std::size_t n = c - begin, bytes = n * step;
      for (std::uint8_t** t : targets) {
        if (!t || !*t) continue;
        std::memcpy(*t, row + begin * step, bytes);
        if (mapper) mapper->apply(*t, n);
        *t += bytes;
      }
    }
  }
}

}  // namespace

std::string checkCloudMsg(const sensor_msgs::PointCloud2& msg) {
  CloudView view;
  return check(msg, view);
}

namespace {

void describe(const io::PackedPoints& points, sensor_msgs::PointCloud2& out) {
  out.fields.clear();
  for (const io::PackedPoints::Field& f : points.fields) {
    sensor_msgs::PointField pf = pointField(f.name, f.offset, f.datatype);
    pf.count = f.count;
    out.fields.push_back(pf);
  }
  out.width = points.width;
  out.height = points.height;
  out.point_step = points.point_step;
  out.row_step = points.row_step;
  out.is_bigendian = points.is_bigendian;
  out.is_dense = false;  // no-returns may be in it
}

}  // namespace

void toCloudMsg(const io::PackedPoints& points, sensor_msgs::PointCloud2& out) {
  describe(points, out);
  out.data = points.bytes;
}

void toCloudMsg(io::PackedPoints&& points, sensor_msgs::PointCloud2& out) {
  describe(points, out);
  out.data = std::move(points.bytes);
}

CloudView viewOf(const sensor_msgs::PointCloud2& msg) {
  CloudView view;
  const std::string e = check(msg, view);
  if (!e.empty()) throw InvalidInput(e);
  return view;
}

void splitByLabel(const sensor_msgs::PointCloud2& in, const CloudView& view,
                  const std::vector<std::uint8_t>& point_labels, const OutputOptions& o,
                  sensor_msgs::PointCloud2* ground, sensor_msgs::PointCloud2* obstacles,
                  sensor_msgs::PointCloud2* drivable) {
  if (point_labels.size() != view.size()) {
    throw InvalidInput("point_labels has " + std::to_string(point_labels.size()) + " labels for a cloud of " +
                       std::to_string(view.size()) + " points");
  }
  if (!ground && !obstacles && !drivable) return;
  std::size_t n_paved = 0, n_terrain = 0, n_obstacle = 0;
  for (const std::uint8_t l : point_labels) {
    n_paved += l == kGround;
    n_terrain += l == kTerrain;
    n_obstacle += l == kObstacle;
  }
  if (ground) prepareOutput(in, o, n_paved + n_terrain, *ground);
  if (obstacles) prepareOutput(in, o, n_obstacle, *obstacles);
  if (drivable) prepareOutput(in, o, n_paved, *drivable);

  // With an identity transform the member points are plain byte copies.
  const bool transform = !o.sensor_to_output.matrix().isIdentity(0.0);
  if (!o.organized) {
    std::uint8_t* dst[3] = {ground ? ground->data.data() : nullptr, obstacles ? obstacles->data.data() : nullptr,
                            drivable ? drivable->data.data() : nullptr};
    const PointMapper mapper(view, o.sensor_to_output);
    copyRuns(view, point_labels, dst, transform ? &mapper : nullptr);
    return;
  }
  const Eigen::Matrix3d R = o.sensor_to_output.linear();
  const Eigen::Vector3d t = o.sensor_to_output.translation();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::uint32_t step = view.point_step;

  std::uint8_t* dst_ground = ground ? ground->data.data() : nullptr;
  std::uint8_t* dst_obstacle = obstacles ? obstacles->data.data() : nullptr;
  std::uint8_t* dst_drivable = drivable ? drivable->data.data() : nullptr;
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < view.height; ++r) {
    for (std::uint32_t c = 0; c < view.width; ++c, ++i) {
      const std::uint8_t* src = view.point(r, c);
      const std::uint8_t label = point_labels[i];
      // Organized: every point goes to every output; those it does not belong to get NaN x/y/z.
      const bool in_output[3] = {isGround(label), label == kObstacle, label == kGround};
      std::uint8_t** dsts[3] = {&dst_ground, &dst_obstacle, &dst_drivable};
      std::uint8_t* members[3] = {nullptr, nullptr, nullptr};
      for (int k = 0; k < 3; ++k) {
        std::uint8_t*& dst = *dsts[k];
        if (!dst) continue;
        std::memcpy(dst, src, step);
        if (in_output[k]) {
          members[k] = dst;
        } else {
          writeCoordinate(dst, view.x, nan);
          writeCoordinate(dst, view.y, nan);
          writeCoordinate(dst, view.z, nan);
        }
        dst += step;
      }
      if (transform && (members[0] || members[1] || members[2])) {
        const Eigen::Vector3d p(readCoordinate(src, view.x), readCoordinate(src, view.y), readCoordinate(src, view.z));
        const Eigen::Vector3d q = R * p + t;
        for (std::uint8_t* member : members) {
          if (!member) continue;
          writeCoordinate(member, view.x, q.x());
          writeCoordinate(member, view.y, q.y());
          writeCoordinate(member, view.z, q.z());
        }
      }
    }
  }
}

void clusterCloud(const sensor_msgs::PointCloud2& in, const CloudView& view,
                  const std::vector<std::int32_t>& point_cluster, const OutputOptions& o,
                  sensor_msgs::PointCloud2& out) {
  if (point_cluster.size() != view.size()) {
    throw InvalidInput("point_cluster has " + std::to_string(point_cluster.size()) + " ids for a cloud of " +
                       std::to_string(view.size()) + " points");
  }
  std::size_t n = 0;
  for (const std::int32_t id : point_cluster) n += id >= 0;
  out.header = in.header;
  if (!o.frame_id.empty()) out.header.frame_id = o.frame_id;
  out.fields.clear();
  for (const auto& f : in.fields) {
    if (f.name != "cluster") out.fields.push_back(f);
  }
  sensor_msgs::PointField cluster;
  cluster.name = "cluster";
  cluster.offset = (in.point_step + 3U) & ~3U;
  cluster.datatype = sensor_msgs::PointField::UINT32;
  cluster.count = 1;
  out.fields.push_back(cluster);
  out.is_bigendian = in.is_bigendian;
  out.point_step = cluster.offset + 4U;
  out.height = 1;
  out.width = static_cast<std::uint32_t>(n);
  out.is_dense = true;
  out.row_step = out.width * out.point_step;
  out.data.assign(static_cast<std::size_t>(out.row_step), 0);

  const bool transform = !o.sensor_to_output.matrix().isIdentity(0.0);
  const Eigen::Matrix3d R = o.sensor_to_output.linear();
  const Eigen::Vector3d t = o.sensor_to_output.translation();
  std::uint8_t* dst = out.data.data();
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < view.height; ++r) {
    for (std::uint32_t c = 0; c < view.width; ++c, ++i) {
      const std::int32_t id = point_cluster[i];
      if (id < 0) continue;
      const std::uint8_t* src = view.point(r, c);
      std::memcpy(dst, src, view.point_step);
      if (transform) {
        const Eigen::Vector3d p(readCoordinate(src, view.x), readCoordinate(src, view.y), readCoordinate(src, view.z));
        const Eigen::Vector3d q = R * p + t;
        writeCoordinate(dst, view.x, q.x());
        writeCoordinate(dst, view.y, q.y());
        writeCoordinate(dst, view.z, q.z());
      }
      const std::uint32_t u = static_cast<std::uint32_t>(id);
      std::memcpy(dst + cluster.offset, &u, sizeof u);
      dst += out.point_step;
    }
  }
}

void toImageMsg(const cv::Mat& image, const std_msgs::Header& header, sensor_msgs::Image& out) {
  out.header = header;
  switch (image.type()) {
    case CV_8UC1: out.encoding = "mono8"; break;
    case CV_8UC3: out.encoding = "rgb8"; break;
    case CV_32FC3: out.encoding = "32FC3"; break;
    case CV_32FC1: out.encoding = "32FC1"; break;
    default: throw InvalidInput("toImageMsg: unsupported OpenCV type " + std::to_string(image.type()));
  }
  out.height = static_cast<std::uint32_t>(image.rows);
  out.width = static_cast<std::uint32_t>(image.cols);
  out.is_bigendian = 0;
  const std::size_t row_bytes = static_cast<std::size_t>(image.cols) * image.elemSize();
  out.step = static_cast<std::uint32_t>(row_bytes);
  out.data.resize(row_bytes * static_cast<std::size_t>(image.rows));
  for (int r = 0; r < image.rows; ++r) {
    std::memcpy(out.data.data() + row_bytes * static_cast<std::size_t>(r), image.ptr(r), row_bytes);
  }
}

void labelsToColor(const cv::Mat& labels, cv::Mat& rgb) {
  rgb.create(labels.rows, labels.cols, CV_8UC3);
  for (int r = 0; r < labels.rows; ++r) {
    const auto* l = labels.ptr<std::uint8_t>(r);
    auto* p = rgb.ptr<cv::Vec3b>(r);
    for (int c = 0; c < labels.cols; ++c) {
      p[c] = l[c] == kGround     ? cv::Vec3b(0, 200, 0)
             : l[c] == kObstacle ? cv::Vec3b(230, 0, 0)
             : l[c] == kTerrain  ? cv::Vec3b(170, 140, 40)
                                 : cv::Vec3b(0, 0, 0);
    }
  }
}

}  // namespace ros_conversion
}  // namespace hfsd
