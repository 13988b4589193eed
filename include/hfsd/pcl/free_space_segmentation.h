// hfsd as a PCL segmentation class: a thin face over hfsd::FreeSpaceDetector (the same core
// as the nodelet) for programs that hold their clouds in pcl::PointCloud<PointT>.
//
//   hfsd::FreeSpaceSegmentation<pcl::PointXYZI> seg;
//   seg.setInputCloud(cloud);                       // organized or unorganized
//   seg.setSensorTransform(sensor_to_base_link);    // z up in the target frame
//   pcl::PointIndices ground, obstacles;
//   seg.segment(ground, obstacles);                 // invalid points are in neither
//
// Precompiled for pcl::PointXYZ, PointXYZI, PointXYZRGB, PointXYZL, PointNormal and
// hfsd::PointOuster. Any other point type with members x, y, z (float or double): define
// PCL_NO_PRECOMPILE before including this header, or include
// "hfsd/pcl/impl/free_space_segmentation.hpp" as well (PCL's convention).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <pcl/PointIndices.h>
#include <pcl/pcl_base.h>
#include <pcl/pcl_macros.h>
#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/params.hpp"

namespace hfsd {

/// The point of ouster-ros (`ouster_ros::Point`, 48 bytes): x y z (+pad) @0, intensity @16,
/// t @20 (ns since the start of the scan), reflectivity @24, ring @26, ambient @28, range @32
/// (mm). Same layout as hfsd::sim::PointLayout::OusterRos48.
struct EIGEN_ALIGN16 PointOuster {
  PCL_ADD_POINT4D;
  float intensity;
  std::uint32_t t;
  std::uint16_t reflectivity;
  std::uint16_t ring;
  std::uint16_t ambient;
  std::uint32_t range;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

/// Free-space (ground) / obstacle segmentation of one LiDAR scan with height change features.
///
/// Input: setInputCloud() with an organized (height > 1: the cloud is the range image, rows =
/// beams, e.g. Ouster) or unorganized (height == 1: spherically projected with
/// Params::sensor, e.g. Velodyne/KITTI) cloud; setSensorTransform() maps the cloud's frame
/// into a frame whose z is up (base_link). The cloud memory is read in place (no copy).
///
/// setIndices() restricts the work to the points given:
///  - organized clouds keep their image structure: points not indexed are treated as "no
///    return" (exactly as if they were NaN), so rows stay beams and columns azimuths. A point
///    next to a non-indexed one has an incomplete Scharr stencil, hence no normal (in the
///    `paper` method: an obstacle), just like next to a real no-return.
///  - unorganized clouds: the indexed points are copied (x, y, z only, in index order, into a
///    buffer reused across calls) and projected alone; RowSource::FiringOrder needs the
///    indices to keep the firing order.
/// Out-of-range indices are an error; duplicates are reported once.
///
/// Output: segment() fills `ground` and `obstacles` with indices into the input cloud, in cloud
/// order (in the order of the indices when setIndices() was used). Invalid points (NaN, Inf,
/// (0, 0, 0), range outside [min_range, max_range], below-ground reflections of the local
/// method, and points not indexed) are in neither. The headers are the input's.
///
/// Errors follow PCL's convention: a missing or empty input, an inconsistent cloud (width *
/// height != size) or a cloud the core refuses (e.g. ProjectionMode::Organized with an
/// unorganized cloud, a non-finite transform) make segment() print a PCL_ERROR naming the
/// problem and return false with both outputs empty; it does not throw for them.
/// Configuration errors are reported at the call: setParams() and setSensorTransform(Affine3f)
/// throw hfsd::InvalidInput and keep the previous value.
///
/// Buffers (range image, normals, copies for indices) are reused: keep one instance per
/// sensor stream and thread. Not thread-safe.
template <typename PointT>
class FreeSpaceSegmentation : public pcl::PCLBase<PointT> {
 public:
  using PointCloud = pcl::PointCloud<PointT>;
  using PointCloudConstPtr = typename PointCloud::ConstPtr;
  using Ptr = std::shared_ptr<FreeSpaceSegmentation<PointT>>;
  using ConstPtr = std::shared_ptr<const FreeSpaceSegmentation<PointT>>;

  /// Default parameters: hfsd::Params() (method local) with keep_normals = false,
  /// because this class returns indices, not images.
  FreeSpaceSegmentation();
  /// Throws hfsd::InvalidInput when `params` are unusable.
  explicit FreeSpaceSegmentation(const Params& params);
  ~FreeSpaceSegmentation() override = default;

  /// Replaces the parameters (the same struct as the nodelet's); throws hfsd::InvalidInput
  /// naming the bad parameter and keeps the old ones.
  void setParams(const Params& params);
  const Params& getParams() const { return detector_.params(); }

  /// Cloud frame -> a frame whose z is up (e.g. os_sensor -> base_link). Default: identity.
  void setSensorTransform(const Eigen::Isometry3f& sensor_to_target) { sensor_to_target_ = sensor_to_target; }
  /// The same from an Affine3f (what pcl::getTransformation and tf2 conversions give); throws
  /// hfsd::InvalidInput unless the linear part is a rotation (no scale, shear or mirror).
  void setSensorTransform(const Eigen::Affine3f& sensor_to_target);
  const Eigen::Isometry3f& getSensorTransform() const { return sensor_to_target_; }

  /// Segments the input (restricted to the indices, if set). Returns false, with both outputs
  /// empty and a PCL_ERROR printed, when there is nothing usable to segment (see above); an
  /// empty index set is not an error (true, both outputs empty).
  bool segment(pcl::PointIndices& ground, pcl::PointIndices& obstacles);
  /// The same, and `drivable`: the ground points of the paved surface (label kGround), the
  /// ground without its terrain (kTerrain: grass, soil; Params::terrain_class). `ground`
  /// holds both. A point type with a float `intensity` member gives the terrain cue its
  /// intensity; one with a `ring` member (an integer or a float: velodyne_pointcloud's, Hesai's,
  /// ouster_ros::Point) gives an unorganized cloud its image rows (Params::row_source ring,
  /// or auto).
  bool segment(pcl::PointIndices& ground, pcl::PointIndices& obstacles, pcl::PointIndices& drivable);

  /// Everything the core made in the last successful segment(): the range image, per-pixel
  /// labels, mu_V / sigma_V. Its point_labels are in the order of the points the core saw:
  /// cloud order, except for an unorganized cloud with indices (then: the deduplicated
  /// indices' order).
  const Result& getResult() const { return detector_.result(); }

 protected:
  using pcl::PCLBase<PointT>::input_;
  using pcl::PCLBase<PointT>::indices_;
  using pcl::PCLBase<PointT>::fake_indices_;
  using pcl::PCLBase<PointT>::initCompute;
  using pcl::PCLBase<PointT>::deinitCompute;

 private:
  /// The core's view of the whole input cloud, in place.
  CloudView inputView() const;
  /// Runs the core; throws hfsd::InvalidInput on a cloud it refuses.
  bool segment(pcl::PointIndices& ground, pcl::PointIndices& obstacles, pcl::PointIndices* drivable);
  bool run(pcl::PointIndices& ground, pcl::PointIndices& obstacles, pcl::PointIndices* drivable);

  FreeSpaceDetector detector_;
  Eigen::Isometry3f sensor_to_target_ = Eigen::Isometry3f::Identity();
  std::vector<float> xyz_;           // x y z (intensity, ring) of the indexed points (or NaN), reused
  std::vector<std::uint8_t> taken_;  // per cloud point: already indexed (dedup), reused
  std::vector<pcl::index_t> order_;  // the deduplicated indices, reused
};

}  // namespace hfsd

POINT_CLOUD_REGISTER_POINT_STRUCT(hfsd::PointOuster,
                                  (float, x, x)(float, y, y)(float, z, z)(float, intensity, intensity)(
                                      std::uint32_t, t, t)(std::uint16_t, reflectivity,
                                                           reflectivity)(std::uint16_t, ring,
                                                                         ring)(std::uint16_t, ambient,
                                                                               ambient)(std::uint32_t, range, range))

#ifdef PCL_NO_PRECOMPILE
#include "hfsd/pcl/impl/free_space_segmentation.hpp"
#else
// Compiled once in libhfsd_pcl (src/pcl/free_space_segmentation.cpp).
extern template class pcl::PCLBase<hfsd::PointOuster>;
namespace hfsd {
extern template class FreeSpaceSegmentation<pcl::PointXYZ>;
extern template class FreeSpaceSegmentation<pcl::PointXYZI>;
extern template class FreeSpaceSegmentation<pcl::PointXYZRGB>;
extern template class FreeSpaceSegmentation<pcl::PointXYZL>;
extern template class FreeSpaceSegmentation<pcl::PointNormal>;
extern template class FreeSpaceSegmentation<PointOuster>;
}  // namespace hfsd
#endif
