// The occupancy grid's ray casting (OccupancyGridBuilder): every cell a segment crosses gets a
// mark. Two implementations of the same walk: one segment at a time (portable), and on
// AVX-512 sixteen walks side by side, a lane taking the next queued segment as soon as its own
// ends. Both make the same float operations per segment in the same order (clip, step
// lengths, one comparison per step), so they mark the same cells (test_simd compares them).
// Internal to hfsd_core.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "simd.hpp"

namespace hfsd {
namespace detail {

/// Stores 1 into every cell of a width x height grid (mark[iv * width + iu], cell (iu, iv)
/// covering [iu, iu + 1) x [iv, iv + 1) in cell units) that the segment (u0, v0)-(u1, v1)
/// crosses: clipped to the grid (a hair inside its far borders), then a walk from the start
/// cell, one step per crossed cell border, each crossed cell once.
void traceSegment(float u0, float v0, float u1, float v1, int width, int height, std::uint8_t* mark);

/// Segments queued and traced in batches. `mark` needs width * height + 1 bytes: the vector
/// walk writes the last one for idle lanes. Buffers are reused (no allocation once sized).
class RayCaster {
 public:
  void reset(int width, int height, std::uint8_t* mark, SimdPath path = SimdPath::Fastest);
  /// Queues the segments (u0[c], v0[c])-(u1[c], v1[c]) of the columns c < n with take[c] != 0.
  void addRow(int n, const std::int32_t* take, const float* u0, const float* v0, const float* u1, const float* v1);
  /// The same for segments given in metres, (x0[c], y0[c])-(x1[c], y1[c]): each end goes to
  /// cell units as ((x - ox) * inv, (y - oy) * inv), the operations of the grid's own cells.
  void addRowMetric(int n, const std::int32_t* take, const float* x0, const float* y0, const float* x1, const float* y1,
                    float ox, float oy, float inv);
  /// Traces every segment queued (before the marks are read).
  void finish();
  /// Wall time spent tracing since reset(), ms (the queueing excluded).
  double ms() const { return ms_; }
  /// True when SimdPath::Fastest runs the AVX-512 walk on this CPU.
  static bool hasAvx512();

 private:
  template <bool kMetric>
  void queueRow(int n, const std::int32_t* take, const float* u0, const float* v0, const float* u1, const float* v1,
                float ox, float oy, float inv);
  void flush(bool drain);
  void setupBlock();
  void walk(bool drain);

  int width_ = 0, height_ = 0;
  std::uint8_t* mark_ = nullptr;
  bool vector_ = false;
  double ms_ = 0.0;
  std::size_t queued_ = 0;                    // raw segments in q_*
  std::vector<float> qu0_, qv0_, qu1_, qv1_;  // raw segments (cell units)
  // walks set up, not yet started (structure of arrays, 16 spare entries for full loads)
  std::size_t ready_ = 0;
  std::vector<std::int32_t> sp_, sstep_u_, sstep_v_, sleft_u_, sleft_v_;
  std::vector<float> snext_u_, snext_v_, sdelta_u_, sdelta_v_;
  // the 16 lanes between two blocks
  alignas(64) std::int32_t lp_[16], lstep_u_[16], lstep_v_[16], lleft_u_[16], lleft_v_[16];
  alignas(64) float lnext_u_[16], lnext_v_[16], ldelta_u_[16], ldelta_v_[16];
};

}  // namespace detail
}  // namespace hfsd
