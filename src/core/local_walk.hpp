// One row of the local method's column walk (FreeSpaceDetector::classifyLocal): every column
// reads and writes only its own state, so a row is one vector loop. Two implementations of
// the same arithmetic: a portable loop (compiler-vectorised, SSE2/AVX2/AVX-512 clones) and
// AVX-512 intrinsics on mask registers, used where the CPU has AVX-512 F/BW/VL. Both give
// the same labels and state, bit for bit (test_local compares them). Internal to hfsd_core.
#pragma once

#include <cstdint>

#include "simd.hpp"

namespace hfsd {
namespace detail {

constexpr float kTightSlope = 0.02F;  // growth of the tight tolerance, m per m of run
constexpr float kTightCap = 0.10F;    // m; the tight rule never grows more than this (gaps)
constexpr float kWallNormalZ = 0.5F;  // |n_z| below this is a wall-like (not up) normal
// The column's ground slope: each column carries the gradient of its ground (the rise over
// run between consecutive ground pixels that rules (a) or (b) accepted at least kSlopeMinRun
// apart, averaged with the slope before at kSlopeKeep, clamped to +-kSlopeCap) and judges
// its next pixel against the height that slope predicts, extrapolated over at most
// kSlopeReach: a ramp or a road going up or down a hill keeps its tolerances ring after ring,
// and a long gap (an occlusion) is not bridged by a long extrapolation.
constexpr float kSlopeCap = 0.15F;        // m/m; the steepest slope followed (a 15 % ramp)
constexpr float kSlopeMinRun = 0.3F;      // m; the shortest horizontal step that updates it
constexpr float kSlopeKeep = 0.5F;        // weight of the slope before in the update
constexpr float kSlopeReach = 1.5F;       // m; the longest extrapolation of the slope
constexpr float kObjectMaxLength = 1.6F;  // m; longest thing on the floor called an object (a
                                          // EUR pallet's diagonal is 1.44 m)
// Labels of the walk besides kInvalid, kGround and kObstacle:
constexpr std::uint8_t kTentative = 3;        // ground on a stepped-up surface, not yet confirmed
constexpr std::uint8_t kBackDown = 4;         // ground reached by a step back down to a run's base
constexpr std::uint8_t kCloseToGround = 5;    // ground pixel ending a run that is ground
constexpr std::uint8_t kCloseToObstacle = 6;  // ground pixel ending a run that is an obstacle
constexpr std::uint8_t kRunObstacle = 7;      // obstacle decided by a step run, until the neighbourhood ran

/// The walk's thresholds (from Params); refl_on is 1 when reflection_depth > 0, else 0.
/// down: down_slope, the growth of rule (b)'s tolerance below the last ground pixel (and of
/// the reflection depth) per m of horizontal distance.
struct LocalRule {
  float tight, tol, slope, lnz, step, snz, refl, refl_on, noise, gradient, down;
};

/// Per-column state of the walk, each pointer at the row's first column.
struct ColumnState {
  float* z;               // height of the column's last ground pixel
  float* d;               // its horizontal distance
  float* run;             // 1 while a tentative run is open (the walk's own rule), else 0
  float* base;            // height the open run started from
  std::uint8_t* has_run;  // set to 1 once the column had a tentative pixel
  std::uint8_t* open;     // step runs: a run is open (0/1)
  float* lo;              // step runs: extent of the open run
  float* hi;
  float* g;     // the column's ground slope (kSlopeCap), m/m
  float* flat;  // scratch of the portable row: 1 where the pixel is level with both row
                // neighbours (the AVX-512 row tests them in place)
};

/// Labels n pixels of one row and advances the columns' state. `dist`: horizontal distance
/// in the target frame (-1 where invalid), `zt` height, `nz` normal z (NaN: no normal).
/// min_step_surface > 0: the upward sweep of the step runs too (labels kTentative and the
/// run-closing marks kCloseToGround / kCloseToObstacle stay for FreeSpaceDetector's downward
/// sweep); 0: tentative ground is plain ground.
/// has_left / has_right: dist[-1], zt[-1] / dist[n], zt[n] are the row's pixels beside the n
/// (a band of columns inside the row), else the row ends there.
void walkRow(const LocalRule& q, int n, const float* dist, const float* zt, const float* nz, bool has_left,
             bool has_right, const ColumnState& s, float min_step_surface, std::uint8_t* lab,
             SimdPath path = SimdPath::Fastest);

}  // namespace detail
}  // namespace hfsd
