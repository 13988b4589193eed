// Params::threads splits the stages into bands on OpenCV's thread pool: the results must not
// depend on it (same labels, statistics and ground height as one thread), and bad values are
// refused by name.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "hfsd/free_space_detector.hpp"
#include "sim/simulator.hpp"
#include "test_inputs.hpp"

namespace {

using hfsd::Params;

// Detects `view` with 1 and with `threads` bands and compares everything the detector reports.
void expectSameWithThreads(const hfsd::CloudView& view, Params p, const Eigen::Isometry3f& T, int threads,
                           const std::string& what) {
  p.threads = 1;
  hfsd::FreeSpaceDetector one(p);
  const hfsd::Result& a = one.detect(view, T);
  p.threads = threads;
  hfsd::FreeSpaceDetector many(p);
  const hfsd::Result& b = many.detect(view, T);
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
  EXPECT_GT(a.n_ground, 1000U) << what;  // a scene with ground to disagree about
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
          expectSameWithThreads(scan.packed.view(), p, scan.cloud.sensor_to_base, threads,
                                std::string(scene_name) + " " + sensor + " " + hfsd::toString(m) + " threads " +
                                    std::to_string(threads));
        }
      }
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
