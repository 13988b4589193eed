// The byte layout of the fuzz inputs, shared by the harnesses (decode) and make_seeds
// (encode) so the committed seed corpus means what the harnesses read. An input is a fixed
// header of raw little-endian values followed by the point bytes; bytes past the end of a
// short input read as 0. Raw floats on purpose: mutations reach NaN, Inf and denormals.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace hfsd_fuzz {

/// Reads values front to back; past the end every byte is 0.
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  template <typename T>
  void operator()(T& v) {
    v = T{};
    const std::size_t n = std::min(sizeof v, size_ - pos_);
    std::memcpy(&v, data_ + pos_, n);
    pos_ += n;
  }
  const std::uint8_t* rest() const { return data_ + pos_; }
  std::size_t restSize() const { return size_ - pos_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_, pos_ = 0;
};

/// Appends values (the seed generator).
class Writer {
 public:
  template <typename T>
  void operator()(T& v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof v);
  }
  std::vector<std::uint8_t> bytes;
};

/// fuzz_detector: Params, a transform and a CloudView layout; the point bytes follow.
struct DetectorHeader {
  std::uint8_t method = 0;      // bit 0: local
  std::uint8_t projection = 0;  // % 3: auto, organized, spherical
  std::uint8_t row_source = 0;  // % 4: inclination, firing_order, auto, ring
  std::uint8_t flags = 0;       // bit 0 organized_transposed, 1 keep_normals, 2 big-endian, 3 run twice,
                                // 4 a ring field after z, 5 the pandar64 preset (beam table)
  std::int32_t rows = 16, cols = 64;
  float fov_up = 15.0F, fov_down = -15.0F, min_range = 0.0F, max_range = 300.0F;
  float normal_z_min = 0.9F, sigma_factor = 1.0F;
  float ground_height = 0.0F, ground_search = 1.0F, tight_tolerance = 0.05F, height_tolerance = 0.1F,
        tolerance_slope = 0.05F, local_normal_z_min = 0.8F, step_height = 0.2F, step_normal_z_min = 0.95F,
        min_step_surface = 1.0F, max_gradient = 0.35F, height_noise = 0.02F, stencil_range_ratio = 1.5F,
        reflection_depth = 0.5F;
  std::uint8_t transform_mode = 0;  // % 3: identity, roll/pitch/yaw + translation, raw 3x3 + translation
  float tf[12] = {};
  std::uint32_t width = 0, height = 0, point_step = 0, row_step = 0, x_off = 0, y_off = 4, z_off = 8;
  std::uint8_t types = 0;  // bit k: coordinate k is FLOAT64; bits 3-5: the ring field's FieldType

  template <class IO>
  void visit(IO& io) {
    io(method), io(projection), io(row_source), io(flags), io(rows), io(cols);
    for (float* f :
         {&fov_up, &fov_down, &min_range, &max_range, &normal_z_min, &sigma_factor, &ground_height, &ground_search,
          &tight_tolerance, &height_tolerance, &tolerance_slope, &local_normal_z_min, &step_height, &step_normal_z_min,
          &min_step_surface, &max_gradient, &height_noise, &stencil_range_ratio, &reflection_depth}) {
      io(*f);
    }
    io(transform_mode);
    for (float& f : tf) io(f);
    io(width), io(height), io(point_step), io(row_step), io(x_off), io(y_off), io(z_off), io(types);
  }
};

/// fuzz_cloud_msg: a PointCloud2 field list and layout; msg.data follows.
struct CloudMsgHeader {
  static constexpr int kSlots = 8;
  static constexpr const char* kNames[8] = {"x", "y", "z", "intensity", "ring", "", "X", "x "};
  struct Field {
    std::uint8_t name = 0;  // % 8: index into kNames
    std::uint32_t offset = 0;
    std::uint8_t datatype = 7;  // FLOAT32
    std::uint32_t count = 1;
  };
  std::uint8_t n_fields = 0;  // % (kSlots + 1)
  Field fields[kSlots];
  std::uint32_t width = 0, height = 0, point_step = 0, row_step = 0;
  std::uint8_t is_bigendian = 0;
  std::uint8_t flags = 0;  // bit 0 organized output, 1 transform the output, 2 method local,
                           // 3 projection spherical, 4 labels of the wrong size

  template <class IO>
  void visit(IO& io) {
    io(n_fields);
    for (Field& f : fields) io(f.name), io(f.offset), io(f.datatype), io(f.count);
    io(width), io(height), io(point_step), io(row_step), io(is_bigendian), io(flags);
  }
};

/// A broken invariant: print and abort, which libFuzzer reports as a crash with the input.
#define HFSD_FUZZ_REQUIRE(cond)                                                         \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)

}  // namespace hfsd_fuzz
