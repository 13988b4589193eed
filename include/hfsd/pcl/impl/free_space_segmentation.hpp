// Template definitions of hfsd::FreeSpaceSegmentation. Include this (or define
// PCL_NO_PRECOMPILE before free_space_segmentation.h) to use a point type that libhfsd_pcl
// does not precompile.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#include <pcl/console/print.h>
#include <pcl/impl/pcl_base.hpp>
#include <pcl/type_traits.h>

#include "hfsd/cloud_view.hpp"
#include "hfsd/pcl/free_space_segmentation.h"

namespace hfsd {
namespace pcl_detail {

template <typename T>
constexpr FieldType coordinateType() {
  static_assert(std::is_same<T, float>::value || std::is_same<T, double>::value,
                "hfsd::FreeSpaceSegmentation: the point type's x, y, z must be float or double");
  return std::is_same<T, double>::value ? FieldType::Float64 : FieldType::Float32;
}

template <typename PointT>
using CoordinateT = std::remove_cv_t<std::remove_reference_t<decltype(std::declval<const PointT&>().x)>>;

// Byte offset of a member inside its point. Taken from addresses rather than offsetof, which
// is only guaranteed for standard-layout types (PCL's points hold x, y, z in an anonymous union).
template <typename PointT, typename M>
std::uint32_t memberOffset(const PointT& p, const M& member) {
  return static_cast<std::uint32_t>(reinterpret_cast<const std::uint8_t*>(&member) -
                                    reinterpret_cast<const std::uint8_t*>(&p));
}

inline Params segmentationDefaults() {
  Params p;
  p.keep_normals = false;  // the class returns indices, not images
  return p;
}

// A point type with a float member `intensity` (pcl::PointXYZI, PointXYZINormal, ...): the
// terrain cue's intensity.
template <typename T, typename = void>
struct HasFloatIntensity : std::false_type {};
template <typename T>
struct HasFloatIntensity<T, std::void_t<decltype(std::declval<const T&>().intensity)>>
    : std::is_same<std::decay_t<decltype(std::declval<const T&>().intensity)>, float> {};

// A point type with a member `ring` (velodyne_pointcloud's PointXYZIR, ouster_ros::Point,
// Hesai's points) of a type a PointField can describe (pcl::traits::asEnum) and FieldType holds
// (any integer type of up to 32 bits, float, double): the image row with row_source ring / auto.
template <typename T>
using MemberT = std::remove_cv_t<std::remove_reference_t<T>>;
template <typename T, typename = void>
struct HasRing : std::false_type {};
template <typename T>
struct HasRing<T, std::void_t<decltype(pcl::traits::asEnum<MemberT<decltype(std::declval<const T&>().ring)>>::value)>> {
  using R = MemberT<decltype(std::declval<const T&>().ring)>;
  static constexpr bool value =  // the types FieldType has: no bool, no 64-bit integers
      std::is_floating_point<R>::value ||
      (std::is_integral<R>::value && sizeof(R) <= 4 && !std::is_same<R, bool>::value);
};

}  // namespace pcl_detail

template <typename PointT>
FreeSpaceSegmentation<PointT>::FreeSpaceSegmentation() : detector_(pcl_detail::segmentationDefaults()) {}

template <typename PointT>
FreeSpaceSegmentation<PointT>::FreeSpaceSegmentation(const Params& params) : detector_(params) {}

template <typename PointT>
void FreeSpaceSegmentation<PointT>::setParams(const Params& params) {
  detector_.setParams(params);
}

template <typename PointT>
void FreeSpaceSegmentation<PointT>::setSensorTransform(const Eigen::Affine3f& sensor_to_target) {
  if (!sensor_to_target.matrix().allFinite()) throw InvalidInput("sensor transform is not finite");
  const Eigen::Matrix3f r = sensor_to_target.linear();
  const float off_identity = (r.transpose() * r - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff();
  if (off_identity > 1e-3F || r.determinant() <= 0.0F) {
    throw InvalidInput("sensor transform is not rigid: its linear part is not a rotation (scale, shear or mirror)");
  }
  Eigen::Isometry3f iso = Eigen::Isometry3f::Identity();
  iso.linear() = r;
  iso.translation() = sensor_to_target.translation();
  sensor_to_target_ = iso;
}

template <typename PointT>
CloudView FreeSpaceSegmentation<PointT>::inputView() const {
  const PointCloud& cloud = *input_;
  const PointT& p0 = cloud.points.front();
  constexpr FieldType type = pcl_detail::coordinateType<pcl_detail::CoordinateT<PointT>>();
  CloudView v;
  v.data = reinterpret_cast<const std::uint8_t*>(cloud.points.data());
  v.data_size = cloud.points.size() * sizeof(PointT);
  v.width = cloud.width;
  v.height = cloud.height;
  v.point_step = static_cast<std::uint32_t>(sizeof(PointT));
  v.row_step = static_cast<std::uint32_t>(static_cast<std::size_t>(cloud.width) * sizeof(PointT));
  v.x = FieldLayout{pcl_detail::memberOffset(p0, p0.x), type, true};
  v.y = FieldLayout{pcl_detail::memberOffset(p0, p0.y), type, true};
  v.z = FieldLayout{pcl_detail::memberOffset(p0, p0.z), type, true};
  if constexpr (pcl_detail::HasFloatIntensity<PointT>::value) {
    v.intensity = FieldLayout{pcl_detail::memberOffset(p0, p0.intensity), FieldType::Float32, true};
  }
  if constexpr (pcl_detail::HasRing<PointT>::value) {
    using R = typename pcl_detail::HasRing<PointT>::R;
    v.ring = FieldLayout{pcl_detail::memberOffset(p0, p0.ring), FieldType::Float32, true};
    fieldTypeOfDatatype(pcl::traits::asEnum<R>::value, v.ring.type);  // the PointField code's type
  }
  return v;
}

template <typename PointT>
bool FreeSpaceSegmentation<PointT>::segment(pcl::PointIndices& ground, pcl::PointIndices& obstacles) {
  return segment(ground, obstacles, nullptr);
}

template <typename PointT>
bool FreeSpaceSegmentation<PointT>::segment(pcl::PointIndices& ground, pcl::PointIndices& obstacles,
                                            pcl::PointIndices& drivable) {
  return segment(ground, obstacles, &drivable);
}

template <typename PointT>
bool FreeSpaceSegmentation<PointT>::segment(pcl::PointIndices& ground, pcl::PointIndices& obstacles,
                                            pcl::PointIndices* drivable) {
  ground.indices.clear();
  obstacles.indices.clear();
  if (drivable) drivable->indices.clear();
  if (!input_) {
    PCL_ERROR("[hfsd::FreeSpaceSegmentation::segment] No input cloud: call setInputCloud() first.\n");
    return false;
  }
  ground.header = obstacles.header = input_->header;
  if (input_->empty()) {
    PCL_ERROR("[hfsd::FreeSpaceSegmentation::segment] The input cloud is empty (width %u, height %u).\n", input_->width,
              input_->height);
    return false;
  }
  if (static_cast<std::size_t>(input_->width) * input_->height != input_->size()) {
    PCL_ERROR("[hfsd::FreeSpaceSegmentation::segment] Inconsistent input cloud: width %u * height %u != %zu points.\n",
              input_->width, input_->height, input_->size());
    return false;
  }
  if (!initCompute()) return false;
  bool ok = false;
  try {
    ok = run(ground, obstacles, drivable);
  } catch (const InvalidInput& e) {
    PCL_ERROR("[hfsd::FreeSpaceSegmentation::segment] %s\n", e.what());
    ok = false;
  }
  if (!ok) {
    ground.indices.clear();
    obstacles.indices.clear();
    if (drivable) drivable->indices.clear();
  }
  deinitCompute();
  return ok;
}

template <typename PointT>
bool FreeSpaceSegmentation<PointT>::run(pcl::PointIndices& ground, pcl::PointIndices& obstacles,
                                        pcl::PointIndices* drivable) {
  const PointCloud& cloud = *input_;
  const std::size_t n = cloud.size();

  if (fake_indices_) {  // no indices given: the whole cloud, in place
    const Result& res = detector_.detect(inputView(), sensor_to_target_);
    ground.indices.reserve(res.n_ground);
    obstacles.indices.reserve(res.n_obstacle);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t l = res.point_labels[i];
      if (isGround(l))
        ground.indices.push_back(static_cast<pcl::index_t>(i));
      else if (l == kObstacle)
        obstacles.indices.push_back(static_cast<pcl::index_t>(i));
      if (drivable && l == kGround) drivable->indices.push_back(static_cast<pcl::index_t>(i));
    }
    return true;
  }

  // Indices given: check and deduplicate them, keeping their order.
  taken_.assign(n, 0);
  order_.clear();
  order_.reserve(indices_->size());
  for (const pcl::index_t idx : *indices_) {
    if (idx < 0 || static_cast<std::size_t>(idx) >= n) {
      PCL_ERROR("[hfsd::FreeSpaceSegmentation::segment] Index %d is outside the input cloud of %zu points.\n",
                static_cast<int>(idx), n);
      return false;
    }
    if (!taken_[idx]) {
      taken_[idx] = 1;
      order_.push_back(idx);
    }
  }
  if (order_.empty()) return true;  // nothing asked for, nothing to do

  const float nan = std::numeric_limits<float>::quiet_NaN();
  const bool organized = cloud.height > 1;
  const std::size_t m = organized ? n : order_.size();
  // Organized: the full image with non-indexed points as no-returns (NaN). Unorganized: the
  // indexed points alone, in index order. x y z, then the intensity and the ring (as a float)
  // where the point type has them.
  constexpr bool kIntensity = pcl_detail::HasFloatIntensity<PointT>::value;
  constexpr bool kRing = pcl_detail::HasRing<PointT>::value;
  constexpr std::uint32_t stride = 3 + (kIntensity ? 1 : 0) + (kRing ? 1 : 0);
  xyz_.assign(stride * m, nan);
  for (std::size_t k = 0; k < order_.size(); ++k) {
    const PointT& p = cloud.points[static_cast<std::size_t>(order_[k])];
    float* dst = &xyz_[stride * (organized ? static_cast<std::size_t>(order_[k]) : k)];
    dst[0] = static_cast<float>(p.x);
    dst[1] = static_cast<float>(p.y);
    dst[2] = static_cast<float>(p.z);
    if constexpr (kIntensity) dst[3] = p.intensity;
    if constexpr (kRing) dst[stride - 1] = static_cast<float>(p.ring);
  }
  CloudView view = packedFloatView(xyz_.data(), m, stride, organized ? cloud.height : 1);
  view.intensity = kIntensity ? FieldLayout{12, FieldType::Float32, true} : FieldLayout{};  // not the ring
  if constexpr (kRing) view.ring = FieldLayout{4 * (stride - 1), FieldType::Float32, true};
  const Result& res = detector_.detect(view, sensor_to_target_);
  for (std::size_t k = 0; k < order_.size(); ++k) {
    const std::uint8_t l = res.point_labels[organized ? static_cast<std::size_t>(order_[k]) : k];
    if (isGround(l))
      ground.indices.push_back(order_[k]);
    else if (l == kObstacle)
      obstacles.indices.push_back(order_[k]);
    if (drivable && l == kGround) drivable->indices.push_back(order_[k]);
  }
  return true;
}

}  // namespace hfsd
