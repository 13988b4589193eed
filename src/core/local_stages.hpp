// What the local method's stages share (local_method.cpp, consensus.cpp, shared_points.cpp):
// the blocks of columns, the window of the consensus and the shared points, a wall foot's
// shape. Internal to hfsd_core.
#pragma once

#include <cstdint>

namespace hfsd {
namespace detail {

constexpr int kBlockShift = 4;  // blocks of 16 columns
constexpr int kBlockCols = 1 << kBlockShift;
constexpr int kWindowRows = 1;  // the consensus' and the shared points' window: rows either side
constexpr int kWindowCols = 4;  // and columns (the 360-degree seam wraps)
// Whether ground_z_'s margins wrap across the seam: the image is wide enough to wrap once.
constexpr bool seamWraps(int cols) { return cols >= 2 * kWindowCols + 1; }
constexpr float kFootRun = 0.13F;   // m; the pixel above a wall foot is this close in distance
constexpr float kFootRise = 0.03F;  // m; and at least this much higher

// The blocks' heights per column: n_blocks blocks, the last one `tail` columns wide (its
// SIMD clones: local_method.cpp, callers reach them through the resolver).
void expandBlocks(int n_blocks, int tail, const float* __restrict ref, float* __restrict out);

}  // namespace detail
}  // namespace hfsd
