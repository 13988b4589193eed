// Obstacle clusters: obstacle pixels grouped into objects by connectivity in the range image
// (beyond the paper). Pure C++17 + Eigen + OpenCV, no ROS, no kd-tree.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/stage_times.hpp"

namespace hfsd {

struct ClusterParams {
  /// m; two neighbouring obstacle pixels belong to one object when their 3-D distance is at
  /// most tolerance + 2 x their beam spacing (min range x the angle between their rays), so
  /// an object far away, whose rows lie further apart, stays in one piece. A top surface seen
  /// at a grazing angle (a 1 m box 6 m away, from 1.8 m) may land farther than that behind
  /// the front edge and come out as a thin cluster of its own: from two rays alone it cannot
  /// be told from a second object behind the first.
  float tolerance = 0.40F;
  int min_points = 10;      ///< smaller groups are no cluster (noise, a stray return)
  int max_points = 100000;  ///< larger groups are no cluster (walls, racks: structure, not objects)
  /// Height band, m above the local ground (the last ground pixel below in the image column,
  /// as in OccupancyGridBuilder): only obstacle pixels inside it take part, so a ceiling or a
  /// beam above the vehicle is no cluster and boxes end at max_height. Default: all heights.
  float min_height = -std::numeric_limits<float>::infinity();
  float max_height = std::numeric_limits<float>::infinity();
};

/// Returns an empty string when the parameters are usable, else what is wrong.
std::string checkClusterParams(const ClusterParams& p);

/// One object. Geometry in the target frame of the detector (base_link).
struct ObstacleCluster {
  std::uint32_t id = 0;                                ///< index in ClusterResult::clusters
  std::size_t pixels = 0;                              ///< range-image points (what min/max_points count)
  std::size_t points = 0;                              ///< input points labelled with this cluster (>= pixels when a
                                                       ///< projected image kept one of several points per pixel)
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< mean of the pixels' points
  Eigen::Vector3f min = Eigen::Vector3f::Zero();       ///< axis-aligned box, target frame
  Eigen::Vector3f max = Eigen::Vector3f::Zero();
};

struct ClusterResult {
  std::vector<ObstacleCluster> clusters;
  cv::Mat pixel_cluster;                    ///< CV_32S per pixel: cluster id, -1 none
  std::vector<std::int32_t> point_cluster;  ///< per input point (cloud order): cluster id, -1 none
  std::size_t groups = 0;                   ///< connected groups before the min/max filter
};

/// Union-find over obstacle pixels: each pixel is joined with its right neighbour (the 360
/// degree seam wraps) and the one below when both are obstacles and close (ClusterParams),
/// 4-connected; when that neighbour is no obstacle (ground, invalid), with the next pixel in
/// the same direction instead, so a one-pixel hole does not cut an object in two. Only pixels
/// labelled kObstacle take part. Buffers are reused across calls. (Done as a scan in image
/// order: a pixel takes the label of its left or upper partner, or a new one; labels that
/// meet are joined, the smaller wins. The groups, and so the ids, are those of the rule.)
class ObstacleClusterer {
 public:
  explicit ObstacleClusterer(const ClusterParams& params = ClusterParams());

  /// Throws InvalidInput (keeping the old ones) when the parameters are unusable.
  void setParams(const ClusterParams& params);
  const ClusterParams& params() const { return params_; }

  /// `sensor_to_target` is the transform detect() got (the clusters' boxes are in it).
  /// `wrap_columns` false: the image's first and last column are no neighbours.
  const ClusterResult& cluster(const Result& result, const Eigen::Isometry3f& sensor_to_target,
                               bool wrap_columns = true);
  const ClusterResult& result() const { return out_; }

  /// Wall time of each stage of the last cluster() (steady_clock, ms), for diagnostics and
  /// hfsd_bench: "members" (obstacle pixels within the height band), "labels" (links and
  /// labels, scanning the image), "geometry" (groups, ids, pixel ids and the clusters' boxes
  /// and centroids), "points" (ids of the input points).
  const StageTimes& stageMs() const { return stage_ms_; }

 private:
  // cluster()'s stages: members, labels (returns how many), geometry, points.
  void findMembers(const Result& result);
  std::int32_t labelMembers(const Result& result, bool wrap_columns);
  void clusterGeometry(const Result& result, const Eigen::Isometry3f& sensor_to_target, std::int32_t n_labels);
  void clusterPoints(const Result& result);

  ClusterParams params_;
  ClusterResult out_;
  std::vector<std::uint8_t> member_;       // per pixel: 1 an obstacle pixel that takes part
  std::vector<std::int32_t> links_;        // one row: which partners (left, up) a pixel joins
  std::vector<std::int32_t> wide_;         // three rows of member flags as ints, a row of zeros
  std::vector<std::int32_t> index_;        // one row: the columns of its members
  std::vector<float> dir_;                 // three rows of unit ray directions (x, y, z planes)
  std::vector<std::int32_t> parent_;       // union-find forest over labels (a parent <= its child)
  std::vector<std::int32_t> count_;        // per label: pixels, then per root the group size
  std::vector<std::int32_t> label_id_;     // per label: cluster id (-1 rejected)
  std::vector<Eigen::Vector3d> sums_;      // per cluster
  std::vector<std::int32_t> point_count_;  // four interleaved point counts per cluster (+1: none)
  std::vector<float> col_ground_z_;        // per column: last ground height walking up the image
  StageTimes stage_ms_;
};

}  // namespace hfsd
