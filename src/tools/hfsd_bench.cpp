// hfsd_bench: run time of the detector per stage (range image, normals, classification +
// labels), of the whole detect(), and of a RANSAC plane fit on the same clouds.
// Prints a table whose last line is machine-readable. Never asserts anything about time.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "tools/eval/cli.hpp"
#include "tools/eval/errors.hpp"
#include "tools/eval/frame.hpp"
#include "io/kitti.hpp"
#include "tools/eval/ransac_baseline.hpp"
#include "tools/eval/stage_timer.hpp"
#include "tools/eval/tool_params.hpp"
#include "hfsd/free_space_detector.hpp"
#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"
#ifdef HFSD_HAVE_ROS_CONVERSION
#include <boost/make_shared.hpp>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>

#include "ros/cloud_conversion.hpp"
#include "ros/nodelet_cloud.hpp"
#include "ros/nodelet_outputs.hpp"
#endif

namespace {

namespace fs = std::filesystem;
using namespace hfsd::eval;
namespace io = hfsd::io;

// Stage names: one place, so a later stage (e.g. the nodelet's "output") is one more entry. The
// detector's stages and the grid's and clusters' (behind their prefix) are the core's names (addEach).
const char* const kRangeImage = "range_image";
const char* const kNormals = "normals";
const char* const kClassify = "classify";
const char* const kPointLabels = "point_labels";
const char* const kSurface = "surface";
const char* const kDetect = "detect (total)";
const char* const kDetectBetween = "detect, interleaved";
const char* const kGrid = "grid";
const char* const kClusters = "clusters";
// Their stages (OccupancyGridBuilder / ObstacleClusterer::stageMs, the same calls): the
// stage's name behind the prefix.
const char* const kGridPrefix = " grid: ";
const char* const kGridClear = " grid: clear";
const char* const kGridWalk = " grid: walk";
const char* const kGridRays = " grid: rays";
const char* const kGridCells = " grid: cells";
const char* const kClustersPrefix = " clusters: ";
const char* const kClMembers = " clusters: members";
const char* const kClLabels = " clusters: labels";
const char* const kClGeometry = " clusters: geometry";
const char* const kClPoints = " clusters: points";
const char* const kRansac = "ransac (PCL plane)";
const char* const kNodeletPath = "nodelet path";
const char* const kNodeletDetect = " nodelet: detect";
const char* const kNodeletOutputs = " nodelet: outputs";

#ifdef HFSD_HAVE_ROS_CONVERSION
// What FreeSpaceNodelet does per cloud with ground, obstacles and labels subscribed, through
// the nodelet's own per-cloud function (detectAndBuild: detect, then buildOutputs into the
// recycled messages of `builders`' pools) with its default settings. Nobody holds the
// messages once a run ends, as with a subscriber that is done with them by the next cloud.
void nodeletPath(const sensor_msgs::PointCloud2& msg, const Eigen::Isometry3f& tf, hfsd::FreeSpaceDetector& det,
                 hfsd::OutputBuilders& builders, hfsd::Outputs& out) {
  static const hfsd::Settings settings = hfsd::settingsFrom(hfsd::NodeletParams());
  hfsd::WantedOutputs want;
  want.ground = want.obstacles = want.labels = true;
  const hfsd::CloudView view = hfsd::ros_conversion::viewOf(msg);
  hfsd::detectAndBuild(det, msg, view, settings, tf.cast<double>(), std::nullopt, want, builders, out);
  if (!out.ground || !out.obstacles || !out.labels) throw std::logic_error("nodelet path: an output was not built");
  out = hfsd::Outputs();  // as the nodelet after publishing: the pools own them again
}
#endif

void printUsage(std::ostream& out) {
  out << R"(usage: hfsd_bench INPUT [options]

Times the detector stage by stage on each cloud (clouds are loaded before timing).

INPUT (exactly one):
  --kitti FILE.bin...                       KITTI scans (float32 x, y, z, remission)
  --root DIR --sequence SS [--first N] [--last M]
                                            DIR/sequences/SS/velodyne/NNNNNN.bin; without
                                            --last up to the last existing scan
  --pcd FILE...                             PCD files (any field layout)
  --sim hall|yard|flat|dock|hall_pit|trail [--sensor os0-128|hdl64|...] [--seed N] [--frames N]
                                            simulated in memory; Ouster sensors are packed
                                            in the ouster-ros 48-byte point layout

Options:
  --repeat N          timed runs per cloud (default 50)
  --warmup N          untimed runs per cloud first (default 5)
  --method NAME       detector method: local (default, as the nodelet's), paper, or
                      "ransac" to make the RANSAC row the RESULT
  --param name=value  repeatable, as in hfsd_eval: any detector parameter of the
                      nodelet, ransac_distance, ransac_iterations; unknown name or
                      refused value: exit 2
  --list-params       every --param name with its default, unit, range and meaning
  --sensor NAME       sensor preset (default kitti for KITTI input)
  --sensor-height H   sensor_to_target = translation (0, 0, H), default 1.73 (KITTI / PCD);
                      --sim: the height the detector is told (default: the true one)
  --mount-height H    --sim: the simulated sensor's true height above the floor (default 1.8)
  --threads N         detector `threads` (bands per stage) and OpenCV threads (default 1:
                      cv::setNumThreads(0), i.e. no threading; N > 1: cv::setNumThreads(N))
  --grid-size S       free-space grid side, m (default 40)
  --grid-resolution R free-space grid cell size, m (default 0.1)
  --grid-drop-height H  the grid's drop_height, m (default 0.15; 0: no drop handling)
  --no-ransac         skip the RANSAC row
  --help              this text

Stages (steady_clock, per run, median and nearest-rank p95 over all runs of all clouds):
  range_image      inside detect() (Result::stage_ms): hfsd::buildRangeImage, the projection
                   or the organized copy
  normals          inside detect(): the fused normals kernel (computeNormalsInTarget)
  classify         inside detect(): method paper / local on the image
  point_labels     inside detect(): pixel labels back to the input points
  surface          inside detect(), method local: ground split into paved and terrain
  detect (total)   hfsd::FreeSpaceDetector::detect(), the whole method, run back to back (as
                   the nodelet path and RANSAC rows run theirs)
  detect, interleaved
                   detect() again, with grid and clusters run between two calls, as the
                   nodelet does with both subscribed (the cloud partly out of cache)
  grid             hfsd::OccupancyGridBuilder::build() on that result (in the target frame,
                   centred on the vehicle): the nodelet's free_space_grid before the copy
                   into the message
   grid: clear, walk, rays, cells
                   inside build() (OccupancyGridBuilder::stageMs): geometry, marks and
                   column state; the column walk row by row; the ray casting; cell values
  clusters         hfsd::ObstacleClusterer::cluster() on that result (obstacle_clusters;
                   default parameters, the grid's height band 0.05-2.5 m, as the nodelet)
   clusters: members, labels, geometry, points
                   inside cluster() (ObstacleClusterer::stageMs): pixels in the band; links
                   and labels; groups, ids and boxes; the input points' ids
  nodelet path     (built with ROS) the nodelet's per-cloud function with ground, obstacles
                   and labels subscribed: PointCloud2 in, detect, the three messages built
                   into recycled ones (default settings: clouds in the target frame)
   nodelet: detect, outputs
                   inside it: detect's stages (Result::stage_ms); the rest (the cloud's
                   checks and the three messages)
  ransac           PCL SACSegmentation plane fit (SACMODEL_PLANE, SAC_RANSAC, 0.2 m,
                   100 iterations) + labelling; the conversion to pcl::PointXYZ is excluded

Last line: RESULT input=... clouds=N points=N median_ms=... p95_ms=... hz=...
(of detect(), or of the RANSAC fit with --method ransac; points = sum over the clouds).
Exit status: 0 ok, 1 data error, 2 usage.
)";
}

struct Options : InputOptions {
  Options() { method = hfsd::toString(hfsd::Params().method); }  // the nodelet's default
  int repeat = 50, warmup = 5, threads = 1;
  bool ransac = true;
  hfsd::GridParams grid;
};

Options parseArgs(int argc, char** argv, bool& help) {
  const auto own = [](const std::string& f, ArgReader& a, Options& o) {
    if (f == "--repeat") {
      o.repeat = parseInt(a.value(f), f);
      if (o.repeat < 1) throw UsageError("--repeat must be >= 1");
    } else if (f == "--warmup") {
      o.warmup = parseInt(a.value(f), f);
      if (o.warmup < 0) throw UsageError("--warmup must be >= 0");
    } else if (f == "--threads") {
      o.threads = parseInt(a.value(f), f);
      if (o.threads < 1) throw UsageError("--threads must be >= 1");
    } else if (f == "--grid-size") {
      o.grid.size = parseFloat(a.value(f), f);
    } else if (f == "--grid-resolution") {
      o.grid.resolution = parseFloat(a.value(f), f);
    } else if (f == "--grid-drop-height") {
      o.grid.drop_height = parseFloat(a.value(f), f);
    } else if (f == "--no-ransac") {
      o.ransac = false;
    } else {
      return false;
    }
    return true;
  };
  Options o = parseToolArgs<Options>(argc, argv, help, /*accept_kitti=*/true,
                                     "--kitti, --root/--sequence, --pcd or --sim", own);
  if (help) return o;
  if (o.method == "ransac" && !o.ransac) throw UsageError("--method ransac and --no-ransac exclude each other");
  const std::string grid_problem = hfsd::checkGridParams(o.grid);
  if (!grid_problem.empty()) throw UsageError(grid_problem);
  return o;
}

std::vector<Frame> loadFrames(const Options& o, std::string& input) {
  std::vector<Frame> frames;
  const float h = o.sensor_height;
  if (!o.kitti.empty()) {
    input = "kitti";
    for (const std::string& p : o.kitti) frames.push_back(loadKittiFrame(p, "", h));
  } else if (!o.root.empty()) {
    input = "kitti";
    io::checkKittiSequence(o.root, o.sequence);
    std::error_code ec;
    int last = o.last;
    if (!o.have_last) {
      last = o.first - 1;
      while (fs::exists(io::kittiScanPath(o.root, o.sequence, last + 1), ec)) ++last;
      if (last < o.first) throw EvalError("no scan at " + io::kittiScanPath(o.root, o.sequence, o.first));
    }
    for (int i = o.first; i <= last; ++i)
      frames.push_back(loadKittiFrame(io::kittiScanPath(o.root, o.sequence, i), "", h));
  } else if (!o.pcds.empty()) {
    input = "pcd";
    for (const std::string& p : o.pcds) frames.push_back(loadPcdFrame(p, false, h));
  } else {
    input = "sim:" + o.sim_scene + ":" + (o.sensor.empty() ? "os0-128" : o.sensor);
    for (int i = 0; i < o.frames; ++i) frames.push_back(simulateFrame(simRequest(o, i, hfsd::sim::kDefaultFrameStep)));
  }
  return frames;
}

void printStatsRow(const std::string& name, const TimingStats& t, const std::string& note) {
  std::printf("%-20s %7zu %10.3f %10.3f %10.3f %10.3f %9.1f  %s\n", name.c_str(), t.count, t.median_ms, t.p95_ms,
              t.mean_ms, t.max_ms, t.hz(), note.c_str());
}

// The table's stages, in its order, with how each is measured.
void declareStages(StageTimes& times, const Options& o, bool ransac_result) {
  if (!ransac_result) {
    char grid_note[96];
    std::snprintf(grid_note, sizeof grid_note, "hfsd::OccupancyGridBuilder::build, %g m at %g m, drop %g m",
                  o.grid.size, o.grid.resolution, o.grid.drop_height);
    // name, how it is timed: in the order the table prints them
    const std::pair<const char*, const char*> stages[] = {
        {kRangeImage, "in detect: hfsd::buildRangeImage (projection / organized copy)"},
        {kNormals, "in detect: the fused normals kernel (computeNormalsInTarget)"},
        {kClassify, "in detect: method paper / local on the image"},
        {kPointLabels, "in detect: labels back to the input points"},
        {kSurface, "in detect: local, the ground split into paved and terrain"},
        {kDetect, "hfsd::FreeSpaceDetector::detect, back to back"},
        {kDetectBetween, "detect with grid + clusters between (partly out of cache)"},
        {kGrid, grid_note},
        {kGridClear, "in grid: geometry, marks cleared, column state"},
        {kGridWalk, "in grid: the column walk, row by row (rays excluded)"},
        {kGridRays, "in grid: ray casting (cells freed along segments)"},
        {kGridCells, "in grid: cell values from the marks"},
        {kClusters, "hfsd::ObstacleClusterer::cluster"},
        {kClMembers, "in clusters: obstacle pixels in the height band"},
        {kClLabels, "in clusters: links and labels, one scan of the image"},
        {kClGeometry, "in clusters: groups, ids, boxes and centroids"},
        {kClPoints, "in clusters: ids of the input points"},
#ifdef HFSD_HAVE_ROS_CONVERSION
        {kNodeletPath, "PointCloud2 in -> detectAndBuild -> ground + obstacles + labels, recycled messages"},
        {kNodeletDetect, "in the nodelet path: detect's stages (Result::stage_ms summed)"},
        {kNodeletOutputs, "in the nodelet path: the rest (cloud checks, the three output messages)"},
#endif
    };
    for (const auto& [name, how] : stages) times.declare(name, how);
  }
  if (o.ransac) times.declare(kRansac, "PCL SACSegmentation, conversion excluded");
}

// detect() back to back, then with grid and clusters between two calls; the stages of each.
void timeDetect(const Frame& f, const Options& o, hfsd::FreeSpaceDetector& detector, hfsd::OccupancyGridBuilder& grid,
                hfsd::ObstacleClusterer& clusterer, StageTimes& times, std::vector<double>& cloud_detect) {
  // detect back to back, as the RANSAC and nodelet-path rows run theirs ...
  for (int i = 0; i < o.warmup + o.repeat; ++i) {
    const double t_detect = timeMs([&] { detector.detect(f.view, f.sensor_to_target); });
    if (i < o.warmup) continue;
    times.addEach(detector.result().stage_ms);  // the same call's stages: kRangeImage ... kSurface
    times.add(kDetect, t_detect);
    cloud_detect.push_back(t_detect);
  }
  // ... and as the nodelet does with grid and clusters subscribed: their work between
  // two clouds pushes the cloud and the buffers partly out of cache.
  for (int i = 0; i < o.warmup + o.repeat; ++i) {
    const double t_detect = timeMs([&] { detector.detect(f.view, f.sensor_to_target); });
    const double t_grid = timeMs([&] { grid.build(detector.result(), f.sensor_to_target, Eigen::Vector2f::Zero()); });
    const double t_clusters = timeMs([&] { clusterer.cluster(detector.result(), f.sensor_to_target); });
    if (i < o.warmup) continue;
    times.add(kDetectBetween, t_detect);
    times.add(kGrid, t_grid);
    times.addEach(grid.stageMs(), kGridPrefix);  // kGridClear ... kGridCells
    times.add(kClusters, t_clusters);
    times.addEach(clusterer.stageMs(), kClustersPrefix);  // kClMembers ... kClPoints
  }
}

#ifdef HFSD_HAVE_ROS_CONVERSION
// The nodelet's per-cloud function on the cloud as a PointCloud2, with a detector of its own.
void timeNodeletPath(const Frame& f, const Options& o, const hfsd::Params& d, StageTimes& times) {
  sensor_msgs::PointCloud2 msg;  // as the driver would send it: not timed
  hfsd::ros_conversion::toCloudMsg(*f.points, msg);
  msg.header.frame_id = "sensor";
  hfsd::FreeSpaceDetector path_detector(d);
  hfsd::OutputBuilders path_builders;
  hfsd::Outputs path_out;
  for (int i = 0; i < o.warmup + o.repeat; ++i) {
    const double t = timeMs([&] { nodeletPath(msg, f.sensor_to_target, path_detector, path_builders, path_out); });
    if (i < o.warmup) continue;
    times.add(kNodeletPath, t);
    const double in_detect = path_detector.result().stage_ms.totalMs();
    times.add(kNodeletDetect, in_detect);
    times.add(kNodeletOutputs, t - in_detect);
  }
}
#endif

int run(const Options& o) {
  ToolParams params;
  for (const std::string& a : o.params) applyParamOverride(params, a);  // unknown names: exit 2, before I/O
  const bool ransac_result = o.method == "ransac";
  if (!ransac_result) hfsd::parseMethod(o.method);
  if (!o.sensor.empty() && o.sim_scene.empty()) hfsd::sensorPreset(o.sensor);

  std::string input;
  const std::vector<Frame> frames = loadFrames(o, input);

  // Parameters: preset (or the simulator's beam model), then the overrides.
  params = ToolParams();
  if (frames.front().has_sensor_model) {
    params.detector.sensor = frames.front().sensor_model;
  } else if (!o.sensor.empty()) {
    params.detector.sensor = hfsd::sensorPreset(o.sensor);
  } else if (input == "kitti") {
    params.detector.sensor = hfsd::sensorPreset("kitti");
  }
  if (!ransac_result) params.detector.method = hfsd::parseMethod(o.method);
  params.detector.threads = o.threads;  // bands on the pool of cv::setNumThreads below
  for (const std::string& a : o.params) applyParamOverride(params, a);
  hfsd::validateParams(params.detector);
  params.syncRanges();

  cv::setNumThreads(o.threads <= 1 ? 0 : o.threads);  // 0 = OpenCV runs sequentially

  hfsd::FreeSpaceDetector detector(params.detector);
  hfsd::OccupancyGridBuilder grid(o.grid);
  hfsd::ClusterParams cluster_params;  // as the nodelet: within the grid's height band
  cluster_params.min_height = o.grid.min_height;
  cluster_params.max_height = o.grid.max_height;
  hfsd::ObstacleClusterer clusterer(cluster_params);
  RansacBaseline ransac(params.ransac);

  StageTimes times;
  declareStages(times, o, ransac_result);

  const hfsd::Params& d = params.detector;
  // With OpenCV's TBB backend getNumThreads() reports the TBB default after setNumThreads(0),
  // although parallel_for_ then runs sequentially: say what was asked for.
  const std::string threading = o.threads <= 1 ? std::string("sequential (cv::setNumThreads(0))")
                                               : std::to_string(cv::getNumThreads()) + " threads";
  std::printf("hfsd_bench: input %s, %zu clouds, repeat %d, warmup %d, OpenCV %s\n", input.c_str(), frames.size(),
              o.repeat, o.warmup, threading.c_str());
  std::printf(
      "params     method=%s projection=%s row_source=%s rows=%d cols=%d fov_up=%g fov_down=%g normal_z_min=%g "
      "sigma_factor=%g threads=%d; ransac_distance=%g ransac_iterations=%d\n\n",
      ransac_result ? "ransac" : hfsd::toString(d.method), hfsd::toString(d.projection), hfsd::toString(d.row_source),
      d.sensor.rows, d.sensor.cols, d.sensor.fov_up_deg, d.sensor.fov_down_deg, d.normal_z_min, d.sigma_factor,
      d.threads, params.ransac.distance_threshold, params.ransac.max_iterations);
  std::printf("%-20s %9s %7s %9s %9s %12s %12s\n", "cloud", "points", "image", "valid_px", "ground", "detect_med",
              "ransac_med");

  std::uint64_t total_points = 0;
  for (const Frame& f : frames) {
    total_points += f.view.size();
    std::vector<double> cloud_detect, cloud_ransac;
    try {
      if (!ransac_result) {
        timeDetect(f, o, detector, grid, clusterer, times, cloud_detect);
#ifdef HFSD_HAVE_ROS_CONVERSION
        timeNodeletPath(f, o, d, times);
#endif
      }
      if (o.ransac) {
        ransac.setInput(f.view);  // conversion to pcl::PointXYZ: not timed
        for (int i = 0; i < o.warmup + o.repeat; ++i) {
          const double t = timeMs([&] { ransac.segment(); });
          if (i < o.warmup) continue;
          times.add(kRansac, t);
          cloud_ransac.push_back(t);
        }
      }
    } catch (const hfsd::InvalidInput& e) {
      throw EvalError("cloud '" + f.name + "': " + e.what());
    }
    const hfsd::Result& res = detector.result();
    char image_size[32];
    std::snprintf(image_size, sizeof image_size, "%dx%d", res.image.rows(), res.image.cols());
    const auto median = [](const std::vector<double>& v) {
      char b[32];
      std::snprintf(b, sizeof b, "%.3f", summarize(v).median_ms);
      return v.empty() ? std::string("-") : std::string(b);
    };
    std::printf("%-20s %9zu %7s %9d %9zu %12s %12s\n", f.name.substr(0, 20).c_str(), f.view.size(),
                ransac_result ? "-" : image_size, ransac_result ? 0 : cv::countNonZero(res.image.valid),
                ransac_result ? ransac.inliers() : res.n_ground, median(cloud_detect).c_str(),
                median(cloud_ransac).c_str());
    std::fflush(stdout);
  }

  std::printf("\n%-20s %7s %10s %10s %10s %10s %9s  %s\n", "stage", "runs", "median_ms", "p95_ms", "mean_ms", "max_ms",
              "hz", "how");
  for (const StageTimes::Stage& s : times.stages()) printStatsRow(s.name, summarize(s.samples_ms), s.note);

  const TimingStats r = times.stats(ransac_result ? kRansac : kDetect);
  std::printf("\nRESULT input=%s clouds=%zu points=%llu median_ms=%.3f p95_ms=%.3f hz=%.1f\n", input.c_str(),
              frames.size(), static_cast<unsigned long long>(total_points), r.median_ms, r.p95_ms, r.hz());
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return hfsd::eval::toolMain("hfsd_bench", argc, argv, parseArgs, printUsage, run); }
