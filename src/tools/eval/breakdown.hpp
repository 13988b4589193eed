// Where the errors of a ground segmentation are: false positives and false negatives per
// semantic class, per range band and (false positives) per height above the labelled ground.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hfsd/cloud_view.hpp"
#include "tools/eval/metrics.hpp"

namespace hfsd {
namespace eval {

/// Range bands of the breakdown: horizontal distance from the sensor in the target frame,
/// [0, 10), [10, 20), [20, 30), [30, 40), [40, 60), [60, inf) m.
constexpr int kRangeBands = 6;
extern const std::array<float, kRangeBands + 1> kRangeBandEdges;  // last edge: infinity

/// Height bands of a false positive above the labelled ground (see localGroundHeight):
/// (-inf, -0.1), [-0.1, 0.1), [0.1, 0.3), [0.3, 0.5), [0.5, 1), [1, 2), [2, inf) m, and a
/// last band for points with no labelled ground within kGroundSearchRadius.
constexpr int kHeightBands = 8;
extern const std::array<float, kHeightBands - 1> kHeightBandEdges;  // 7 edges, the last one infinity
constexpr float kGroundCell = 1.0F;                                 ///< m; grid cell of the labelled-ground heights
constexpr float kGroundSearchRadius = 1.5F;                         ///< m; cells within this (a 3 x 3 block) count

/// Counts of one scan or of many (operator+=).
struct Breakdown {
  struct Count {
    std::uint64_t fp = 0, fn = 0, truth = 0;  ///< truth: scored points of that class / band
  };
  std::map<std::uint32_t, Count> per_class;  ///< SemanticKITTI class (lower 16 bits)
  std::array<Count, kRangeBands> per_range{};
  std::array<std::uint64_t, kHeightBands> fp_per_height{};
  std::array<std::uint64_t, kHeightBands> fn_per_height{};  ///< the same bands for the misses

  Breakdown& operator+=(const Breakdown& o);
};

/// Height of the labelled ground around each point: the median target-frame z of the points
/// whose truth is Ground under `protocol` in the 3 x 3 block of kGroundCell cells around the
/// point's cell (x, y in the target frame); NaN where that block has no ground point.
std::vector<float> localGroundHeight(const hfsd::CloudView& cloud, const Eigen::Isometry3f& sensor_to_target,
                                     const std::vector<std::uint32_t>& raw_labels, Protocol protocol);

/// The breakdown of one scan. `predicted`: hfsd::Label per point (only kGround counts as
/// ground), `raw_labels`: SemanticKITTI labels. Throws EvalError when the sizes differ.
Breakdown breakdown(const hfsd::CloudView& cloud, const Eigen::Isometry3f& sensor_to_target,
                    const std::vector<std::uint8_t>& predicted, const std::vector<std::uint32_t>& raw_labels,
                    Protocol protocol);

/// Band index of a horizontal range / of a height above the labelled ground (NaN: the last band).
int rangeBand(float range);
int heightBand(float height_above_ground);
/// "0-10", ..., "60-inf"; "<-0.1", ..., ">=2", "no-ground".
std::string rangeBandName(int band);
std::string heightBandName(int band);
/// SemanticKITTI class name ("road", "car", ...), "class-N" for an unknown one.
std::string className(std::uint32_t semantic_class);

/// Prints the three tables (class, range, FP height) as text.
void printBreakdown(const Breakdown& b, const std::string& title);

}  // namespace eval
}  // namespace hfsd
