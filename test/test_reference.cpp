// The fast paper pipeline (blocked projection with a polynomial atan2, fused normal kernel)
// against a reference built from the plain pieces: SphericalProjection::project per point
// with std::atan2 / std::asin, OpenCV's Scharr (computeSurfaceNormals), an Eigen rotation
// and eq. 7-8 written out. Labels must be identical on the shared KITTI frames and on
// simulated scenes.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/surface_normals.hpp"
#include "sim/simulator.hpp"
#include "test_inputs.hpp"

namespace {

using hfsd::Params;

// Per-point paper labels from the reference pieces, the range image built point by point.
std::vector<std::uint8_t> referencePaperLabels(const hfsd::CloudView& cloud, const Params& p,
                                               const Eigen::Isometry3f& T) {
  hfsd::RangeImage img;
  const int rows = p.sensor.rows, cols = p.sensor.cols;
  const bool spherical = cloud.height == 1;
  const int h = spherical ? rows : static_cast<int>(cloud.height);
  const int w = spherical ? cols : static_cast<int>(cloud.width);
  for (cv::Mat* m : {&img.x, &img.y, &img.z, &img.range}) m->create(h, w, CV_32F), m->setTo(0);
  img.valid.create(h, w, CV_8U);
  img.valid.setTo(0);
  img.point_pixel.assign(cloud.size(), -1);
  const hfsd::SphericalProjection proj(p.sensor);
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    for (std::uint32_t c = 0; c < cloud.width; ++c, ++i) {
      const std::uint8_t* pt = cloud.point(r, c);
      const float x = hfsd::readField(pt, cloud.x), y = hfsd::readField(pt, cloud.y), z = hfsd::readField(pt, cloud.z);
      const float rng = std::sqrt(x * x + y * y + z * z);
      if (!std::isfinite(rng) || !(rng > 0.0F) || rng < p.min_range || rng > p.max_range) continue;
      int row = static_cast<int>(r), col = static_cast<int>(c);
      if (spherical) proj.project(x, y, z, row, col);
      const int pix = row * w + col;
      img.point_pixel[i] = pix;
      if (img.valid.ptr<std::uint8_t>()[pix] && img.range.ptr<float>()[pix] <= rng) continue;
      img.x.ptr<float>()[pix] = x;
      img.y.ptr<float>()[pix] = y;
      img.z.ptr<float>()[pix] = z;
      img.range.ptr<float>()[pix] = rng;
      img.valid.ptr<std::uint8_t>()[pix] = 255;
    }
  }
  cv::Mat n, has;
  hfsd::computeSurfaceNormals(img, n, has);
  std::vector<std::uint8_t> pix_label(static_cast<std::size_t>(h * w), hfsd::kInvalid);
  std::vector<float> zt(pix_label.size(), 0.0F);
  double sum = 0, sum_sq = 0;
  std::size_t nv = 0;
  for (int k = 0; k < h * w; ++k) {
    if (!img.valid.ptr<std::uint8_t>()[k]) continue;
    const Eigen::Vector3f q(img.x.ptr<float>()[k], img.y.ptr<float>()[k], img.z.ptr<float>()[k]);
    zt[k] = (T * q).z();
    pix_label[k] = hfsd::kObstacle;
    if (!has.ptr<std::uint8_t>()[k]) continue;
    const cv::Vec3f nn = n.ptr<cv::Vec3f>()[k];
    const float cz = (T.linear() * Eigen::Vector3f(nn[0], nn[1], nn[2])).z();
    if (std::abs(cz) >= p.normal_z_min) {  // eq. 7
      pix_label[k] = hfsd::kGround;
      sum += zt[k];
      sum_sq += static_cast<double>(zt[k]) * zt[k];
      ++nv;
    }
  }
  const double mu = nv ? sum / nv : 0.0;
  const double var = nv ? sum_sq / nv - mu * mu : 0.0;
  const double band = p.sigma_factor * (var > 0 ? std::sqrt(var) : 0.0);
  for (int k = 0; k < h * w; ++k) {  // eq. 8
    if (pix_label[k] != hfsd::kGround) continue;
    const double d = std::abs(zt[k] - mu);
    if (!(d < band || (band == 0.0 && d == 0.0))) pix_label[k] = hfsd::kObstacle;
  }
  std::vector<std::uint8_t> out(cloud.size());
  for (std::size_t k = 0; k < cloud.size(); ++k) {
    out[k] = img.point_pixel[k] < 0 ? static_cast<std::uint8_t>(hfsd::kInvalid)
                                    : pix_label[static_cast<std::size_t>(img.point_pixel[k])];
  }
  return out;
}

std::size_t differences(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) n += a[i] != b[i];
  return n;
}

Params paperInclination() {
  Params p;
  p.method = hfsd::Method::Paper;
  p.row_source = hfsd::RowSource::Inclination;  // the K matrix, as the reference
  return p;
}

TEST(ReferencePaper, IdenticalOnSimulatedScenes) {
  for (const char* scene_name : {"hall", "yard"}) {
    for (const char* sensor : {"os0-128", "hdl64"}) {
      const hfsd_test::SimScan scan = hfsd_test::noisyScan(scene_name, sensor, 2);
      const hfsd::sim::SimCloud& cloud = scan.cloud;
      const hfsd::sim::PackedCloud& packed = scan.packed;
      Params p = paperInclination();
      p.sensor = hfsd::sim::sensorSpec(sensor).model;
      hfsd::FreeSpaceDetector det(p);
      const auto& fast = det.detect(packed.view(), cloud.sensor_to_base).point_labels;
      const auto ref = referencePaperLabels(packed.view(), p, cloud.sensor_to_base);
      EXPECT_EQ(differences(fast, ref), 0U) << scene_name << " " << sensor;
      EXPECT_GT(det.result().n_ground, 1000U);
    }
  }
}

TEST(ReferencePaper, IdenticalOnSharedKittiFrames) {
  int frames = 0;
  for (int f = 0; f < 6; ++f) {
    std::vector<char> bin;
    if (!hfsd_test::readKittiScan(f, bin)) continue;
    const hfsd::CloudView view = hfsd_test::kittiView(bin);
    const Eigen::Isometry3f T = hfsd_test::kittiSensorToBase();
    const Params p = paperInclination();
    hfsd::FreeSpaceDetector det(p);
    const auto& fast = det.detect(view, T).point_labels;
    EXPECT_EQ(differences(fast, referencePaperLabels(view, p, T)), 0U) << hfsd_test::kittiName(f);
    ++frames;
  }
  if (frames == 0) {
    GTEST_SKIP() << "no KITTI data at " << hfsd_test::kittiSequence00() << " (../shared/data is absent in this clone)";
  }
  EXPECT_EQ(frames, 6);
}

}  // namespace
