// libFuzzer harness over the whole core pipeline: FreeSpaceDetector::detect on arbitrary
// point bytes with an arbitrary CloudView layout (width, height, point_step, row_step, x/y/z
// offsets and types, endianness, a ring field of any type), arbitrary Params (both methods,
// all projections and row sources, a beam table, raw floats) and an arbitrary sensor-to-target transform. The point
// buffer is the fuzz input itself, so ASan sees every read past its end.
//
// Besides "no crash, no sanitizer report", it checks the contract: detect succeeds exactly
// when the parameters, the layout and the transform are usable, labels are 0/1/2 and add up,
// and a second run on the same detector (reused buffers) gives the same labels.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "fuzz_input.hpp"
#include "hfsd/free_space_detector.hpp"

namespace {

// Above this the image is legitimately large (checkParams allows up to 2^24 pixels): slow
// and memory-hungry inputs, not bugs. Point counts are bounded by the input length.
constexpr long kMaxFuzzPixels = 1L << 18;

hfsd::Params paramsOf(const hfsd_fuzz::DetectorHeader& h) {
  hfsd::Params p;
  p.method = (h.method & 1) ? hfsd::Method::Local : hfsd::Method::Paper;
  p.projection = static_cast<hfsd::ProjectionMode>(h.projection % 3);
  p.row_source = static_cast<hfsd::RowSource>(h.row_source % 4);
  p.organized_transposed = (h.flags & 1) != 0;
  p.keep_normals = (h.flags & 2) != 0;
  p.sensor = {h.rows, h.cols, h.fov_up, h.fov_down, {}};
  if (h.flags & 32) p.sensor = hfsd::sensorPreset("pandar64");  // a beam table
  p.min_range = h.min_range;
  p.max_range = h.max_range;
  p.normal_z_min = h.normal_z_min;
  p.sigma_factor = h.sigma_factor;
  p.ground_height = h.ground_height;
  p.ground_search = h.ground_search;
  p.tight_tolerance = h.tight_tolerance;
  p.height_tolerance = h.height_tolerance;
  p.tolerance_slope = h.tolerance_slope;
  p.local_normal_z_min = h.local_normal_z_min;
  p.step_height = h.step_height;
  p.step_normal_z_min = h.step_normal_z_min;
  p.min_step_surface = h.min_step_surface;
  p.max_gradient = h.max_gradient;
  p.height_noise = h.height_noise;
  p.stencil_range_ratio = h.stencil_range_ratio;
  p.reflection_depth = h.reflection_depth;
  return p;
}

Eigen::Isometry3f transformOf(const hfsd_fuzz::DetectorHeader& h) {
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  switch (h.transform_mode % 3) {
    case 0: break;
    case 1:
      t.linear() =
          (Eigen::AngleAxisf(h.tf[2], Eigen::Vector3f::UnitZ()) * Eigen::AngleAxisf(h.tf[1], Eigen::Vector3f::UnitY()) *
           Eigen::AngleAxisf(h.tf[0], Eigen::Vector3f::UnitX()))
              .toRotationMatrix();
      t.translation() = Eigen::Vector3f(h.tf[3], h.tf[4], h.tf[5]);
      break;
    default:  // anything, not even a rotation: the core must not rely on it being one
      for (int k = 0; k < 9; ++k) t.matrix()(k / 3, k % 3) = h.tf[k];
      t.translation() = Eigen::Vector3f(h.tf[9], h.tf[10], h.tf[11]);
      break;
  }
  return t;
}

hfsd::CloudView viewOf(const hfsd_fuzz::DetectorHeader& h, const std::uint8_t* data, std::size_t size) {
  hfsd::CloudView v;
  v.data = size ? data : nullptr;
  v.data_size = size;
  v.width = h.width;
  v.height = h.height;
  v.point_step = h.point_step;
  v.row_step = h.row_step;
  v.is_bigendian = (h.flags & 4) != 0;
  const std::uint32_t offsets[3] = {h.x_off, h.y_off, h.z_off};
  hfsd::FieldLayout* fields[3] = {&v.x, &v.y, &v.z};
  for (int k = 0; k < 3; ++k) {
    fields[k]->offset = offsets[k];
    fields[k]->type = (h.types >> k) & 1 ? hfsd::FieldType::Float64 : hfsd::FieldType::Float32;
    fields[k]->present = true;
  }
  if (h.flags & 16) {  // a ring field right after z, of any type (bits 3-5 of types)
    v.ring.offset = h.z_off + ((h.types >> 2) & 1 ? 8U : 4U);
    v.ring.type = static_cast<hfsd::FieldType>((h.types >> 3) % 8);
    v.ring.present = true;
  }
  return v;
}

void checkResult(const hfsd::Result& r, const hfsd::CloudView& view, const hfsd::Params& p) {
  HFSD_FUZZ_REQUIRE(r.point_labels.size() == view.size());
  HFSD_FUZZ_REQUIRE(r.n_points == view.size());
  // The counts are the labels' counts (n_invalid is the remainder: summing them proves nothing).
  std::size_t counted[4] = {0, 0, 0, 0};
  for (const std::uint8_t l : r.point_labels) {
    HFSD_FUZZ_REQUIRE(l <= hfsd::kTerrain);
    ++counted[l];
  }
  HFSD_FUZZ_REQUIRE(counted[hfsd::kGround] + counted[hfsd::kTerrain] == r.n_ground);
  HFSD_FUZZ_REQUIRE(counted[hfsd::kTerrain] == r.n_terrain);
  HFSD_FUZZ_REQUIRE(counted[hfsd::kObstacle] == r.n_obstacle);
  HFSD_FUZZ_REQUIRE(counted[hfsd::kInvalid] == r.n_invalid);
  const int rows = r.image.rows(), cols = r.image.cols();
  if (r.image.projected) {
    HFSD_FUZZ_REQUIRE(rows == p.sensor.rows && cols == p.sensor.cols);
  } else if (p.organized_transposed) {
    HFSD_FUZZ_REQUIRE(rows == static_cast<int>(view.width) && cols == static_cast<int>(view.height));
  } else {
    HFSD_FUZZ_REQUIRE(rows == static_cast<int>(view.height) && cols == static_cast<int>(view.width));
  }
  HFSD_FUZZ_REQUIRE(r.labels.rows == rows && r.labels.cols == cols && r.labels.type() == CV_8U);
  for (int y = 0; y < rows; ++y) {
    const std::uint8_t* l = r.labels.ptr<std::uint8_t>(y);
    const std::uint8_t* ok = r.image.valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      HFSD_FUZZ_REQUIRE(l[x] <= hfsd::kTerrain);
      HFSD_FUZZ_REQUIRE((l[x] == hfsd::kInvalid) == (ok[x] == 0) || (p.method == hfsd::Method::Local && ok[x]));
    }
  }
  for (std::size_t i = 0; i < r.point_labels.size(); ++i) {
    const std::int32_t pix = r.image.point_pixel[i];
    HFSD_FUZZ_REQUIRE(pix >= -1 && pix < rows * cols);
    const std::uint8_t pixel_label =
        pix < 0 ? static_cast<std::uint8_t>(hfsd::kInvalid) : r.labels.ptr<std::uint8_t>()[pix];
    if (r.point_labels[i] == pixel_label) continue;
    // Only `local` on a projected image relabels a point: one that shares an obstacle pixel
    // with the nearer point the pixel holds may be ground (the shared points' stage).
    HFSD_FUZZ_REQUIRE(p.method == hfsd::Method::Local && r.image.projected && pix >= 0);
    HFSD_FUZZ_REQUIRE(pixel_label == hfsd::kObstacle && hfsd::isGround(r.point_labels[i]));
    HFSD_FUZZ_REQUIRE(r.image.pixel_point.ptr<std::int32_t>()[pix] != static_cast<std::int32_t>(i));
  }
  if (p.keep_normals) HFSD_FUZZ_REQUIRE(r.normals.rows == rows && r.normals.cols == cols);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hfsd_fuzz::Reader in(data, size);
  hfsd_fuzz::DetectorHeader h;
  h.visit(in);
  const hfsd::Params params = paramsOf(h);
  if (static_cast<long>(params.sensor.rows) * static_cast<long>(params.sensor.cols) > kMaxFuzzPixels &&
      params.sensor.rows > 0 && params.sensor.cols > 0) {
    return 0;
  }

  const std::string param_error = hfsd::checkParams(params);
  if (!param_error.empty()) {
    bool threw = false;
    try {
      hfsd::FreeSpaceDetector d(params);
    } catch (const hfsd::InvalidInput& e) {
      threw = e.what() == param_error;
    }
    HFSD_FUZZ_REQUIRE(threw);
    return 0;
  }

  hfsd::FreeSpaceDetector detector(params);
  const hfsd::CloudView view = viewOf(h, in.rest(), in.restSize());
  const Eigen::Isometry3f T = transformOf(h);
  const std::string cloud_error = hfsd::checkCloud(view);
  // Refusals that depend on more than the layout: the cloud cannot be the image it was told
  // to be, the point order gives another ring count than the image has rows, or row_source
  // ring finds no ring field.
  const bool may_refuse = !T.matrix().allFinite() ||
                          (params.projection == hfsd::ProjectionMode::Organized && view.height <= 1) ||
                          params.row_source == hfsd::RowSource::FiringOrder ||
                          (params.row_source == hfsd::RowSource::Ring && !view.ring.present);
  try {
    const hfsd::Result& r = detector.detect(view, T);
    HFSD_FUZZ_REQUIRE(cloud_error.empty());
    checkResult(r, view, params);
    HFSD_FUZZ_REQUIRE(r.image.bad_rings <= view.size());
    HFSD_FUZZ_REQUIRE(!r.image.rows_from_ring || view.ring.present);
    if (h.flags & 8) {  // the same cloud again through the reused buffers: the same answer
      const std::vector<std::uint8_t> first = r.point_labels;
      const cv::Mat first_labels = r.labels.clone();
      const hfsd::Result& again = detector.detect(view, T);
      HFSD_FUZZ_REQUIRE(again.point_labels == first);
      HFSD_FUZZ_REQUIRE(cv::countNonZero(again.labels != first_labels) == 0);
    }
  } catch (const hfsd::InvalidInput& e) {
    HFSD_FUZZ_REQUIRE(!cloud_error.empty() || may_refuse);
    if (!cloud_error.empty() && T.matrix().allFinite()) HFSD_FUZZ_REQUIRE(cloud_error == e.what());
  }
  return 0;
}
