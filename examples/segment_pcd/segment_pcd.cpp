// segment_pcd: free space of one LiDAR scan stored as PCD, with hfsd::FreeSpaceSegmentation.
//
//   segment_pcd scan.pcd [--sensor-height M] [--sensor NAME] [--method local|paper]
//               [--projection auto|organized|spherical] [--out-dir DIR]
//
// Reads any PCD with x, y, z (as pcl::PointXYZI when it has an intensity field, else
// pcl::PointXYZ; organized clouds stay organized), writes DIR/ground.pcd and DIR/obstacles.pcd
// (binary, the input's point type) and prints the counts; the last line is machine-readable.
// A file that is not a PCD PCL can read as declared (hfsd::checkPcdFile) is refused with one
// line naming it and the problem, exit 1.
// The cloud is taken to be in the sensor frame of a level sensor mounted --sensor-height m above
// the ground (base_link = sensor frame shifted down by that height).
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "hfsd/param_table.hpp"
#include "hfsd/pcl/free_space_segmentation.h"
#include "hfsd/pcl/pcd_check.h"

namespace {

struct Options {
  std::string input;
  float sensor_height = 1.73F;  // KITTI's HDL-64E
  std::string preset = "kitti";
  std::string method = hfsd::toString(hfsd::Params().method);  // the nodelet's default
  std::string projection = "auto";
  std::string out_dir = ".";
  std::vector<std::string> params;  ///< --param name=value, in order
};

// The program's name as it was started (segment_pcd, or hfsd_segment_pcd as the package installs it).
std::string g_prog = "segment_pcd";

void usage(std::ostream& os) {
  const std::string pad(g_prog.size() + 8, ' ');
  os << "usage: " << g_prog << " INPUT.pcd [--sensor-height M (1.73)] [--sensor NAME (kitti)]\n"
     << pad << "[--method local|paper (local)] [--projection auto|organized|spherical (auto)]\n"
     << pad
     << "[--out-dir DIR (.)] [--param name=value ...] [--list-params]\n"
        "--param: any detector parameter (--list-params: names, defaults, units, ranges, meanings)\n"
        "(--preset NAME: the old name of --sensor, deprecated)\n"
        "sensors:";
  for (const std::string& n : hfsd::sensorPresetNames()) os << ' ' << n;
  os << '\n';
}

// Returns 0 to go on, otherwise the exit code.
int parse(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(std::string(name) + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      usage(std::cout);
      return -1;
    } else if (a == "--sensor-height") {
      o.sensor_height = std::stof(value("--sensor-height"));
    } else if (a == "--sensor") {
      o.preset = value("--sensor");
    } else if (a == "--preset") {  // the old name, as hfsd_eval, hfsd_bench and hfsd_sim take --sensor
      std::cerr << g_prog << ": warning: --preset is deprecated, use --sensor\n";
      o.preset = value("--preset");
    } else if (a == "--method") {
      o.method = value("--method");
    } else if (a == "--projection") {
      o.projection = value("--projection");
    } else if (a == "--out-dir") {
      o.out_dir = value("--out-dir");
    } else if (a == "--param") {
      o.params.push_back(value("--param"));
    } else if (a == "--list-params") {
      std::cout << "--param name=value, the detector's parameters:\n"
                << hfsd::paramHelp(hfsd::paramTable(), "detector");
      return -1;
    } else if (!a.empty() && a[0] == '-') {
      throw std::invalid_argument("unknown option '" + a + "'");
    } else if (o.input.empty()) {
      o.input = a;
    } else {
      throw std::invalid_argument("more than one input file ('" + o.input + "', '" + a + "')");
    }
  }
  if (o.input.empty()) throw std::invalid_argument("no input file");
  return 0;
}

// Writes `cloud` to `path` (binary PCD); false, with one line naming the file, when it cannot.
template <typename PointT>
bool save(const std::string& path, const pcl::PointCloud<PointT>& cloud) {
  const pcl::console::VERBOSITY_LEVEL level = pcl::console::getVerbosityLevel();
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // our line, not PCL's too
  bool ok = false;
  try {
    ok = pcl::io::savePCDFileBinary(path, cloud) == 0;
  } catch (const std::exception&) {
    ok = false;  // PCL's message names neither the file nor the cause
  }
  pcl::console::setVerbosityLevel(level);
  if (!ok) std::cerr << g_prog << ": cannot write '" << path << "'\n";
  return ok;
}

template <typename PointT>
int run(const Options& o, const hfsd::Params& params, const char* type_name, bool compressed) {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  const pcl::console::VERBOSITY_LEVEL level = pcl::console::getVerbosityLevel();
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // one line of ours on failure, not PCL's too
  const int read = pcl::io::loadPCDFile<PointT>(o.input, *cloud);
  pcl::console::setVerbosityLevel(level);
  if (read != 0) {
    std::cerr << g_prog << ": '" << o.input
              << "': " << (compressed ? "corrupt LZF data (PCL cannot decompress it)" : "PCL cannot read the data")
              << '\n';
    return 1;
  }

  hfsd::FreeSpaceSegmentation<PointT> seg(params);
  Eigen::Isometry3f sensor_to_base = Eigen::Isometry3f::Identity();
  sensor_to_base.translation().z() = o.sensor_height;
  seg.setSensorTransform(sensor_to_base);
  seg.setInputCloud(cloud);
  pcl::PointIndices ground, obstacles;
  if (!seg.segment(ground, obstacles)) {  // the reason was printed by PCL_ERROR
    std::cerr << g_prog << ": segmentation failed\n";
    return 1;
  }

  pcl::PointCloud<PointT> out;
  const std::string ground_path = o.out_dir + "/ground.pcd", obstacles_path = o.out_dir + "/obstacles.pcd";
  pcl::copyPointCloud(*cloud, ground.indices, out);
  if (!save(ground_path, out)) return 1;
  pcl::copyPointCloud(*cloud, obstacles.indices, out);
  if (!save(obstacles_path, out)) return 1;

  const std::size_t n = cloud->size();
  const std::size_t invalid = n - ground.indices.size() - obstacles.indices.size();
  std::cout << o.input << ": " << n << " points (" << cloud->width << " x " << cloud->height << ", " << type_name
            << "), method " << o.method << ", sensor " << o.preset << ", sensor height " << o.sensor_height << " m\n"
            << "ground     " << ground.indices.size() << " -> " << ground_path << '\n'
            << "obstacles  " << obstacles.indices.size() << " -> " << obstacles_path << '\n'
            << "invalid    " << invalid << '\n'
            << "points=" << n << " ground=" << ground.indices.size() << " obstacles=" << obstacles.indices.size()
            << " invalid=" << invalid << '\n';
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 0 && argv[0] != nullptr && *argv[0] != '\0') {
    const char* slash = std::strrchr(argv[0], '/');
    g_prog = slash ? slash + 1 : argv[0];
  }
  Options o;
  hfsd::Params params;
  try {
    if (const int rc = parse(argc, argv, o)) return rc < 0 ? 0 : rc;
    hfsd::ParamSet set;  // the options, then the --param overrides (refused: exit 2)
    set.sensor = o.preset;
    set.detector.method = hfsd::parseMethod(o.method);
    set.detector.projection = hfsd::parseProjection(o.projection);
    for (const std::string& a : o.params) hfsd::applyAssignment(set, a);
    params = hfsd::resolveSensor(set);
    params.keep_normals = false;
    hfsd::validateParams(params);
  } catch (const std::exception& e) {
    std::cerr << g_prog << ": " << e.what() << '\n';
    usage(std::cerr);
    return 2;
  }

  std::error_code ec;
  if (!std::filesystem::is_directory(o.out_dir, ec)) {
    std::cerr << g_prog << ": --out-dir '" << o.out_dir << "': no such directory\n";
    return 1;
  }
  // A file PCL's reader could crash on or allocate too much for is refused first (empty,
  // header only, truncated, a directory, ...).
  if (const std::string problem = hfsd::checkPcdFile(o.input); !problem.empty()) {
    std::cerr << g_prog << ": '" << o.input << "': " << problem << '\n';
    return 1;
  }

  // Pick the point type from the file's fields.
  pcl::PCLPointCloud2 header;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = 0;
  unsigned int data_idx = 0;
  if (pcl::PCDReader().readHeader(o.input, header, origin, orientation, version, data_type, data_idx) != 0) {
    std::cerr << g_prog << ": cannot read the header of '" << o.input << "'\n";
    return 1;
  }
  bool has_intensity = false;
  for (const char* needed : {"x", "y", "z"}) {
    bool found = false;
    for (const pcl::PCLPointField& f : header.fields) found = found || f.name == needed;
    if (!found) {
      std::cerr << g_prog << ": '" << o.input << "' has no field '" << needed << "'\n";
      return 1;
    }
  }
  for (const pcl::PCLPointField& f : header.fields) has_intensity = has_intensity || f.name == "intensity";

  try {
    const bool compressed = data_type == 2;  // binary_compressed
    return has_intensity ? run<pcl::PointXYZI>(o, params, "PointXYZI", compressed)
                         : run<pcl::PointXYZ>(o, params, "PointXYZ", compressed);
  } catch (const std::exception& e) {
    std::cerr << g_prog << ": " << e.what() << '\n';
    return 1;
  }
}
