// hfsd::FreeSpaceSegmentation, the PCL face of the core: the same labels as
// hfsd::FreeSpaceDetector on the same simulated scans (organized Ouster, unorganized HDL-64E,
// both methods, every precompiled point type), setIndices restricting the work, invalid points
// in neither output, PCL-style errors, and the segment_pcd example (built here and as a separate
// CMake project against this build tree).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/common/io.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/pcl/free_space_segmentation.h"
#include "sim/simulator.hpp"
// For the types libhfsd_pcl does not precompile (PointXYZINormal, PointXYZd below).
#include "hfsd/pcl/impl/free_space_segmentation.hpp"

namespace {

namespace sim = hfsd::sim;
using hfsd::FreeSpaceDetector;
using hfsd::FreeSpaceSegmentation;
using hfsd::Params;

// A point type PCL does not know, with double coordinates.
struct PointXYZd {
  double x = 0.0, y = 0.0, z = 0.0;
  float intensity = 0.0F;
};

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

struct Scan {
  sim::SimCloud cloud;
  std::vector<float> xyz;  // x y z per point, cloud order (for the core)
};

Scan makeScan(const std::string& sensor) {
  sim::SimOptions opt;
  opt.range_noise_sigma = 0.01F;
  opt.dropout_prob = 0.02F;  // no-returns inside the image too
  opt.seed = 7;
  Scan s{sim::simulate(sim::makeScene("hall", 3), sim::sensorSpec(sensor), opt), {}};
  s.xyz.reserve(3 * s.cloud.points.size());
  for (const sim::SimPoint& p : s.cloud.points) s.xyz.insert(s.xyz.end(), {p.x, p.y, p.z});
  return s;
}

const Scan& ousterScan() {  // os0-128: organized 2048 x 128, no-returns kept as zeros
  static const Scan s = makeScan("os0-128");
  return s;
}
const Scan& velodyneScan() {  // hdl64: unorganized, no-returns omitted
  static const Scan s = makeScan("hdl64");
  return s;
}

void setExtra(pcl::PointXYZI& q, const sim::SimPoint& p) { q.intensity = p.intensity; }
void setExtra(hfsd::PointOuster& q, const sim::SimPoint& p) {
  q.intensity = p.intensity;
  q.t = p.col * 48828U;  // ns: 2048 columns in 100 ms
  q.reflectivity = static_cast<std::uint16_t>(p.intensity * 255.0F);
  q.ring = p.ring;
  q.ambient = 0;
  q.range = p.range_mm;
}
template <typename PointT>
void setExtra(PointT&, const sim::SimPoint&) {}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr toPcl(const Scan& s) {
  typename pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>);
  c->points.resize(s.cloud.points.size());
  c->width = s.cloud.width;
  c->height = s.cloud.height;
  c->is_dense = false;
  c->header.frame_id = "os_sensor";
  for (std::size_t i = 0; i < s.cloud.points.size(); ++i) {
    PointT& q = c->points[i];
    q.x = s.xyz[3 * i];
    q.y = s.xyz[3 * i + 1];
    q.z = s.xyz[3 * i + 2];
    setExtra(q, s.cloud.points[i]);
  }
  return c;
}

Params paramsFor(const Scan& s, const std::string& method) {
  Params p;
  p.method = hfsd::parseMethod(method);
  p.sensor = s.cloud.model;  // the projection of unorganized scans
  return p;
}

// The core's labels on x y z (NaN = not a point), in cloud order.
std::vector<std::uint8_t> coreLabels(const Scan& s, const std::vector<float>& xyz, const Params& p) {
  FreeSpaceDetector det(p);
  const hfsd::CloudView view = hfsd::packedFloatView(xyz.data(), xyz.size() / 3, 3, s.cloud.height);
  std::vector<std::uint8_t> labels = det.detect(view, s.cloud.sensor_to_base).point_labels;
  // The ground's two surfaces are one class here (segment()'s `ground`).
  for (std::uint8_t& l : labels) l = hfsd::isGround(l) ? static_cast<std::uint8_t>(hfsd::kGround) : l;
  return labels;
}

// The two outputs as per-point labels; fails on an index in both or twice.
std::vector<std::uint8_t> toLabels(std::size_t n, const pcl::PointIndices& ground, const pcl::PointIndices& obstacles) {
  std::vector<std::uint8_t> labels(n, hfsd::kInvalid);
  std::size_t clashes = 0;
  for (const auto& [indices, label] :
       {std::pair<const pcl::PointIndices&, std::uint8_t>{ground, hfsd::kGround}, {obstacles, hfsd::kObstacle}}) {
    for (const pcl::index_t i : indices.indices) {
      EXPECT_GE(i, 0);
      EXPECT_LT(static_cast<std::size_t>(i), n);
      if (i < 0 || static_cast<std::size_t>(i) >= n) continue;
      clashes += labels[i] != hfsd::kInvalid;
      labels[i] = label;
    }
  }
  EXPECT_EQ(clashes, 0U) << "indices listed twice or in both outputs";
  return labels;
}

std::size_t mismatches(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  if (a.size() != b.size()) return std::max(a.size(), b.size());
  std::size_t m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m += a[i] != b[i];
  return m;
}

std::size_t count(const std::vector<std::uint8_t>& labels, std::uint8_t l) {
  return static_cast<std::size_t>(std::count(labels.begin(), labels.end(), l));
}

// Segments the whole scan with the PCL class and compares with the core, point by point.
template <typename PointT>
void expectSameAsCore(const Scan& s, const std::string& method) {
  SCOPED_TRACE("method " + method);
  const Params p = paramsFor(s, method);
  const auto cloud = toPcl<PointT>(s);
  FreeSpaceSegmentation<PointT> seg(p);
  seg.setInputCloud(cloud);
  seg.setSensorTransform(s.cloud.sensor_to_base);
  pcl::PointIndices ground, obstacles;
  ASSERT_TRUE(seg.segment(ground, obstacles));
  EXPECT_EQ(ground.header.frame_id, "os_sensor");
  EXPECT_TRUE(std::is_sorted(ground.indices.begin(), ground.indices.end()));

  const std::vector<std::uint8_t> core = coreLabels(s, s.xyz, p);
  const std::vector<std::uint8_t> mine = toLabels(cloud->size(), ground, obstacles);
  ASSERT_GT(count(core, hfsd::kGround), cloud->size() / 10);  // a real scene, not all one class
  ASSERT_GT(count(core, hfsd::kObstacle), cloud->size() / 10);
  EXPECT_EQ(mismatches(mine, core), 0U);
}

TEST(PclPointOuster, LayoutOfOusterRos) {
  EXPECT_EQ(sizeof(hfsd::PointOuster), 48U);
  const sim::PackedCloud packed = sim::pack(ousterScan().cloud, sim::PointLayout::OusterRos48);
  const hfsd::PointOuster p{};
  for (const auto& [name, member] : {std::pair<const char*, const void*>{"x", &p.x},
                                     {"y", &p.y},
                                     {"z", &p.z},
                                     {"intensity", &p.intensity},
                                     {"t", &p.t},
                                     {"reflectivity", &p.reflectivity},
                                     {"ring", &p.ring},
                                     {"ambient", &p.ambient},
                                     {"range", &p.range}}) {
    const sim::PackedCloud::Field* f = packed.field(name);
    ASSERT_NE(f, nullptr) << name;
    EXPECT_EQ(static_cast<const std::uint8_t*>(member) - reinterpret_cast<const std::uint8_t*>(&p),
              static_cast<std::ptrdiff_t>(f->offset))
        << name;
  }
  // Registered with PCL: all nine fields are known by name (PCD I/O, copyPointCloud, ...).
  EXPECT_EQ(pcl::getFieldsList(pcl::PointCloud<hfsd::PointOuster>()),
            "x y z intensity t reflectivity ring ambient range");
}

TEST(PclSameLabelsAsCore, OrganizedOusterBothMethods) {
  for (const char* method : {"paper", "local"}) expectSameAsCore<hfsd::PointOuster>(ousterScan(), method);
}

TEST(PclSameLabelsAsCore, OrganizedXyzAndUnorganizedXyziBothMethods) {
  for (const char* method : {"paper", "local"}) {
    expectSameAsCore<pcl::PointXYZ>(ousterScan(), method);
    expectSameAsCore<pcl::PointXYZI>(velodyneScan(), method);
  }
}

// Every precompiled type, one type not precompiled (through the impl header) and a point type
// PCL does not know with double coordinates: the same labels as the core.
TEST(PclSameLabelsAsCore, EveryPointType) {
  const Scan& s = velodyneScan();
  expectSameAsCore<pcl::PointXYZRGB>(s, "paper");
  expectSameAsCore<pcl::PointXYZL>(s, "paper");
  expectSameAsCore<pcl::PointNormal>(s, "paper");
  expectSameAsCore<hfsd::PointOuster>(s, "local");
  expectSameAsCore<pcl::PointXYZINormal>(s, "local");
  expectSameAsCore<PointXYZd>(s, "paper");
  expectSameAsCore<PointXYZd>(ousterScan(), "local");
}

// A point type with a `ring` member gives an unorganized cloud its image rows (row_source
// auto), with or without indices: the HDL-64E scan with its points shuffled (no firing order
// left to read the rows from) is labelled as the core labels the scan in firing order, and
// the image's rows came from the rings. pcl::PointXYZ, which has no ring, gets no rows from it.
TEST(PclRing, RingMemberGivesTheRows) {
  const Scan& s = velodyneScan();
  const Params p = paramsFor(s, "local");
  const std::vector<std::uint8_t> core = coreLabels(s, s.xyz, p);
  const auto ordered = toPcl<hfsd::PointOuster>(s);
  const std::size_t n = ordered->size();
  std::vector<std::size_t> perm(n);
  for (std::size_t i = 0; i < n; ++i)
    perm[i] = (i * 7919U) % n;  // a fixed shuffle (7919 is prime, n is not its multiple)
  ASSERT_NE(n % 7919U, 0U);
  pcl::PointCloud<hfsd::PointOuster>::Ptr shuffled(new pcl::PointCloud<hfsd::PointOuster>(*ordered));
  for (std::size_t i = 0; i < n; ++i) shuffled->points[i] = ordered->points[perm[i]];
  std::vector<std::uint8_t> core_shuffled(n);
  for (std::size_t i = 0; i < n; ++i) core_shuffled[i] = core[perm[i]];
  for (const bool with_indices : {false, true}) {
    SCOPED_TRACE(with_indices ? "with indices" : "whole cloud");
    FreeSpaceSegmentation<hfsd::PointOuster> seg(p);
    seg.setInputCloud(shuffled);
    if (with_indices) {
      pcl::IndicesPtr all(new pcl::Indices(n));
      for (std::size_t i = 0; i < n; ++i) (*all)[i] = static_cast<pcl::index_t>(i);
      seg.setIndices(all);
    }
    seg.setSensorTransform(s.cloud.sensor_to_base);
    pcl::PointIndices ground, obstacles;
    ASSERT_TRUE(seg.segment(ground, obstacles));
    EXPECT_TRUE(seg.getResult().image.rows_from_ring);
    EXPECT_LT(mismatches(toLabels(n, ground, obstacles), core_shuffled), n / 1000);
  }
  FreeSpaceSegmentation<pcl::PointXYZ> plain(p);
  plain.setInputCloud(toPcl<pcl::PointXYZ>(s));
  plain.setSensorTransform(s.cloud.sensor_to_base);
  pcl::PointIndices ground, obstacles;
  ASSERT_TRUE(plain.segment(ground, obstacles));
  EXPECT_FALSE(plain.getResult().image.rows_from_ring);
}

// setIndices: only the indexed points are considered; the labels are those of the core on the
// cloud with every other point NaN (organized: the image keeps its structure; unorganized: the
// indexed points are projected alone, which gives the same image).
template <typename PointT>
void expectIndicesRestrict(const Scan& s, const std::string& method) {
  SCOPED_TRACE("method " + method + (s.cloud.organized() ? ", organized" : ", unorganized"));
  const Params p = paramsFor(s, method);
  const auto cloud = toPcl<PointT>(s);
  const std::size_t n = cloud->size();
  pcl::IndicesPtr front(new pcl::Indices);
  std::vector<float> masked(3 * n, kNaN);
  for (std::size_t i = 0; i < n; ++i) {
    if (!(s.xyz[3 * i] > 0.0F)) continue;  // the front half (and no zeros)
    front->push_back(static_cast<pcl::index_t>(i));
    std::copy_n(&s.xyz[3 * i], 3, &masked[3 * i]);
  }
  ASSERT_GT(front->size(), n / 4);
  ASSERT_LT(front->size(), 3 * n / 4);

  FreeSpaceSegmentation<PointT> seg(p);
  seg.setInputCloud(cloud);
  seg.setIndices(front);
  seg.setSensorTransform(s.cloud.sensor_to_base);
  pcl::PointIndices ground, obstacles;
  ASSERT_TRUE(seg.segment(ground, obstacles));
  const std::vector<std::uint8_t> mine = toLabels(n, ground, obstacles);
  std::size_t outside = 0;
  for (std::size_t i = 0; i < n; ++i) outside += mine[i] != hfsd::kInvalid && !(s.xyz[3 * i] > 0.0F);
  EXPECT_EQ(outside, 0U) << "labelled points that were not indexed";
  EXPECT_GT(ground.indices.size(), front->size() / 10);

  EXPECT_EQ(mismatches(mine, coreLabels(s, masked, p)), 0U);
  // The work really was restricted: an unorganized core saw the indexed points only.
  EXPECT_EQ(seg.getResult().n_points, s.cloud.organized() ? n : front->size());
}

TEST(PclIndices, RestrictTheWorkOrganizedAndUnorganized) {
  for (const char* method : {"paper", "local"}) {
    expectIndicesRestrict<hfsd::PointOuster>(ousterScan(), method);
    expectIndicesRestrict<pcl::PointXYZI>(velodyneScan(), method);
  }
}

// Indices in any order, with duplicates: each point once, in the order given; an index outside
// the cloud is an error; an empty index set gives empty outputs without an error.
TEST(PclIndices, OrderDuplicatesAndOutOfRange) {
  const Scan& s = velodyneScan();
  const auto cloud = toPcl<pcl::PointXYZI>(s);
  const pcl::index_t n = static_cast<pcl::index_t>(cloud->size());
  FreeSpaceSegmentation<pcl::PointXYZI> seg(paramsFor(s, "paper"));
  seg.setInputCloud(cloud);
  pcl::PointIndices g_all, o_all;
  ASSERT_TRUE(seg.segment(g_all, o_all));

  pcl::IndicesPtr reversed(new pcl::Indices);
  for (pcl::index_t i = n - 1; i >= 0; --i) {
    reversed->push_back(i);
    if (i % 3 == 0) reversed->push_back(i);
  }
  seg.setIndices(reversed);
  pcl::PointIndices g, o;
  ASSERT_TRUE(seg.segment(g, o));
  EXPECT_TRUE(std::is_sorted(g.indices.rbegin(), g.indices.rend()));
  EXPECT_EQ(mismatches(toLabels(cloud->size(), g, o), toLabels(cloud->size(), g_all, o_all)), 0U);

  reversed->push_back(n);  // one past the end
  testing::internal::CaptureStderr();
  EXPECT_FALSE(seg.segment(g, o));
  EXPECT_NE(testing::internal::GetCapturedStderr().find("outside the input cloud"), std::string::npos);
  EXPECT_TRUE(g.indices.empty());
  EXPECT_TRUE(o.indices.empty());

  seg.setIndices(pcl::IndicesPtr(new pcl::Indices));
  g = g_all;
  EXPECT_TRUE(seg.segment(g, o));
  EXPECT_TRUE(g.indices.empty());
  EXPECT_TRUE(o.indices.empty());
}

// NaN, Inf and (0, 0, 0) points are invalid: in neither output (organized no-returns stay in
// the image as holes; unorganized ones are simply skipped).
TEST(PclInvalidPoints, InNeitherOutput) {
  for (const Scan* s : {&ousterScan(), &velodyneScan()}) {
    const auto cloud = toPcl<pcl::PointXYZ>(*s);
    std::vector<bool> bad(cloud->size(), false);
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      pcl::PointXYZ& q = cloud->points[i];
      if (i % 53 == 0) q.x = kNaN;  // sparse: each one costs its 3 x 3 neighbours their normal
      if (i % 59 == 0) q.z = std::numeric_limits<float>::infinity();
      if (i % 61 == 0) q.x = q.y = q.z = 0.0F;
      bad[i] = !std::isfinite(q.x) || !std::isfinite(q.z) || (q.x == 0.0F && q.y == 0.0F && q.z == 0.0F);
    }
    for (const char* method : {"paper", "local"}) {
      FreeSpaceSegmentation<pcl::PointXYZ> seg(paramsFor(*s, method));
      seg.setInputCloud(cloud);
      seg.setSensorTransform(s->cloud.sensor_to_base);
      pcl::PointIndices ground, obstacles;
      ASSERT_TRUE(seg.segment(ground, obstacles));
      std::size_t n_bad = 0;
      for (const pcl::PointIndices* out : {&ground, &obstacles}) {
        for (const pcl::index_t i : out->indices) n_bad += bad[i];
      }
      EXPECT_EQ(n_bad, 0U) << method;
      EXPECT_GT(ground.indices.size(), cloud->size() / 10) << method;
      // A partition checked point by point: each point is in ground, in obstacles, or labelled
      // invalid, exactly one of the three (n_invalid alone is the remainder and proves nothing).
      const hfsd::Result& res = seg.getResult();
      ASSERT_EQ(res.point_labels.size(), cloud->size()) << method;
      std::vector<int> in(cloud->size(), 0);
      for (const pcl::index_t i : ground.indices) in[static_cast<std::size_t>(i)] += 1;
      for (const pcl::index_t i : obstacles.indices) in[static_cast<std::size_t>(i)] += 2;
      std::size_t invalid = 0;
      for (std::size_t i = 0; i < cloud->size(); ++i) {
        const int expected = hfsd::isGround(res.point_labels[i]) ? 1 : res.point_labels[i] == hfsd::kObstacle ? 2 : 0;
        ASSERT_EQ(in[i], expected) << method << ": point " << i << " label " << int(res.point_labels[i]);
        invalid += res.point_labels[i] == hfsd::kInvalid;
      }
      EXPECT_EQ(invalid, res.n_invalid) << method;
      EXPECT_GE(invalid, static_cast<std::size_t>(std::count(bad.begin(), bad.end(), true))) << method;
    }
  }
}

// PCL's convention: nothing to segment -> PCL_ERROR naming the problem, false, empty outputs.
// Configuration errors throw hfsd::InvalidInput at the call and keep the previous value.
TEST(PclErrors, ClearMessagesAndEmptyOutputs) {
  FreeSpaceSegmentation<pcl::PointXYZI> seg;
  EXPECT_FALSE(seg.getParams().keep_normals);
  pcl::PointIndices ground, obstacles;
  ground.indices = {1, 2, 3};
  obstacles.indices = {4};
  auto expectError = [&](const char* what) {
    testing::internal::CaptureStderr();
    EXPECT_FALSE(seg.segment(ground, obstacles));
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_NE(err.find(what), std::string::npos) << "stderr: " << err;
    EXPECT_TRUE(ground.indices.empty());
    EXPECT_TRUE(obstacles.indices.empty());
  };
  expectError("No input cloud");

  pcl::PointCloud<pcl::PointXYZI>::Ptr empty(new pcl::PointCloud<pcl::PointXYZI>);
  seg.setInputCloud(empty);
  expectError("input cloud is empty");

  const auto cloud = toPcl<pcl::PointXYZI>(velodyneScan());
  seg.setInputCloud(cloud);
  Params p = seg.getParams();
  p.projection = hfsd::ProjectionMode::Organized;  // the core refuses an unorganized cloud then
  seg.setParams(p);
  expectError("organized");

  p.projection = hfsd::ProjectionMode::Auto;
  seg.setParams(p);
  Eigen::Isometry3f nan_tf = Eigen::Isometry3f::Identity();
  nan_tf.translation().z() = kNaN;
  seg.setSensorTransform(nan_tf);
  expectError("not finite");
  seg.setSensorTransform(Eigen::Isometry3f::Identity());
  EXPECT_TRUE(seg.segment(ground, obstacles));

  Params bad = p;
  bad.normal_z_min = 1.5F;
  EXPECT_THROW(seg.setParams(bad), hfsd::InvalidInput);
  EXPECT_EQ(seg.getParams().normal_z_min, p.normal_z_min);

  Eigen::Affine3f scaled = Eigen::Affine3f::Identity();
  scaled.scale(2.0F);
  EXPECT_THROW(seg.setSensorTransform(scaled), hfsd::InvalidInput);
  const Eigen::Affine3f rigid(Eigen::Translation3f(0.1F, 0.0F, 1.8F) *
                              Eigen::AngleAxisf(0.3F, Eigen::Vector3f::UnitZ()));
  seg.setSensorTransform(rigid);
  EXPECT_TRUE(seg.getSensorTransform().matrix().isApprox(rigid.matrix()));
}

// ------------------------------------------------------------------------------ the example

bool fileExists(const std::string& path) { return std::ifstream(path).good(); }

std::string tempDir(const std::string& tag) {
  std::string t = "/tmp/hfsd_test_pcl_" + tag + "_XXXXXX";
  return mkdtemp(&t[0]) ? t : std::string();
}

// Writes the unorganized scan as a binary PointXYZI PCD (with a few NaN points) and returns
// the ground count the PCL class gives with the example's settings.
std::size_t writeScanPcd(const std::string& path) {
  const Scan& s = velodyneScan();
  auto cloud = toPcl<pcl::PointXYZI>(s);
  for (std::size_t i = 0; i < cloud->size(); i += 97) cloud->points[i].x = kNaN;
  EXPECT_EQ(pcl::io::savePCDFileBinary(path, *cloud), 0);
  Params p;
  p.method = hfsd::Method::Paper;  // as the example is run below
  p.sensor = hfsd::sensorPreset("hdl64");
  FreeSpaceSegmentation<pcl::PointXYZI> seg(p);
  Eigen::Isometry3f tf = Eigen::Isometry3f::Identity();
  tf.translation().z() = 1.8F;
  seg.setSensorTransform(tf);
  seg.setInputCloud(cloud);
  pcl::PointIndices ground, obstacles;
  EXPECT_TRUE(seg.segment(ground, obstacles));
  EXPECT_GT(ground.indices.size(), 0U);
  return ground.indices.size();
}

int run(const std::string& cmd) {
  std::cout << "+ " << cmd << std::endl;
  return std::system(cmd.c_str());
}

void expectExampleWorks(const std::string& binary, const std::string& dir) {
  const std::string pcd = dir + "/scan.pcd";
  const std::size_t expected = writeScanPcd(pcd);
  ASSERT_EQ(run("'" + binary + "' '" + pcd + "' --sensor-height 1.8 --sensor hdl64 --method paper --out-dir '" + dir +
                "' > '" + dir + "/out.txt'"),
            0);
  pcl::PointCloud<pcl::PointXYZI> ground, obstacles;
  ASSERT_EQ(pcl::io::loadPCDFile(dir + "/ground.pcd", ground), 0);
  ASSERT_EQ(pcl::io::loadPCDFile(dir + "/obstacles.pcd", obstacles), 0);
  EXPECT_EQ(ground.size(), expected);
  EXPECT_GT(obstacles.size(), 0U);
  std::ifstream out(dir + "/out.txt");
  std::string line, last;
  while (std::getline(out, line)) last = line;
  EXPECT_NE(last.find("ground=" + std::to_string(expected) + " "), std::string::npos) << last;
  // --preset, the old name of --sensor: the same result, and a warning naming the new one.
  std::remove((dir + "/ground.pcd").c_str());
  ASSERT_EQ(run("'" + binary + "' '" + pcd + "' --sensor-height 1.8 --preset hdl64 --method paper --out-dir '" + dir +
                "' > /dev/null 2> '" + dir + "/err.txt'"),
            0);
  pcl::PointCloud<pcl::PointXYZI> ground_preset;
  ASSERT_EQ(pcl::io::loadPCDFile(dir + "/ground.pcd", ground_preset), 0);
  EXPECT_EQ(ground_preset.size(), expected);
  std::ifstream err(dir + "/err.txt");
  const std::string err_text((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(err_text.find("segment_pcd: warning: --preset is deprecated, use --sensor"), std::string::npos) << err_text;
  ASSERT_EQ(run("'" + binary + "' '" + pcd + "' --method nonsense > /dev/null 2>&1") >> 8, 2);
  run("rm -rf '" + dir + "'");
}

TEST(PclExample, BuiltWithThePackage) {
  const std::string dir = tempDir("example");
  ASSERT_FALSE(dir.empty());
  expectExampleWorks(HFSD_SEGMENT_PCD, dir);
}

// examples/segment_pcd as a project outside catkin: find_package(hfsd CONFIG) against this
// build tree (hfsdConfig.cmake, hfsdTargets.cmake), configured and built from scratch.
TEST(PclExample, StandaloneProjectAgainstTheBuildTree) {
  // The cmake that configured this build; the package config it exists to check, so its absence
  // is the failure, not a reason to skip.
  ASSERT_TRUE(fileExists(HFSD_CMAKE_COMMAND)) << "cmake not found at " HFSD_CMAKE_COMMAND;
  ASSERT_TRUE(fileExists(HFSD_CONFIG_DIR "/hfsdConfig.cmake")) << "no hfsdConfig.cmake in " HFSD_CONFIG_DIR;
  const std::string build = HFSD_EXAMPLE_BINARY_DIR;
  const std::string flags = HFSD_EXAMPLE_FLAGS;
  ASSERT_EQ(run("rm -rf '" + build + "'"), 0);  // from scratch, as a user would
  std::ostringstream configure;
  configure << "'" << HFSD_CMAKE_COMMAND << "' -S '" << HFSD_EXAMPLE_SOURCE_DIR << "' -B '" << build
            << "' -DCMAKE_BUILD_TYPE=Release -Dhfsd_DIR='" << HFSD_CONFIG_DIR << "' -DCMAKE_C_COMPILER='"
            << HFSD_C_COMPILER << "' -DCMAKE_CXX_COMPILER='" << HFSD_CXX_COMPILER << "'";
  if (!flags.empty()) configure << " -DCMAKE_CXX_FLAGS='" << flags << "' -DCMAKE_EXE_LINKER_FLAGS='" << flags << "'";
  ASSERT_EQ(run(configure.str() + " > '" + build + ".log' 2>&1 || (cat '" + build + ".log'; false)"), 0);
  ASSERT_EQ(run("'" HFSD_CMAKE_COMMAND "' --build '" + build + "' -j2 >> '" + build + ".log' 2>&1 || (cat '" + build +
                ".log'; false)"),
            0);
  const std::string binary = build + "/segment_pcd";
  ASSERT_TRUE(fileExists(binary));
  const std::string dir = tempDir("standalone");
  ASSERT_FALSE(dir.empty());
  expectExampleWorks(binary, dir);
}

}  // namespace
