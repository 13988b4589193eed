// H-FSD: height change features (eq. 6-8) and the whole pipeline (range image, surface
// normals: hfsd/surface_normals.hpp). Pure C++ (OpenCV + Eigen), no ROS.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "hfsd/cloud_view.hpp"
#include "hfsd/params.hpp"
#include "hfsd/range_image.hpp"
#include "hfsd/stage_times.hpp"

namespace hfsd {

/// Per-pixel and per-point labels. Ground is split by its surface (method local): kGround is
/// paved, drivable ground (asphalt, concrete, markings); kTerrain is ground that is rough or
/// unpaved (grass, soil, gravel). Both are ground (isGround()).
enum Label : std::uint8_t { kInvalid = 0, kGround = 1, kObstacle = 2, kTerrain = 3 };

/// True for both ground labels (kGround: paved, kTerrain).
constexpr bool isGround(std::uint8_t label) { return label == kGround || label == kTerrain; }

/// Everything the detector made for one cloud. Buffers are reused across clouds.
struct Result {
  RangeImage image;     ///< I_xyz (sensor frame), validity, point -> pixel
  cv::Mat normals;      ///< CV_32FC3, unit normals in the target frame (zeros where none);
                        ///< only filled when Params::keep_normals
  cv::Mat normal_z;     ///< CV_32F, z of the unit normal in the target frame = cos(gamma), NaN where none
  cv::Mat has_normal;   ///< CV_8U 255/0
  cv::Mat z_target;     ///< CV_32F, z of each valid pixel in the target frame
  cv::Mat labels;       ///< CV_8U per pixel: kInvalid / kGround / kObstacle / kTerrain
  std::vector<std::uint8_t> point_labels;  ///< per input point (cloud order)

  // statistics of the last cloud
  std::size_t n_points = 0;     ///< input points
  std::size_t n_ground = 0;     ///< input points labelled ground (kGround or kTerrain)
  std::size_t n_terrain = 0;    ///< of those, the points labelled kTerrain
  std::size_t n_obstacle = 0;   ///< input points labelled obstacle
  std::size_t n_invalid = 0;    ///< input points labelled invalid
  std::size_t n_vertical = 0;   ///< pixels in V (|n_z| >= normal_z_min)
  double mu_v = 0.0;            ///< mean target-frame z over V
  double sigma_v = 0.0;         ///< standard deviation of target-frame z over V
  float ground_height = 0.0F;   ///< local: ground height at the vehicle the column walks start from
  /// local: mean intensity of the ground within Params::terrain_reference_range (the surface
  /// under the vehicle) the terrain cue compares with; 0 when the cloud has no intensity
  float reference_intensity = 0.0F;

  /// Wall time of each stage of the last detect() (steady_clock, ms): for diagnostics and
  /// hfsd_bench, never for decisions. Stages: "range_image" (buildRangeImage: projection or
  /// organized copy), "normals" (the fused normals kernel: heights, distances), "classify"
  /// (method paper or local on the image, ground height included), "point_labels" (pixel
  /// labels back to the input points, counts), "surface" (local: ground split into paved and
  /// terrain).
  StageTimes stage_ms;
};

class FreeSpaceDetector {
 public:
  /// Throws InvalidInput when the parameters are unusable.
  explicit FreeSpaceDetector(const Params& params = Params());

  /// Replaces the parameters; throws InvalidInput (and keeps the old ones) when unusable.
  void setParams(const Params& params);
  const Params& params() const { return params_; }

  /// Runs the whole method on one cloud. `sensor_to_target` maps sensor-frame points into
  /// the vehicle frame whose z is up (base_link). Throws InvalidInput on a bad cloud.
  /// The returned reference stays valid until the next call.
  const Result& detect(const CloudView& cloud,
                       const Eigen::Isometry3f& sensor_to_target = Eigen::Isometry3f::Identity());

  const Result& result() const { return result_; }

 private:
  void classifyPaper();
  void classifyLocal();
  // columns [c_begin, c_end); `obstacle`: the label of pixels on a run decided an obstacle
  void closeStepRuns(float min_length, int c_begin, int c_end, std::uint8_t obstacle);
  float estimateGroundHeight();
  void neighbourhoodGround();  // local, after the walk: Params::neighbour_band
  void consensusGround();      // local, after the neighbourhood
  void groundHeightsPadded();  // ground_z_ from the labels
  void labelPoints(const Eigen::Isometry3f& sensor_to_target);
  void classifySurface(const CloudView& cloud);  // local, last: kGround -> kTerrain (surface_class.cpp)
  // local, projected clouds: shared points [begin, end) of the image's list; returns how many
  // became ground
  std::size_t promoteSharedPoints(const Eigen::Isometry3f& sensor_to_target, std::size_t begin, std::size_t end);

  Params params_;
  Result result_;
  std::vector<float> col_z_, col_d_, col_run_, col_base_, col_g_, col_flat_;  // per-column state of the local method
  std::vector<std::uint8_t> col_has_run_;  // columns with a tentative run to resolve
  std::vector<std::uint8_t> col_open_;     // step runs: a run is open / its decision
  std::vector<float> col_lo_, col_hi_;     // step runs: extent of the open run
  std::vector<std::int32_t> blk_sum_, blk_cnt_, blk_hsum_, blk_hcnt_, blk_zero_;  // neighbourhood: ground height sums (mm) per row and block
  std::vector<float> blk_ref_;             // neighbourhood: 3 x 3 mean ground height per row and block
  std::vector<std::int32_t> blk_mm_, blk_flag_;  // neighbourhood: a row's ground heights (mm), flags, per band
  std::vector<float> ref_c_;
  std::vector<int> row_has_ref_;           // neighbourhood: blocks of the row with a mean               // neighbourhood: the row's block heights per column
  std::vector<float> edge_d_;              // neighbourhood: a row of -1 (no return) beyond the image's edge
  std::vector<std::uint8_t> edge_lab_;     // and its labels (kInvalid)
  cv::Mat ground_z_;  // local: height of each ground pixel, NaN elsewhere, with margins across the seam
  std::vector<float> nan_row_;  // local: a row of ground_z_ beyond the image's edge
  std::vector<std::uint8_t> ground_group_;  // local: per row, 1 where a group of 8 columns has a ground pixel
  cv::Mat dist_;  // horizontal distance of each pixel in the target frame, -1 where invalid (local method)
  std::vector<std::uint32_t> hist_;  // ground height histogram: bands x copies x (bins + 1)
  // surface class: per row and group of columns, sums of roughness, roughness samples,
  // intensity and ground pixels; per group, whether it is terrain; one row's roughness
  std::vector<float> sg_rough_, sg_nrough_, sg_int_, sg_nint_, sg_ground_;
  std::vector<std::uint8_t> sg_terrain_;
  std::vector<float> s_row_v_, s_row_w_, s_row_i_, s_row_g_;
};

}  // namespace hfsd
