// The counts of a detection result checked against its labels: Result::n_invalid is computed
// as the remainder (n_points - n_ground - n_obstacle), so "ground + obstacle + invalid ==
// points" can never fail. Counting the labels themselves can.
#pragma once

#include <cstddef>

#include <gtest/gtest.h>

#include "hfsd/free_space_detector.hpp"

namespace hfsd_test {

/// Every one of `n` points carries kGround, kTerrain, kObstacle or kInvalid, and n_ground
/// (kGround and kTerrain), n_terrain, n_obstacle, n_invalid are the numbers of points carrying
/// each.
inline ::testing::AssertionResult countsMatchLabels(const hfsd::Result& r, std::size_t n) {
  if (r.point_labels.size() != n) {
    return ::testing::AssertionFailure() << r.point_labels.size() << " point labels for " << n << " points";
  }
  std::size_t ground = 0, terrain = 0, obstacle = 0, invalid = 0;
  for (std::size_t i = 0; i < n; ++i) {
    switch (r.point_labels[i]) {
      case hfsd::kGround: ++ground; break;
      case hfsd::kTerrain:
        ++ground;
        ++terrain;
        break;
      case hfsd::kObstacle: ++obstacle; break;
      case hfsd::kInvalid: ++invalid; break;
      default: return ::testing::AssertionFailure() << "point " << i << " has label " << int(r.point_labels[i]);
    }
  }
  if (terrain != r.n_terrain) {
    return ::testing::AssertionFailure() << "labels: " << terrain << " terrain; count: " << r.n_terrain;
  }
  if (ground != r.n_ground || obstacle != r.n_obstacle || invalid != r.n_invalid) {
    return ::testing::AssertionFailure() << "labels: " << ground << " ground, " << obstacle << " obstacle, " << invalid
                                         << " invalid; counts: " << r.n_ground << ", " << r.n_obstacle << ", "
                                         << r.n_invalid;
  }
  return ::testing::AssertionSuccess();
}

}  // namespace hfsd_test
