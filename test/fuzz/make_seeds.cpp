// Writes the seed corpus of the fuzz harnesses (test/fuzz/corpus/<harness>/): small synthetic
// scans (a sensor 1.8 m above a floor with a box) in the layouts drivers use, for both methods
// and every projection, plus degenerate clouds. detector and cloud_msg seeds are in the layout
// of fuzz_input.hpp; wire seeds are sensor_msgs/PointCloud2 serialized by ros::serialization,
// as a publisher sends them, plus malformed ones.
// Usage: make_seeds OUT_DIR   (writes OUT_DIR/detector/*, OUT_DIR/cloud_msg/*, OUT_DIR/wire/*)
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include <ros/serialization.h>
#include <sensor_msgs/PointCloud2.h>

#include "fuzz_input.hpp"

namespace {

struct Layout {
  std::uint32_t point_step = 12, x = 0, y = 4, z = 8;
  bool f64 = false;
  std::uint32_t row_padding = 0;
};

// rows x cols returns of a spinning sensor 1.8 m above the floor; `kind` 0 scene, 1 NaN,
// 2 zeros, 3 every third point Inf.
std::vector<std::uint8_t> scan(int rows, int cols, const Layout& l, int kind, std::uint32_t& row_step) {
  row_step = cols * l.point_step + l.row_padding;
  std::vector<std::uint8_t> out(static_cast<std::size_t>(row_step) * rows, 0);
  const double kPi = 3.14159265358979323846;
  for (int r = 0; r < rows; ++r) {
    const double el = (2.0 - 24.0 * (r + 0.5) / rows) * kPi / 180.0;
    for (int c = 0; c < cols; ++c) {
      const double az = kPi - 2.0 * kPi * (c + 0.5) / cols;
      const double d[3] = {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
      double t = d[2] < -1e-3 ? 1.8 / -d[2] : 40.0;
      if (d[0] > 0.0 && std::abs(4.0 / d[0] * d[1]) < 1.0 && 4.0 / d[0] * d[2] > -1.8) t = std::min(t, 4.0 / d[0]);
      double p[3] = {t * d[0], t * d[1], t * d[2]};
      if (t >= 40.0) p[0] = p[1] = p[2] = 0.0;  // no return
      for (double& v : p) {
        if (kind == 1) v = std::numeric_limits<double>::quiet_NaN();
        if (kind == 2) v = 0.0;
        if (kind == 3 && (r * cols + c) % 3 == 0) v = std::numeric_limits<double>::infinity();
      }
      std::uint8_t* pt =
          out.data() + static_cast<std::size_t>(r) * row_step + static_cast<std::size_t>(c) * l.point_step;
      const std::uint32_t off[3] = {l.x, l.y, l.z};
      for (int k = 0; k < 3; ++k) {
        if (l.f64) {
          std::memcpy(pt + off[k], &p[k], 8);
        } else {
          const float f = static_cast<float>(p[k]);
          std::memcpy(pt + off[k], &f, 4);
        }
      }
    }
  }
  return out;
}

void write(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) {
    std::perror(path.c_str());
    std::exit(1);
  }
  std::fclose(f);
}

struct DetectorSeed {
  std::string name;
  int rows, cols;  // of the cloud (rows 1: unorganized)
  Layout layout;
  int kind;
  hfsd_fuzz::DetectorHeader h;
};

sensor_msgs::PointField field(const std::string& name, std::uint32_t offset, std::uint8_t datatype) {
  sensor_msgs::PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = datatype;
  f.count = 1;
  return f;
}

std::vector<std::uint8_t> serialized(const sensor_msgs::PointCloud2& msg) {
  std::vector<std::uint8_t> bytes(ros::serialization::serializationLength(msg));
  ros::serialization::OStream stream(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
  ros::serialization::serialize(stream, msg);
  return bytes;
}

void putU32(std::vector<std::uint8_t>& bytes, std::size_t at, std::uint32_t v) { std::memcpy(&bytes[at], &v, 4); }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds OUT_DIR\n");
    return 2;
  }
  const std::string out = argv[1];
  Layout packed;                         // x y z float32
  Layout kitti{16, 0, 4, 8, false, 0};   // x y z intensity
  Layout ouster{48, 0, 4, 8, false, 0};  // ouster-ros point
  Layout f64{40, 0, 8, 16, true, 24};    // FLOAT64, padded rows
  Layout odd{22, 2, 6, 10, false, 0};    // Ouster PCD, unaligned

  std::vector<DetectorSeed> seeds;
  const auto add = [&](const std::string& name, int rows, int cols, const Layout& l, int kind,
                       const std::function<void(hfsd_fuzz::DetectorHeader&)>& f) {
    DetectorSeed s{name, rows, cols, l, kind, {}};
    f(s.h);
    seeds.push_back(s);
  };
  using H = hfsd_fuzz::DetectorHeader;
  add("organized_paper", 16, 64, packed, 0, [](H& h) { h.method = 0; });
  add("organized_local", 16, 64, ouster, 0, [](H& h) {
    h.method = 1;
    h.transform_mode = 1;
    h.tf[5] = 1.8F;
  });
  add("organized_f64_transposed", 8, 32, f64, 0, [](H& h) {
    h.method = 1;
    h.flags = 1 | 2 | 8;
  });
  add("unorganized_spherical_paper", 1, 600, kitti, 0, [](H& h) {
    h.method = 0;
    h.row_source = 0;
  });
  add("unorganized_firing_order_local", 1, 600, kitti, 0, [](H& h) {
    h.method = 1;
    h.row_source = 2;
    h.rows = 8;
  });
  add("organized_spherical_unaligned", 8, 48, odd, 0, [](H& h) {
    h.projection = 2;
    h.method = 1;
  });
  add("all_nan", 8, 32, packed, 1, [](H& h) { h.method = 1; });
  add("all_zero", 8, 32, packed, 2, [](H& h) { h.method = 0; });
  add("inf_points", 8, 32, packed, 3, [](H& h) {
    h.method = 1;
    h.transform_mode = 2;
    h.tf[0] = h.tf[4] = h.tf[8] = 1;
  });
  // The intensity after z read as a float ring field (row_source ring: mostly no row), a uint16
  // one under auto, and the pandar64 beam table.
  add("unorganized_ring_float", 1, 600, kitti, 0, [](H& h) {
    h.method = 1;
    h.row_source = 3;
    h.flags = 16;
  });
  add("unorganized_ring_uint16_auto", 1, 600, kitti, 0, [](H& h) {
    h.method = 1;
    h.row_source = 2;
    h.flags = 16;
    h.types = 5 << 3;  // FieldType::UInt16
  });
  add("unorganized_beam_table", 1, 600, kitti, 0, [](H& h) {
    h.method = 1;
    h.row_source = 0;
    h.flags = 32;
  });
  for (DetectorSeed& s : seeds) {
    std::uint32_t row_step = 0;
    const std::vector<std::uint8_t> pts = scan(s.rows, s.rows == 1 ? s.cols : s.cols, s.layout, s.kind, row_step);
    s.h.width = static_cast<std::uint32_t>(s.cols);
    s.h.height = static_cast<std::uint32_t>(s.rows);
    s.h.point_step = s.layout.point_step;
    s.h.row_step = row_step;
    s.h.x_off = s.layout.x;
    s.h.y_off = s.layout.y;
    s.h.z_off = s.layout.z;
    s.h.types = static_cast<std::uint8_t>((s.h.types & ~7) | (s.layout.f64 ? 7 : 0));
    hfsd_fuzz::Writer w;
    s.h.visit(w);
    w.bytes.insert(w.bytes.end(), pts.begin(), pts.end());
    write(out + "/detector/" + s.name, w.bytes);
  }

  // cloud_msg: field lists as drivers send them, plus a few broken ones.
  struct MsgSeed {
    std::string name;
    int rows, cols;
    Layout layout;
    std::vector<hfsd_fuzz::CloudMsgHeader::Field> fields;
    std::uint8_t flags;
  };
  using F = hfsd_fuzz::CloudMsgHeader::Field;
  const F x{0, 0, 7, 1}, y{1, 4, 7, 1}, z{2, 8, 7, 1};
  const std::vector<MsgSeed> msgs = {
      {"xyz", 16, 64, packed, {x, y, z}, 0},
      {"xyzi_dense_transformed", 1, 600, kitti, {x, y, z, F{3, 12, 7, 1}}, 2},
      {"ouster_organized", 16, 64, ouster, {x, y, z, F{3, 16, 7, 1}, F{4, 20, 4, 1}, F{5, 24, 2, 1}}, 1 | 4},
      {"f64_padded", 8, 32, f64, {F{0, 0, 8, 1}, F{1, 8, 8, 1}, F{2, 16, 8, 1}, F{3, 24, 7, 1}}, 2 | 8},
      {"duplicate_x", 4, 16, packed, {x, y, z, F{0, 0, 7, 1}}, 0},
      {"x_int16", 4, 16, packed, {F{0, 0, 3, 1}, y, z}, 0},
      {"wrong_labels", 4, 16, packed, {x, y, z}, 16},
  };
  for (const MsgSeed& m : msgs) {
    std::uint32_t row_step = 0;
    const std::vector<std::uint8_t> pts = scan(m.rows, m.cols, m.layout, 0, row_step);
    hfsd_fuzz::CloudMsgHeader h;
    h.n_fields = static_cast<std::uint8_t>(m.fields.size());
    for (std::size_t k = 0; k < m.fields.size(); ++k) h.fields[k] = m.fields[k];
    h.width = static_cast<std::uint32_t>(m.cols);
    h.height = static_cast<std::uint32_t>(m.rows);
    h.point_step = m.layout.point_step;
    h.row_step = row_step;
    h.flags = m.flags;
    hfsd_fuzz::Writer w;
    h.visit(w);
    w.bytes.insert(w.bytes.end(), pts.begin(), pts.end());
    write(out + "/cloud_msg/" + m.name, w.bytes);
  }

  // wire: serialized clouds. header.seq picks the wanted outputs (bits 0-7) and settings
  // (fuzz_wire.cpp: 8 paper, 9 organized output, 10 sensor frame, 11 grid_frame, 12 no grid
  // transform, 13 spherical); frame "base_link" is the target frame (identity).
  using sensor_msgs::PointField;
  const auto cloud = [&](const std::string& frame, std::uint32_t seq, int rows, int cols, const Layout& l,
                         const std::vector<PointField>& fields) {
    sensor_msgs::PointCloud2 m;
    m.header.seq = seq;
    m.header.stamp = ros::Time(1000, 250000000);
    m.header.frame_id = frame;
    m.height = static_cast<std::uint32_t>(rows);
    m.width = static_cast<std::uint32_t>(cols);
    m.fields = fields;
    m.point_step = l.point_step;
    m.data = scan(rows, cols, l, 0, m.row_step);
    m.is_dense = false;
    return m;
  };
  const PointField fx = field("x", 0, PointField::FLOAT32), fy = field("y", 4, PointField::FLOAT32),
                   fz = field("z", 8, PointField::FLOAT32);
  const std::vector<PointField> xyzi = {fx, fy, fz, field("intensity", 12, PointField::FLOAT32)};
  const std::vector<PointField> os = {fx,
                                      fy,
                                      fz,
                                      field("intensity", 16, PointField::FLOAT32),
                                      field("t", 20, PointField::UINT32),
                                      field("reflectivity", 24, PointField::UINT16),
                                      field("ring", 26, PointField::UINT16),
                                      field("ambient", 28, PointField::UINT16),
                                      field("range", 32, PointField::UINT32)};
  const std::vector<PointField> f64_fields = {field("x", 0, PointField::FLOAT64), field("y", 8, PointField::FLOAT64),
                                              field("z", 16, PointField::FLOAT64),
                                              field("intensity", 24, PointField::FLOAT32)};
  const std::uint32_t all = 0xFF;
  std::vector<std::pair<std::string, std::vector<std::uint8_t>>> wire;
  // A KITTI-like unorganized scan (1 x 600, x y z intensity), local method, in target_frame.
  const sensor_msgs::PointCloud2 kitti_msg = cloud("velodyne", all, 1, 600, kitti, xyzi);
  wire.push_back({"kitti_unorganized", serialized(kitti_msg)});
  // An Ouster-layout organized scan (16 x 64, the 48-byte ouster-ros point), organized output,
  // grid in its own frame.
  wire.push_back(
      {"ouster_organized", serialized(cloud("os_sensor", all | (1U << 9) | (1U << 11), 16, 64, ouster, os))});
  wire.push_back({"xyz_identity_paper_sensor_frame",
                  serialized(cloud("/base_link", all | (1U << 8) | (1U << 10), 8, 32, packed, {fx, fy, fz}))});
  wire.push_back({"f64_padded_spherical_no_grid_tf",
                  serialized(cloud("velodyne", all | (1U << 12) | (1U << 13), 8, 32, f64, f64_fields))});
  // Refused by the nodelet's checks.
  sensor_msgs::PointCloud2 bad = kitti_msg;
  bad.header.frame_id = "";
  wire.push_back({"empty_frame_id", serialized(bad)});
  bad = kitti_msg;
  bad.header.stamp = ros::Time();
  wire.push_back({"zero_stamp", serialized(bad)});
  bad = kitti_msg;
  bad.data.resize(bad.data.size() - 16);
  wire.push_back({"short_data", serialized(bad)});
  bad = kitti_msg;
  bad.fields.erase(bad.fields.begin() + 2);
  wire.push_back({"z_missing", serialized(bad)});
  bad = kitti_msg;
  bad.is_bigendian = 1;
  wire.push_back({"big_endian", serialized(bad)});
  // Refused by roscpp (StreamOverrunException): cut inside the field list; a frame_id longer
  // than the message.
  std::vector<std::uint8_t> b = serialized(kitti_msg);
  b.resize(40);
  wire.push_back({"truncated", b});
  b = serialized(kitti_msg);
  putU32(b, 12, 0xFFFFFF00U);  // frame_id length (after seq, stamp)
  wire.push_back({"frame_id_overclaim", b});
  // Refused by the harness before roscpp (roscpp would allocate the claimed length first):
  // data claiming 4 GB.
  b = serialized(kitti_msg);
  putU32(b, b.size() - 1 - 4 - kitti_msg.data.size(), 0xFFFFFFF0U);
  wire.push_back({"data_overclaim", b});
  for (const auto& [name, bytes] : wire) {
    if (bytes.size() > 65536) {
      std::fprintf(stderr, "make_seeds: wire seed %s has %zu bytes > 65536 (fuzz.sh's -max_len)\n", name.c_str(),
                   bytes.size());
      return 1;
    }
    write(out + "/wire/" + name, bytes);
  }
  std::printf("make_seeds: %zu detector, %zu cloud_msg and %zu wire seeds in %s\n", seeds.size(), msgs.size(),
              wire.size(), out.c_str());
  return 0;
}
