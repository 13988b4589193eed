// H-FSD: height change features (eq. 6-8) and the whole pipeline (range image, surface
// normals: hfsd/surface_normals.hpp). Pure C++ (OpenCV + Eigen), no ROS.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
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
  RangeImage image;    ///< I_xyz (sensor frame), validity, point -> pixel
  cv::Mat normals;     ///< CV_32FC3, unit normals in the target frame (zeros where none);
                       ///< only filled when Params::keep_normals
  cv::Mat normal_z;    ///< CV_32F, z of the unit normal in the target frame = cos(gamma), NaN where none
  cv::Mat has_normal;  ///< CV_8U 255/0
  cv::Mat z_target;    ///< CV_32F, z of each valid pixel in the target frame
  cv::Mat labels;      ///< CV_8U per pixel: kInvalid / kGround / kObstacle / kTerrain
  std::vector<std::uint8_t> point_labels;  ///< per input point (cloud order)

  // statistics of the last cloud
  std::size_t n_points = 0;    ///< input points
  std::size_t n_ground = 0;    ///< input points labelled ground (kGround or kTerrain)
  std::size_t n_terrain = 0;   ///< of those, the points labelled kTerrain
  std::size_t n_obstacle = 0;  ///< input points labelled obstacle
  std::size_t n_invalid = 0;   ///< input points labelled invalid
  std::size_t n_vertical = 0;  ///< pixels in V (|n_z| >= normal_z_min)
  double mu_v = 0.0;           ///< mean target-frame z over V
  double sigma_v = 0.0;        ///< standard deviation of target-frame z over V
  float ground_height = 0.0F;  ///< local: ground height at the vehicle the column walks start from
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
  ~FreeSpaceDetector();
  /// A copy has the parameters, the last result (its cv::Mat images shared with the
  /// original's: cv::Mat copies are shallow) and scratch buffers of its own.
  FreeSpaceDetector(const FreeSpaceDetector& other);
  FreeSpaceDetector& operator=(const FreeSpaceDetector& other);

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
  struct Workspace;  // the stages' scratch buffers (src/core/detector_workspace.hpp)

  void classifyPaper();
  void classifyLocal();
  // columns [c_begin, c_end); `obstacle`: the label of pixels on a run decided an obstacle
  void closeStepRuns(float min_length, int c_begin, int c_end, std::uint8_t obstacle);
  float estimateGroundHeight();
  void neighbourhoodGround();  // local, after the walk: Params::neighbour_band
  void consensusGround();      // local, after the neighbourhood
  void groundHeightsPadded();  // ground_z_ from the labels
  void labelPoints(const Eigen::Isometry3f& sensor_to_target);
  // local, last: kGround -> kTerrain, rough low kObstacle -> kTerrain (surface_class.cpp)
  void classifySurface(const CloudView& cloud, const Eigen::Isometry3f& sensor_to_target);
  struct SurfacePass;  // its state and stages (surface_class.cpp)
  // local, after the surface class: steep obstacles continuing the ground -> kTerrain
  // (slope_terrain.cpp, Params::terrain_slope)
  void keepSteepTerrain(const Eigen::Isometry3f& sensor_to_target);
  // local, projected clouds: shared points [begin, end) of the image's list; returns how many
  // became ground
  std::size_t promoteSharedPoints(const Eigen::Isometry3f& sensor_to_target, std::size_t begin, std::size_t end);

  Params params_;
  Result result_;
  std::unique_ptr<Workspace> ws_;  // never null
};

}  // namespace hfsd
