// FreeSpaceDetector: the pipeline of detect() (range image, normals, one method, point
// labels, surface) and the point labels stage. The methods: paper_method.cpp,
// local_method.cpp (walk, step runs, neighbourhood), consensus.cpp, shared_points.cpp,
// surface_class.cpp.
#include "hfsd/free_space_detector.hpp"
#include "detector_workspace.hpp"
#include "simd.hpp"
#include "bands.hpp"
#include "height_histogram.hpp"
#include "normals_in_target.hpp"

#include <atomic>
#include <memory>
#include <cstring>

namespace hfsd {

FreeSpaceDetector::FreeSpaceDetector(const Params& params) : ws_(std::make_unique<Workspace>()) { setParams(params); }

FreeSpaceDetector::~FreeSpaceDetector() = default;

FreeSpaceDetector::FreeSpaceDetector(const FreeSpaceDetector& other)
    : params_(other.params_), result_(other.result_), ws_(std::make_unique<Workspace>()) {}

FreeSpaceDetector& FreeSpaceDetector::operator=(const FreeSpaceDetector& other) {
  params_ = other.params_;
  result_ = other.result_;
  return *this;
}

void FreeSpaceDetector::setParams(const Params& params) {
  validateParams(params);
  params_ = params;
}

const Result& FreeSpaceDetector::detect(const CloudView& cloud, const Eigen::Isometry3f& sensor_to_target) {
  if (!sensor_to_target.matrix().allFinite()) throw InvalidInput("sensor-to-target transform is not finite");
  Result& res = result_;
  StageTimer timer(res.stage_ms);
  detail::buildRangeImage(cloud, params_, res.image, ws_->shared_);
  timer.lap("range_image");
  // Eq. 2-6: normals and heights in the target frame, one fused sweep (for the local method
  // with the distances and the ground height histogram too).
  const bool local = params_.method == Method::Local;
  const bool histogram = local && params_.ground_search > 0.0F;
  detail::HeightHistogram hist = detail::histogramFor(params_);
  if (histogram) {
    const std::size_t bands = static_cast<std::size_t>(params_.threads);
    ws_->hist_.assign(bands * detail::kHistogramCopies * hist.stride(), 0);
    hist.counts = ws_->hist_.data();
  }
  detail::NormalsOptions options;
  options.max_range_ratio = local ? params_.stencil_range_ratio : 0.0F;
  options.threads = params_.threads;
  const detail::NormalsOutputs outputs{res.normal_z,
                                       res.has_normal,
                                       res.z_target,
                                       params_.keep_normals ? &res.normals : nullptr,
                                       local ? &ws_->dist_ : nullptr,
                                       histogram ? &hist : nullptr};
  detail::computeNormalsInTarget(res.image, sensor_to_target, options, outputs);
  if (!params_.keep_normals) res.normals.release();
  timer.lap("normals");
  res.labels.create(res.image.rows(), res.image.cols(), CV_8U);
  res.n_vertical = 0;
  res.mu_v = res.sigma_v = 0.0;
  switch (params_.method) {
    case Method::Paper: classifyPaper(); break;
    case Method::Local: classifyLocal(); break;
  }
  timer.lap("classify");
  labelPoints(sensor_to_target);
  timer.lap("point_labels");
  if (local) {
    classifySurface(cloud, sensor_to_target);
    keepSteepTerrain(sensor_to_target);
  } else {
    res.n_terrain = 0;
    res.reference_intensity = 0.0F;
  }
  timer.lap("surface");
  return res;
}

namespace {

HFSD_SIMD_CLONES void pointLabels(const std::int32_t* __restrict pix, const std::uint8_t* __restrict lab,
                                  std::uint8_t* __restrict out, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = pix[i] < 0 ? static_cast<std::uint8_t>(kInvalid) : lab[pix[i]];
}

HFSD_SIMD_CLONES void countLabels(const std::uint8_t* __restrict labels, std::size_t n, std::size_t& ground,
                                  std::size_t& obstacle) {
  std::uint32_t g = 0, o = 0;  // 32-bit lanes: n < 2^31 (a validated cloud)
  for (std::size_t i = 0; i < n; ++i) {
    g += labels[i] == kGround;
    o += labels[i] == kObstacle;
  }
  ground = g;
  obstacle = o;
}

}  // namespace

void FreeSpaceDetector::labelPoints(const Eigen::Isometry3f& sensor_to_target) {
  Result& res = result_;
  const auto& pix = res.image.point_pixel;
  res.point_labels.resize(pix.size());
  res.n_points = pix.size();
  res.n_ground = res.n_obstacle = 0;
  const std::uint8_t* lab = res.labels.ptr<std::uint8_t>();
  std::uint8_t* out = res.point_labels.data();
  const bool identity = res.image.identity;
  const bool shared = res.image.projected && params_.method == Method::Local;
  if (shared) groundHeightsPadded();  // of the final labels
  const std::int32_t* P = pix.data();
  std::atomic<std::size_t> n_ground{0}, n_obstacle{0};
  // Bands of points (at most 2^31 points: CloudView's width * height of a validated cloud).
  forBands(static_cast<int>(pix.size()), params_.threads, [&](int i0, int i1) {
    const std::size_t a = static_cast<std::size_t>(i0), b = static_cast<std::size_t>(i1);
    if (identity) {
      // The cloud is the image and invalid pixels are labelled kInvalid: a plain copy.
      std::memcpy(out + a, lab + a, b - a);
    } else {
      pointLabels(P + a, lab, out + a, b - a);
    }
    std::size_t g = 0, o = 0;
    countLabels(out + a, b - a, g, o);
    n_ground += g;
    n_obstacle += o;
  });
  if (shared) {
    std::atomic<std::size_t> promoted{0};
    forBands(static_cast<int>(res.image.n_shared), params_.threads,
             [&](int k0, int k1) { promoted += promoteSharedPoints(sensor_to_target, k0, k1); });
    n_ground += promoted;
    n_obstacle -= promoted;
  }
  res.n_ground = n_ground;
  res.n_obstacle = n_obstacle;
  res.n_invalid = res.n_points - n_ground - n_obstacle;
}

}  // namespace hfsd
