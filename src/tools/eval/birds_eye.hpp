// Bird's-eye view of one scored scan: where the prediction agrees with the labels and where not.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "hfsd/cloud_view.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "tools/eval/metrics.hpp"

namespace hfsd {
namespace eval {

struct BirdsEyeOptions {
  int size_px = 800;           ///< square image
  float metres_per_px = 0.1F;  ///< 800 px * 0.1 m = 80 m x 80 m around the sensor
};

/// Colours (BGR) of the view; errors are drawn on top of correct points.
namespace colours {
const cv::Vec3b kBackground(0, 0, 0);          ///< black: no point
const cv::Vec3b kUnscored(70, 70, 70);         ///< dark grey: label 0/1 (and 70 in benchmark)
const cv::Vec3b kTrueNegative(170, 170, 170);  ///< light grey: non-ground, predicted non-ground
const cv::Vec3b kTruePositive(0, 200, 0);      ///< green: ground, predicted ground (paved)
/// olive: predicted terrain (label 3) and right: ground in benchmark, not free space in hfsd
const cv::Vec3b kTerrainRight(40, 140, 170);
const cv::Vec3b kFalseNegative(255, 128, 0);  ///< blue: ground, predicted non-ground (missed)
const cv::Vec3b kFalsePositive(255, 0, 255);  ///< magenta: non-ground, predicted ground
}  // namespace colours

/// Legend text for --help.
const char* birdsEyeLegend();

/// Renders points in the target frame seen from above: x forward = up, y left = left, the
/// sensor (marked with a white cross) in the centre. `predicted` are hfsd::Label per point,
/// `raw_labels` SemanticKITTI labels per point (both cloud order). A legend is drawn in the
/// top-left corner. Throws EvalError when the sizes differ from the cloud's.
cv::Mat renderBirdsEye(const hfsd::CloudView& cloud, const Eigen::Isometry3f& sensor_to_target,
                       const std::vector<std::uint8_t>& predicted, const std::vector<std::uint32_t>& raw_labels,
                       Protocol protocol, const BirdsEyeOptions& options = BirdsEyeOptions());

/// Renders a free-space grid seen from above, `px_per_cell` pixels a cell, x forward = up,
/// y left = left: free light grey, unknown dark grey, occupied black, the drop edges red,
/// the grid's centre (the vehicle) a white cross. A legend is drawn in the top-left corner.
cv::Mat renderGrid(const hfsd::FreeSpaceGrid& grid, const std::vector<hfsd::DropEdge>& edges, int px_per_cell = 2);

}  // namespace eval
}  // namespace hfsd
