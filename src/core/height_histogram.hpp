// The ground height histogram of the local method (FreeSpaceDetector::estimateGroundHeight),
// counted by the normals kernel while the heights, normals and distances it is made of are
// still in registers: no second pass over those planes. Internal to hfsd_core.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "hfsd/free_space_detector.hpp"

namespace hfsd {
namespace detail {

constexpr float kHistogramBin = 0.02F;     // m
constexpr float kHistogramNear = 15.0F;    // m: only pixels this near the vehicle count
constexpr int kHistogramColumnStride = 4;  // a quarter of the columns is plenty
// Interleaved copies of the counters, summed at the end: neighbouring pixels mostly share a
// bin, and one counter incremented back to back waits for its own previous store every time.
constexpr int kHistogramCopies = 4;

struct HeightHistogram {
  float lo = 0.0F;                  // height of bin 0's lower edge, m
  float nz_min = 0.0F;              // |n_z| at least this (NaN, no normal, never counts)
  int bins = 0;                     // counters [0, bins); counter `bins` takes the pixels that do not count
  std::uint32_t* counts = nullptr;  // bands x kHistogramCopies x (bins + 1), zeroed by the caller

  std::size_t stride() const { return static_cast<std::size_t>(bins) + 1; }
};

// The histogram's window for these parameters: bins of kHistogramBin m over ground_height
// +- ground_search, normals with |n_z| >= step_normal_z_min (counts left null).
inline HeightHistogram histogramFor(const Params& p) {
  HeightHistogram h;
  h.lo = p.ground_height - p.ground_search;
  h.nz_min = p.step_normal_z_min;
  h.bins = static_cast<int>(2.0F * p.ground_search / kHistogramBin) + 1;
  return h;
}

// The bin of one pixel (height zt, normal z nz, horizontal distance d), `fbins` (= bins) when
// it does not count. Branch-free, so a loop of it vectorises; a height outside the window is
// never converted to int (an absurd transform's height would be undefined behaviour), and
// fb in (-1, 0) truncates to bin 0.
inline std::int32_t histogramBin(float zt, float nz, float d, float lo, float nz_min, float fbins) {
  const float fb = (zt - lo) / kHistogramBin;
  const bool counts = (std::abs(nz) >= nz_min) & !(d > kHistogramNear) & (fb > -1.0F) & (fb < fbins);
  return static_cast<std::int32_t>(counts ? fb : fbins);
}

}  // namespace detail
}  // namespace hfsd
