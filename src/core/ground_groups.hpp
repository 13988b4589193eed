// Which stretches of a labelled image the consensus of FreeSpaceDetector (method local) may
// leave out: an obstacle pixel becomes ground there only with ground pixels in its window, so
// a stretch of a row whose windows hold no ground pixel changes nothing. In its own header so
// that test_simd can check the groups against every window. Internal to hfsd_core.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hfsd {
namespace detail {

constexpr int kGroupCols = 8;  // columns per "has a ground pixel" flag

/// Groups per row of an image `cols` wide (the last one may be short).
inline int groundGroupCount(int cols) { return (cols + kGroupCols - 1) / kGroupCols; }

/// flags[r * groundGroupCount(cols) + j] = 1 where row r of `labels` (rows x cols, rows
/// `step` bytes apart) has a kGround pixel in columns [8j, 8j + 8), else 0.
void groundGroups(const std::uint8_t* labels, std::size_t step, int rows, int cols, std::uint8_t* flags);

/// Whether columns [o - half_width, o + m + half_width) of rows r - 1 to r + 1 (those that
/// exist) hold a kGround pixel by `flags`; columns beyond the image wrap across the seam when
/// `wraps`, else they hold none. May say true for a window without one (a group reaching
/// past it), never false for a window with one.
bool windowHasGround(const std::uint8_t* flags, int rows, int cols, bool wraps, int half_width, int r, int o, int m);

}  // namespace detail
}  // namespace hfsd
