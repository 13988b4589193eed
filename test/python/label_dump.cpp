// label_dump: the C++ detector's per-point labels of one scan, for the Python tests to compare
// with the binding's bit for bit.
//   label_dump INPUT.bin|INPUT.pcd OUT [--sensor-height M (1.73)] [--sensor NAME (kitti)]
// Reads the scan with hfsd_io as it is stored (KITTI: 4 floats a point; PCD: its own fields,
// offsets and point_step), runs hfsd::FreeSpaceDetector with hfsd::Params() (the preset's
// sensor model) for a level sensor M m above the base frame, writes one byte per point (cloud
// order) to OUT and prints "points=N ground=N obstacles=N invalid=N terrain=N".
#include <Eigen/Geometry>

#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "hfsd/free_space_detector.hpp"
#include "io/kitti.hpp"
#include "io/pcd.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: label_dump INPUT.bin|INPUT.pcd OUT [--sensor-height M] [--sensor NAME]\n";
    return 2;
  }
  const std::string input = argv[1], output = argv[2];
  float height = 1.73F;
  std::string sensor = "kitti";
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--sensor-height") {
      height = std::stof(argv[i + 1]);
    } else if (a == "--sensor") {
      sensor = argv[i + 1];
    } else {
      std::cerr << "label_dump: unknown option '" << a << "'\n";
      return 2;
    }
  }
  try {
    std::vector<float> kitti;
    hfsd::io::PackedPoints pcd;
    hfsd::CloudView view;
    if (input.size() > 4 && input.compare(input.size() - 4, 4, ".bin") == 0) {
      kitti = hfsd::io::readKittiBin(input);
      view = hfsd::packedFloatView(kitti.data(), kitti.size() / 4, 4);
    } else {
      pcd = hfsd::io::readPcd(input);
      view = pcd.view();
    }
    hfsd::Params params;
    params.sensor = hfsd::sensorPreset(sensor);
    hfsd::FreeSpaceDetector detector(params);
    Eigen::Isometry3f sensor_to_base = Eigen::Isometry3f::Identity();
    sensor_to_base.translation().z() = height;
    const hfsd::Result& r = detector.detect(view, sensor_to_base);
    std::ofstream out(output, std::ios::binary);
    out.write(reinterpret_cast<const char*>(r.point_labels.data()),
              static_cast<std::streamsize>(r.point_labels.size()));
    if (!out) {
      std::cerr << "label_dump: cannot write '" << output << "'\n";
      return 1;
    }
    std::cout << "points=" << r.n_points << " ground=" << r.n_ground << " obstacles=" << r.n_obstacle
              << " invalid=" << r.n_invalid << " terrain=" << r.n_terrain << '\n';
  } catch (const std::exception& e) {
    std::cerr << "label_dump: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
