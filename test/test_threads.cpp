// Params::threads splits the stages into bands on OpenCV's thread pool: the results must not
// depend on it (same labels, statistics and ground height as one thread), and bad values are
// refused by name.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <tuple>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "hfsd/free_space_detector.hpp"
#include "sim/simulator.hpp"
#include "test_inputs.hpp"

namespace {

using hfsd::Params;

// Whether two planes hold the same bytes (NaN included).
bool sameBytes(const cv::Mat& a, const cv::Mat& b) {
  return a.size == b.size && a.type() == b.type() && a.isContinuous() && b.isContinuous() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

// Detects `view` with 1 and with `threads` bands and compares everything the detector reports.
// `one` (threads 1) may have run on other clouds before: its planes then hold their values
// until this cloud's are written.
void expectSameWithThreads(const hfsd::CloudView& view, Params p, const Eigen::Isometry3f& T, int threads,
                           const std::string& what, hfsd::FreeSpaceDetector* reused = nullptr) {
  p.threads = 1;
  hfsd::FreeSpaceDetector fresh(p);
  hfsd::FreeSpaceDetector& one = reused ? *reused : fresh;
  const hfsd::Result& a = one.detect(view, T);
  p.threads = threads;
  hfsd::FreeSpaceDetector many(p);
  const hfsd::Result& b = many.detect(view, T);
  // The image and the normals' planes, bit for bit.
  for (const auto& [name, pa, pb] :
       {std::tuple<const char*, const cv::Mat*, const cv::Mat*>{"x", &a.image.x, &b.image.x},
        {"y", &a.image.y, &b.image.y},
        {"z", &a.image.z, &b.image.z},
        {"valid", &a.image.valid, &b.image.valid},
        {"normal_z", &a.normal_z, &b.normal_z},
        {"has_normal", &a.has_normal, &b.has_normal},
        {"z_target", &a.z_target, &b.z_target}}) {
    EXPECT_TRUE(sameBytes(*pa, *pb)) << what << ": plane " << name;
  }
  ASSERT_EQ(a.point_labels.size(), b.point_labels.size()) << what;
  std::size_t diff = 0;
  for (std::size_t i = 0; i < a.point_labels.size(); ++i) diff += a.point_labels[i] != b.point_labels[i];
  EXPECT_EQ(diff, 0U) << what;
  EXPECT_EQ(cv::norm(a.labels, b.labels, cv::NORM_INF), 0.0) << what;
  EXPECT_EQ(cv::norm(a.image.range, b.image.range, cv::NORM_INF), 0.0) << what;
  EXPECT_EQ(a.image.point_pixel, b.image.point_pixel) << what;
  EXPECT_EQ(a.n_ground, b.n_ground) << what;
  EXPECT_EQ(a.n_obstacle, b.n_obstacle) << what;
  EXPECT_EQ(a.n_invalid, b.n_invalid) << what;
  EXPECT_EQ(a.mu_v, b.mu_v) << what;
  EXPECT_EQ(a.ground_height, b.ground_height) << what;
  EXPECT_GT(a.n_ground, std::min<std::size_t>(1000, view.size() / 20)) << what;  // ground to disagree about
}

class Threads : public ::testing::Test {
 protected:
  // Two workers: bands really run side by side (the bands outnumber them for threads > 2).
  void SetUp() override {
    saved_ = cv::getNumThreads();
    cv::setNumThreads(2);
  }
  void TearDown() override { cv::setNumThreads(saved_); }
  int saved_ = 0;
};

TEST_F(Threads, SameResultsOnSimulatedScenes) {
  for (const char* scene_name : {"hall", "yard"}) {
    for (const char* sensor : {"os0-128", "hdl64"}) {
      const hfsd_test::SimScan scan = hfsd_test::noisyScan(scene_name, sensor, 5);
      for (const hfsd::Method m : {hfsd::Method::Local, hfsd::Method::Paper}) {
        Params p;
        p.sensor = hfsd::sim::sensorSpec(sensor).model;
        p.method = m;
        for (const int threads : {2, 3, 7}) {  // even and uneven bands
          expectSameWithThreads(
              scan.packed.view(), p, scan.cloud.sensor_to_base, threads,
              std::string(scene_name) + " " + sensor + " " + hfsd::toString(m) + " threads " + std::to_string(threads));
        }
      }
    }
  }
}

// A detector that ran on another cloud before (its planes and scratch still hold that cloud's
// values) gives what a fresh one gives: no pixel is read before this cloud wrote it, at
// widths around the normals sweep's 256-column chunks.
TEST_F(Threads, ADetectorReusedOnAnotherCloudGivesTheSameResults) {
  const hfsd_test::SimScan hall = hfsd_test::noisyScan("hall", "os0-128", 3);
  const hfsd_test::SimScan yard = hfsd_test::noisyScan("yard", "os0-128", 4);
  ASSERT_GT(hall.packed.view().height, 1U) << "the Ouster scan should be organized";
  for (const int width : {2048, 1000, 257, 256, 255, 9}) {
    for (const hfsd::Method m : {hfsd::Method::Local, hfsd::Method::Paper}) {
      Params p;
      p.sensor = hfsd::sim::sensorSpec("os0-128").model;
      p.method = m;
      p.threads = 1;
      hfsd::FreeSpaceDetector one(p);
      // The first `width` columns of every row: the same rows, row_step kept.
      hfsd::CloudView yard_view = yard.packed.view(), hall_view = hall.packed.view();
      yard_view.width = hall_view.width = static_cast<std::uint32_t>(width);
      one.detect(yard_view, yard.cloud.sensor_to_base);  // leaves the yard's planes behind
      expectSameWithThreads(hall_view, p, hall.cloud.sensor_to_base, 2,
                            "hall after yard, width " + std::to_string(width) + " " + hfsd::toString(m), &one);
    }
  }
}

TEST_F(Threads, SameResultsOnSharedKittiFrames) {
  int frames = 0;
  for (int f = 0; f < 3; ++f) {
    std::vector<char> bin;
    if (!hfsd_test::readKittiScan(f, bin)) continue;
    for (const hfsd::Method m : {hfsd::Method::Local, hfsd::Method::Paper}) {
      Params p;
      p.method = m;
      expectSameWithThreads(hfsd_test::kittiView(bin), p, hfsd_test::kittiSensorToBase(), 2,
                            hfsd_test::kittiName(f) + " " + hfsd::toString(m));
    }
    ++frames;
  }
  if (frames == 0) {
    GTEST_SKIP() << "no KITTI data at " << hfsd_test::kittiSequence00() << " (../shared/data is absent in this clone)";
  }
  EXPECT_EQ(frames, 3);
}

TEST(ThreadsParam, OutOfRangeIsRefusedByName) {
  for (const int bad : {0, -1, hfsd::kMaxThreads + 1}) {
    Params p;
    p.threads = bad;
    const std::string e = hfsd::checkParams(p);
    EXPECT_NE(e.find("threads"), std::string::npos) << bad << ": " << e;
    EXPECT_THROW(hfsd::FreeSpaceDetector{p}, hfsd::InvalidInput);
  }
  Params ok;
  ok.threads = hfsd::kMaxThreads;
  EXPECT_EQ(hfsd::checkParams(ok), "");
}

}  // namespace
