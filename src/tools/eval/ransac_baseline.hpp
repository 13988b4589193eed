// The classic RANSAC ground-plane baseline (PCL SACSegmentation, SACMODEL_PLANE, SAC_RANSAC):
// one plane for the whole cloud, its inliers are ground.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "hfsd/cloud_view.hpp"

namespace hfsd {
namespace eval {

struct RansacOptions {
  double distance_threshold = 0.2;  ///< m, point-to-plane distance of an inlier
  int max_iterations = 100;
  float min_range = 0.0F;  ///< same validity rule as the detector (isValidReturn)
  float max_range = 300.0F;
};

class RansacBaseline {
 public:
  explicit RansacBaseline(const RansacOptions& options = RansacOptions());
  ~RansacBaseline();
  RansacBaseline(const RansacBaseline&) = delete;
  RansacBaseline& operator=(const RansacBaseline&) = delete;

  /// Copies the valid points into a pcl::PointCloud<pcl::PointXYZ> (not part of the timed
  /// work). Throws hfsd::InvalidInput on a bad view.
  void setInput(const hfsd::CloudView& cloud);

  /// Fits the plane and labels every input point: hfsd::kGround for inliers, kObstacle for
  /// other valid points, kInvalid for invalid ones. Repeatable: PCL seeds its generator with
  /// the fixed value 12345 on every call (SACSegmentation(random = false)), single-threaded.
  const std::vector<std::uint8_t>& segment();

  const std::vector<std::uint8_t>& pointLabels() const;
  /// Plane a x + b y + c z + d = 0 of the last segment() (zeros when none was found).
  Eigen::Vector4f plane() const;
  std::size_t inliers() const;
  std::size_t validPoints() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace eval
}  // namespace hfsd
