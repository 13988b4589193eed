#include "tools/eval/ransac_baseline.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/range_image.hpp"

namespace hfsd {
namespace eval {

struct RansacBaseline::Impl {
  RansacOptions options;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  std::vector<std::int32_t> input_index;  ///< PCL point -> input point
  std::size_t n_input = 0;
  std::vector<std::uint8_t> labels;
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  Eigen::Vector4f plane = Eigen::Vector4f::Zero();
};

RansacBaseline::RansacBaseline(const RansacOptions& options) : impl_(new Impl) { impl_->options = options; }
RansacBaseline::~RansacBaseline() = default;

void RansacBaseline::setInput(const hfsd::CloudView& cloud) {
  hfsd::validateCloud(cloud);
  Impl& m = *impl_;
  m.n_input = cloud.size();
  m.cloud->clear();
  m.cloud->reserve(m.n_input);
  m.input_index.clear();
  m.input_index.reserve(m.n_input);
  std::int32_t i = 0;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    for (std::uint32_t c = 0; c < cloud.width; ++c, ++i) {
      const std::uint8_t* pt = cloud.point(r, c);
      const float x = hfsd::readField(pt, cloud.x), y = hfsd::readField(pt, cloud.y), z = hfsd::readField(pt, cloud.z);
      float range = 0.0F;
      if (!hfsd::isValidReturn(x, y, z, m.options.min_range, m.options.max_range, range)) continue;
      m.cloud->push_back(pcl::PointXYZ(x, y, z));
      m.input_index.push_back(i);
    }
  }
}

const std::vector<std::uint8_t>& RansacBaseline::segment() {
  Impl& m = *impl_;
  m.labels.assign(m.n_input, hfsd::kInvalid);
  for (const std::int32_t i : m.input_index) m.labels[static_cast<std::size_t>(i)] = hfsd::kObstacle;
  m.inliers.indices.clear();
  m.plane.setZero();
  if (m.cloud->size() < 3) return m.labels;

  // random = false: PCL seeds the sampler with 12345 on every call, so runs repeat exactly.
  pcl::SACSegmentation<pcl::PointXYZ> seg(false);
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(m.options.distance_threshold);
  seg.setMaxIterations(m.options.max_iterations);
  seg.setInputCloud(m.cloud);
  seg.segment(m.inliers, m.coefficients);
  if (m.coefficients.values.size() == 4) {
    m.plane = Eigen::Vector4f(m.coefficients.values[0], m.coefficients.values[1], m.coefficients.values[2],
                              m.coefficients.values[3]);
  }
  for (const int k : m.inliers.indices) {
    m.labels[static_cast<std::size_t>(m.input_index[static_cast<std::size_t>(k)])] = hfsd::kGround;
  }
  return m.labels;
}

const std::vector<std::uint8_t>& RansacBaseline::pointLabels() const { return impl_->labels; }
Eigen::Vector4f RansacBaseline::plane() const { return impl_->plane; }
std::size_t RansacBaseline::inliers() const { return impl_->inliers.indices.size(); }
std::size_t RansacBaseline::validPoints() const { return impl_->cloud->size(); }

}  // namespace eval
}  // namespace hfsd
