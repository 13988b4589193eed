// Inputs of the core tests: the shared KITTI frames (../shared/data next to the source tree;
// a test that needs them skips, saying why, when they are absent) and simulated scans.
#pragma once

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hfsd/cloud_view.hpp"
#include "sim/simulator.hpp"

namespace hfsd_test {

inline std::string sharedData() { return std::string(HFSD_SOURCE_DIR) + "/../shared/data"; }
inline std::string kittiSequence00() { return sharedData() + "/semantickitti/sequences/00"; }

inline bool readFile(const std::string& path, std::vector<char>& out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  out.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return true;
}

/// "000123" for frame 123.
inline std::string kittiName(int frame) {
  char name[16];
  std::snprintf(name, sizeof name, "%06d", frame);
  return name;
}

/// Scan `frame` of sequence 00 into `bin` (float32 x, y, z, remission); false when absent.
inline bool readKittiScan(int frame, std::vector<char>& bin) {
  return readFile(kittiSequence00() + "/velodyne/" + kittiName(frame) + ".bin", bin);
}

/// The scan as a cloud view over `bin`.
inline hfsd::CloudView kittiView(const std::vector<char>& bin) {
  return hfsd::packedFloatView(reinterpret_cast<const float*>(bin.data()), bin.size() / 16, 4);
}

/// Velodyne to vehicle: the sensor ~1.73 m above the road.
inline Eigen::Isometry3f kittiSensorToBase() {
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.translation().z() = 1.73F;
  return T;
}

/// A simulated scan with 1 cm range noise and 2 % dropouts, packed as ouster-ros points.
struct SimScan {
  hfsd::sim::SimCloud cloud;
  hfsd::sim::PackedCloud packed;
};
inline SimScan noisyScan(const char* scene_name, const char* sensor, std::uint32_t seed) {
  const hfsd::sim::Scene scene = hfsd::sim::makeScene(scene_name, seed);
  hfsd::sim::SimOptions opt;
  opt.range_noise_sigma = 0.01F;
  opt.dropout_prob = 0.02F;
  SimScan s;
  s.cloud = hfsd::sim::simulate(scene, hfsd::sim::sensorSpec(sensor), opt);
  s.packed = hfsd::sim::pack(s.cloud, hfsd::sim::PointLayout::OusterRos48);
  return s;
}

}  // namespace hfsd_test
