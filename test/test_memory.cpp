// Bounded memory: a hostile cloud is refused by its claimed size before the detector
// allocates anything for it. Its own executable, so the process's peak RSS (getrusage) is this
// test's alone.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "hfsd/free_space_detector.hpp"

namespace {

long peakRssKiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;  // KiB on Linux
}

hfsd::CloudView organizedXyz(const std::vector<float>& xyz, std::uint32_t width, std::uint32_t height) {
  hfsd::CloudView v;
  v.data = reinterpret_cast<const std::uint8_t*>(xyz.data());
  v.data_size = xyz.size() * sizeof(float);
  v.width = width;
  v.height = height;
  v.point_step = 12;
  v.row_step = width * 12;
  v.x = {0, hfsd::FieldType::Float32, true};
  v.y = {4, hfsd::FieldType::Float32, true};
  v.z = {8, hfsd::FieldType::Float32, true};
  return v;
}

// A 50 MB organized cloud of real points (64 rows of 68,267): processing it would take about
// 30 bytes per point (130 MB) of image buffers; refused, the process peak stays below the
// cloud's 50 MB + 20 MB.
TEST(Memory, FiftyMegabyteCloudIsRefusedBeforeAllocating) {
  const long start = peakRssKiB();
  const std::uint32_t width = 68267, height = 64;
  const std::size_t n = static_cast<std::size_t>(width) * height;
  std::vector<float> xyz(3 * n);
  for (std::size_t i = 0; i < n; ++i) {  // every page touched: the cloud is really resident
    xyz[3 * i] = 5.0F + static_cast<float>(i % 7);
    xyz[3 * i + 1] = static_cast<float>(i % 11) - 5.0F;
    xyz[3 * i + 2] = -1.8F;
  }
  const long cloud_kib = static_cast<long>(xyz.size() * sizeof(float) / 1024);
  ASSERT_GE(cloud_kib, 50L * 1024);
  ASSERT_GT(n, static_cast<std::size_t>(hfsd::Params().max_points)) << "the cloud must exceed the default max_points";
  hfsd::FreeSpaceDetector d;
  try {
    d.detect(organizedXyz(xyz, width, height));
    FAIL() << "a cloud of " << n << " points was accepted with max_points " << hfsd::Params().max_points;
  } catch (const hfsd::InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()),
              "cloud of 68267 x 64 = 4369088 points exceeds max_points " + std::to_string(hfsd::Params().max_points));
  }
  const long grown = peakRssKiB() - start;
  EXPECT_LT(grown, cloud_kib + 20L * 1024)
      << "peak RSS grew by " << grown << " KiB for a " << cloud_kib << " KiB cloud";
  // The same cloud with max_points raised is processed (the limit is what refused it).
  hfsd::Params p;
  p.max_points = static_cast<int>(n);
  d.setParams(p);
  EXPECT_EQ(d.detect(organizedXyz(xyz, width, height)).n_points, n);
}

// A cloud claiming 65,535 x 65,535 points of 48 bytes over a 1 KB buffer: refused by the size
// check, computed without overflow, nothing allocated.
TEST(Memory, ClaimedSizeBeyondTheBufferIsRefused) {
  std::vector<float> small(256, 1.0F);
  hfsd::CloudView v = organizedXyz(small, 65535, 65535);
  v.point_step = 48;
  v.row_step = 65535U * 48U;
  const long start = peakRssKiB();
  hfsd::FreeSpaceDetector d;
  EXPECT_THROW(d.detect(v), hfsd::InvalidInput);
  EXPECT_NE(hfsd::checkCloud(v).find("data holds 1024 bytes < row_step 3145680 * height 65535 = 206152138800"),
            std::string::npos)
      << hfsd::checkCloud(v);
  EXPECT_LT(peakRssKiB() - start, 20L * 1024);
}

}  // namespace
