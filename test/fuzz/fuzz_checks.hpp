// Invariants of the output clouds, shared by the harnesses that build them (fuzz_cloud_msg,
// fuzz_wire).
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include <sensor_msgs/PointCloud2.h>

#include "fuzz_input.hpp"
#include "hfsd/cloud_view.hpp"
#include "hfsd/free_space_detector.hpp"

namespace hfsd_fuzz {

/// Whether a point labelled `l` belongs to the output of class `cls`: kGround stands for the
/// `ground` output (kGround and kTerrain).
inline bool inOutput(std::uint8_t l, std::uint8_t cls) { return cls == hfsd::kGround ? hfsd::isGround(l) : l == cls; }

/// `out` is splitByLabel's cloud of the points labelled `cls` of `in` (viewed as `view`): the
/// input's fields and point_step, exactly the members' size (dense 1 x N) or the input's
/// width x height (organized), and with `identity` (no transform applied) every member is a
/// byte copy of its input point, in input order.
inline void checkLabelCloud(const sensor_msgs::PointCloud2& in, const hfsd::CloudView& view,
                            const std::vector<std::uint8_t>& labels, std::uint8_t cls, bool organized, bool identity,
                            const sensor_msgs::PointCloud2& out) {
  std::size_t members = 0;
  for (const std::uint8_t l : labels) members += inOutput(l, cls) ? 1 : 0;
  HFSD_FUZZ_REQUIRE(out.point_step == in.point_step && out.fields.size() == in.fields.size());
  HFSD_FUZZ_REQUIRE(out.row_step == out.width * out.point_step);
  HFSD_FUZZ_REQUIRE(out.data.size() == static_cast<std::size_t>(out.row_step) * out.height);
  HFSD_FUZZ_REQUIRE(out.header.stamp == in.header.stamp);
  if (organized) {
    HFSD_FUZZ_REQUIRE(out.width == in.width && out.height == in.height && !out.is_dense);
    return;
  }
  HFSD_FUZZ_REQUIRE(out.height == 1 && out.width == members && out.is_dense);
  if (!identity) return;
  std::size_t k = 0, i = 0;
  for (std::uint32_t r = 0; r < view.height; ++r) {
    for (std::uint32_t c = 0; c < view.width; ++c, ++i) {
      if (!inOutput(labels[i], cls)) continue;
      HFSD_FUZZ_REQUIRE(std::memcmp(out.data.data() + k * out.point_step, view.point(r, c), view.point_step) == 0);
      ++k;
    }
  }
}

}  // namespace hfsd_fuzz
