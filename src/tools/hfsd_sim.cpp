// hfsd_sim: writes labelled synthetic LiDAR scans (SemanticKITTI layout or organized PCD).
#include <algorithm>
#include <iterator>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>

#include "io/pcd.hpp"
#include "sim/defaults.hpp"
#include "sim/simulator.hpp"

namespace {

namespace fs = std::filesystem;
using namespace hfsd::sim;

struct Args {
  std::string scene = "hall";
  std::string sensor = "os0-128";
  std::uint32_t seed = 1;
  SimOptions sim;
  std::string out;
  std::string format = "kitti";
  int frames = 1;
  float step = kDefaultFrameStep;  // m the vehicle drives forward per frame
};

void usage(std::ostream& os) {
  os << "usage: hfsd_sim [options]\n"
        "Simulates labelled LiDAR scans of a synthetic scene and writes them.\n"
        "  --scene NAME        flat | hall | yard | dock | hall_pit | trail (default hall)\n"
        "  --sensor NAME       hdl64 | kitti | os0-128 | os1-128 | os0-64 | vlp16, or with a beam table\n"
        "                      pandar64 | pandar40p | vlp32c | hdl32 | os1-32-g (default os0-128)\n"
        "  --seed N            scene layout and noise seed               (default 1)\n"
        "  --noise M           range noise sigma, metres                 (default 0)\n"
        "  --dropout P         probability of a missing return, 0..1     (default 0)\n"
        "  --below-floor N     mirrored below-floor returns (label 1)    (default 0)\n"
        "  --mount-height H    sensor height above the floor, m          (default 1.8)\n"
        "  --roll DEG, --pitch DEG, --yaw DEG   sensor mount angles      (default 0)\n"
        "  --max-range M       farthest return, m                        (default 120)\n"
        "  --frames N          scans (default 1)\n"
        "  --step M            m the vehicle moves along x from one scan to the next (default "
     << kDefaultFrameStep
     << ")\n"
        "  --out DIR           output folder; without it nothing is written\n"
        "  --format F          kitti: DIR/sequences/00/{velodyne/NNNNNN.bin, labels/NNNNNN.label}\n"
        "                      pcd:   DIR/NNNNNN.pcd, binary, fields x y z intensity ring range gt_label\n"
        "                      (default kitti). Both also write sensor_to_base.txt, one 3x4\n"
        "                      row-major matrix per frame (sensor frame -> base_link).\n"
        "  --help              this text\n"
        "Points are in the sensor frame; the last line is machine-readable:\n"
        "  RESULT scene=.. sensor=.. points=.. ground_points=.. frames=..\n";
}

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "hfsd_sim: error: " << msg << "\n(try --help)\n";
  std::exit(2);
}

double number(const std::string& flag, const std::string& text) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size()) return v;
  } catch (const std::exception&) {
  }
  fail(flag + " needs a number, got '" + text + "'");
}

long integer(const std::string& flag, const std::string& text, long lo, long hi) {
  try {
    std::size_t used = 0;
    const long v = std::stol(text, &used);
    if (used == text.size() && v >= lo && v <= hi) return v;
  } catch (const std::exception&) {
  }
  fail(flag + " needs an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + text + "'");
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      usage(std::cout);
      std::exit(0);
    }
    if (flag.rfind("--", 0) != 0) fail("unexpected argument '" + flag + "'");
    static const char* const kFlags[] = {"--scene",       "--sensor",       "--seed", "--noise", "--dropout",
                                         "--below-floor", "--mount-height", "--roll", "--pitch", "--yaw",
                                         "--max-range",   "--frames",       "--step", "--out",   "--format"};
    if (std::find(std::begin(kFlags), std::end(kFlags), flag) == std::end(kFlags))
      fail("unknown option '" + flag + "'");
    if (i + 1 >= argc) fail(flag + " needs a value");
    const std::string v = argv[++i];
    if (flag == "--scene")
      a.scene = v;
    else if (flag == "--sensor")
      a.sensor = v;
    else if (flag == "--seed")
      a.seed = static_cast<std::uint32_t>(integer(flag, v, 0, 4294967295L));
    else if (flag == "--noise")
      a.sim.range_noise_sigma = static_cast<float>(number(flag, v));
    else if (flag == "--dropout")
      a.sim.dropout_prob = static_cast<float>(number(flag, v));
    else if (flag == "--below-floor")
      a.sim.n_below_floor = static_cast<int>(integer(flag, v, 0, 100000000));
    else if (flag == "--mount-height")
      a.sim.mount_height = static_cast<float>(number(flag, v));
    else if (flag == "--roll")
      a.sim.roll_deg = static_cast<float>(number(flag, v));
    else if (flag == "--pitch")
      a.sim.pitch_deg = static_cast<float>(number(flag, v));
    else if (flag == "--yaw")
      a.sim.yaw_deg = static_cast<float>(number(flag, v));
    else if (flag == "--max-range")
      a.sim.max_range = static_cast<float>(number(flag, v));
    else if (flag == "--frames")
      a.frames = static_cast<int>(integer(flag, v, 1, 100000));
    else if (flag == "--step")
      a.step = static_cast<float>(number(flag, v));
    else if (flag == "--out")
      a.out = v;
    else if (flag == "--format")
      a.format = v;
    else
      fail("unknown option '" + flag + "'");
  }
  if (a.format != "kitti" && a.format != "pcd") fail("--format must be kitti or pcd, got '" + a.format + "'");
  if (!(a.sim.dropout_prob >= 0.0F && a.sim.dropout_prob <= 1.0F)) fail("--dropout must be in [0, 1]");
  if (!(a.sim.range_noise_sigma >= 0.0F)) fail("--noise must be >= 0");
  if (!(a.sim.max_range > 0.0F)) fail("--max-range must be > 0");
  if (!(a.sim.mount_height > 0.0F)) fail("--mount-height must be > 0");
  if (!std::isfinite(a.step)) fail("--step must be a finite number");
  a.sim.seed = a.seed;
  return a;
}

std::string frameName(int frame, const char* ext) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d%s", frame, ext);
  return buf;
}

void writePcd(const std::string& path, const SimCloud& cloud) {
  hfsd::io::writePcd(path, pack(cloud, PointLayout::OusterPcd22, true));
}

void writeMatrixLine(std::ostream& os, const Eigen::Isometry3f& t) {
  const Eigen::Matrix4f m = t.matrix();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) os << (r || c ? " " : "") << m(r, c);
  os << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  Scene scene;
  SensorSpec sensor;
  try {
    scene = makeScene(args.scene, args.seed);
    sensor = sensorSpec(args.sensor);
  } catch (const std::invalid_argument& e) {
    fail(e.what());
  }

  fs::path dir, cloud_dir, label_dir;
  std::ofstream poses;
  if (!args.out.empty()) {
    dir = args.format == "kitti" ? fs::path(args.out) / "sequences" / "00" : fs::path(args.out);
    cloud_dir = args.format == "kitti" ? dir / "velodyne" : dir;
    label_dir = dir / "labels";
    std::error_code ec;
    fs::create_directories(cloud_dir, ec);
    if (!ec && args.format == "kitti") fs::create_directories(label_dir, ec);
    if (ec) fail("cannot create '" + cloud_dir.string() + "': " + ec.message());
    poses.open(dir / "sensor_to_base.txt");
    if (!poses) fail("cannot write '" + (dir / "sensor_to_base.txt").string() + "'");
  }

  std::cout << "scene " << args.scene << " (seed " << args.seed << "), sensor " << sensor.name << " "
            << sensor.model.rows << "x" << sensor.model.cols << " fov [" << sensor.model.fov_down_deg << ", "
            << sensor.model.fov_up_deg << "] deg, "
            << (sensor.layout == Layout::Organized ? "organized" : "unorganized") << ", mount h "
            << args.sim.mount_height << " m roll " << args.sim.roll_deg << " pitch " << args.sim.pitch_deg << " yaw "
            << args.sim.yaw_deg << " deg\n";
  std::printf("%-6s %8s %8s %8s %8s %8s %8s\n", "frame", "points", "valid", "ground", "obstacle", "outlier", "ms");

  std::size_t total_points = 0, total_ground = 0;
  for (int f = 0; f < args.frames; ++f) {
    SimOptions opt = args.sim;
    const float x = args.step * static_cast<float>(f);
    opt.base_to_world = Eigen::Translation3f(x, 0.0F, scene.groundHeight(x, 0.0F)) * Eigen::Isometry3f::Identity();

    SimCloud cloud;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      cloud = simulate(scene, sensor, opt);
    } catch (const std::invalid_argument& e) {
      fail(e.what());
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    std::size_t valid = 0, ground = 0, outlier = 0;
    for (const auto& p : cloud.points) {
      if (p.range_mm == 0) continue;
      ++valid;
      if (isGroundLabel(p.label)) ++ground;
      if (p.label == kOutlier) ++outlier;
    }
    total_points += cloud.points.size();
    total_ground += ground;
    std::printf("%-6d %8zu %8zu %8zu %8zu %8zu %8.1f\n", f, cloud.points.size(), valid, ground,
                valid - ground - outlier, outlier, ms);

    if (args.out.empty()) continue;
    try {
      if (args.format == "kitti") {
        writeKittiBin((cloud_dir / frameName(f, ".bin")).string(), cloud);
        writeLabels((label_dir / frameName(f, ".label")).string(), cloud);
      } else {
        writePcd((cloud_dir / frameName(f, ".pcd")).string(), cloud);
      }
    } catch (const std::exception& e) {
      std::cerr << "hfsd_sim: error: " << e.what() << "\n";
      return 1;
    }
    writeMatrixLine(poses, cloud.sensor_to_base);
  }
  if (!args.out.empty()) std::cout << "wrote " << args.frames << " frame(s) to " << dir.string() << "\n";
  std::cout << "RESULT scene=" << args.scene << " sensor=" << sensor.name << " points=" << total_points
            << " ground_points=" << total_ground << " frames=" << args.frames << std::endl;
  return 0;
}
