// hfsd_eval: ground-segmentation accuracy of the detector (or a RANSAC baseline) on labelled
// scans — SemanticKITTI sequences, labelled PCD files or simulated scenes — under the two
// evaluation protocols. One table row per scan, a TOTAL row, and a machine-readable last line.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "tools/eval/birds_eye.hpp"
#include "tools/eval/breakdown.hpp"
#include "tools/eval/cli.hpp"
#include "tools/eval/errors.hpp"
#include "tools/eval/frame.hpp"
#include "io/kitti.hpp"
#include "tools/eval/metrics.hpp"
#include "tools/eval/ransac_baseline.hpp"
#include "tools/eval/stage_timer.hpp"
#include "tools/eval/tool_params.hpp"
#include "hfsd/free_space_detector.hpp"

namespace {

namespace fs = std::filesystem;
using namespace hfsd::eval;
namespace io = hfsd::io;

void printUsage(std::ostream& out) {
  out << R"(usage: hfsd_eval INPUT [options]

Scores per-point ground predictions against SemanticKITTI labels.

INPUT (exactly one):
  --root DIR --sequence SS[,SS...] [--first N] [--last M]
        SemanticKITTI layout: DIR/sequences/SS/velodyne/NNNNNN.bin (float32 x,y,z,remission)
        and DIR/sequences/SS/labels/NNNNNN.label (uint32, lower 16 bits = class).
        --first defaults to 0; without --last the frames run up to the last one that has
        both files. Every frame in an explicit range must have both files.
        Several sequences (comma-separated, e.g. 00,02,03,04,06): the same frame range in
        each, scan rows named SS/NNNNNN, then one row per sequence (SEQ SS, summed over its
        scans) before the TOTAL row (summed over all scans of all sequences).
        Sensor preset "kitti" (64 x 2048, +2 .. -24.9 deg) unless --sensor is given.
  --pcd FILE...
        PCD files with x, y, z (float32/float64) and an integer ground-truth field
        "gt_label" (hfsd_sim --format pcd) or "label" (older files); any field
        offsets and point_step. Organized files are used as the range image.
  --sim hall|yard|flat|dock|hall_pit|trail [--sensor os0-128|hdl64|pandar64|...] [--seed N] [--frames N] [--step M]
        Labelled scenes simulated in memory (frame i moves the vehicle i*M m along +x,
        M = )"
      << hfsd::sim::kDefaultFrameStep << R"( by default); sensor_to_target = the simulated sensor_to_base.

Options:
  --protocol hfsd|benchmark   default benchmark
        hfsd:      ground = {40,44,48,49,60}; all other classes non-ground; 0, 1 not scored
        benchmark: ground = {40,44,48,49,60,72}; 70 (vegetation), 0, 1 not scored
  --method local|paper|ransac default local; any name but ransac goes to hfsd::parseMethod
                              (e.g. local) and runs hfsd::FreeSpaceDetector::detect()
        paper:  the paper's H-FSD (normal threshold + global k-sigma height filter)
        ransac: PCL SACSegmentation<PointXYZ>, SACMODEL_PLANE + SAC_RANSAC, one plane for
                the whole cloud, inliers = ground; distance 0.2 m, 100 iterations,
                coefficient refinement on, PCL's fixed seed (12345) so runs repeat exactly
  --param name=value          repeatable: any detector parameter of the nodelet (method,
                              rows, cols, fov_up, fov_down, projection, row_source,
                              normal_z_min, ..., the local method's tolerances),
                              ransac_distance (m), ransac_iterations. Unknown name, bad or
                              out-of-range value: exit 2.
  --list-params               every --param name with its default, unit, range and meaning
  --sensor NAME               sensor preset for the projection (kitti, hdl64, os0-128, ...)
  --sensor-height H           KITTI / PCD: sensor H m above the target frame's origin,
                              sensor_to_target = translation (0, 0, H); default 1.73.
                              --sim: the height the detector is told (default: the true one)
  --mount-height H            --sim: the simulated sensor's true height above the floor, m
                              (default 1.8)
  --csv FILE                  per-scan rows (counts and percentages)
  --breakdown                 after the table, where the errors are (summed over all scans):
                              FP and FN per SemanticKITTI class; FP and FN per range band
                              (horizontal distance from the sensor in the target frame:
                              0-10-20-30-40-60-inf m); FP per height above the labelled
                              ground: the point's target-frame z minus the median z of the
                              points labelled ground (by --protocol) in the 3 x 3 block of
                              1 m x 1 m cells (x, y in the target frame) around the point's
                              cell; bands <-0.1, -0.1..0.1, 0.1..0.3, 0.3..0.5, 0.5..1, 1..2,
                              >=2 m, and no-ground where that block holds no ground point.
                              FN get the same height column (a miss is itself labelled
                              ground, so its block always has ground: how far it sits
                              from the ground around it). With several sequences also one
                              breakdown per sequence.
  --grid-png DIR              the free-space grid per scan (DIR/<scan>.png, 40 m at 0.1 m
                              around the sensor, 2 px a cell; the nodelet's grid defaults):
                              free light grey, unknown dark grey, occupied black, drop
                              edges red; one "grid" line per scan with its cell counts
  --grid-drop-height H        the grid's drop_height, m (default 0.15; 0: off, the grid of
                              releases before drop edges)
  --png DIR                   bird's-eye PNG per scan (DIR/<scan>.png): 800 x 800 px,
                              0.1 m/px, sensor in the centre, x forward = up, y left = left.
                              Colours: green = ground predicted ground (TP), magenta =
                              non-ground predicted ground (FP), blue = ground missed (FN),
                              light grey = non-ground predicted non-ground (TN), dark grey =
                              not scored, black = no point; errors are drawn on top.
  --help                      this text

Scoring: predicted ground = labels kGround and kTerrain (benchmark) or kGround alone
(hfsd: free space is paved ground). kObstacle AND kInvalid (no return, out of
[min_range, max_range]) are predicted non-ground, so a ground point the detector could not
use counts as a miss. Totals are summed over all scored points of all scans (not a mean of
per-scan values). hz = scans / total time of detect() (or the RANSAC fit) alone, steady_clock,
file I/O and the PCL conversion excluded.

Last line: RESULT protocol=... method=... scans=N points=N iou=.. precision=.. recall=..
f1=.. miou=.. hz=..   (percentages, points = all input points).
Exit status: 0 ok, 1 data error (missing/unreadable file, label count mismatch), 2 usage.
)";
}

struct Options : InputOptions {
  Options() { method = hfsd::toString(hfsd::Params().method); }  // the nodelet's default
  float step = hfsd::sim::kDefaultFrameStep;
  Protocol protocol = Protocol::Benchmark;
  std::string csv, png_dir, grid_png_dir;
  float grid_drop_height = hfsd::GridParams().drop_height;
  bool breakdown = false;
};

std::string fileName(std::string name) {
  for (char& ch : name) {
    if (ch == '/' || ch == '#' || ch == ' ') ch = '_';
  }
  return name;
}

void writeGridPng(const Options& o, const std::string& scan, const hfsd::Result& res,
                  const Eigen::Isometry3f& sensor_to_target) {
  hfsd::GridParams gp;
  gp.drop_height = o.grid_drop_height;
  const std::string problem = hfsd::checkGridParams(gp);
  if (!problem.empty()) throw UsageError("--grid-drop-height: " + problem);
  hfsd::OccupancyGridBuilder builder(gp);
  const hfsd::FreeSpaceGrid& g = builder.build(res, sensor_to_target, Eigen::Vector2f::Zero());
  std::size_t n[3] = {0, 0, 0};
  for (const std::int8_t c : g.data) ++n[c == hfsd::kCellUnknown ? 0 : c == hfsd::kCellFree ? 1 : 2];
  std::printf("grid      %s: free %zu occupied %zu unknown %zu cells, %zu drop edges (drop_height %g)\n", scan.c_str(),
              n[1], n[2], n[0], builder.dropEdges().size(), static_cast<double>(gp.drop_height));
  std::error_code ec;
  fs::create_directories(o.grid_png_dir, ec);
  const std::string path = (fs::path(o.grid_png_dir) / (fileName(scan) + ".png")).string();
  bool ok = false;
  try {
    ok = cv::imwrite(path, renderGrid(g, builder.dropEdges()));
  } catch (const cv::Exception& e) {
    throw EvalError("--grid-png '" + path + "': " + e.what());
  }
  if (!ok) throw EvalError("--grid-png '" + path + "': cv::imwrite failed");
}

Options parseArgs(int argc, char** argv, bool& help) {
  const auto own = [](const std::string& f, ArgReader& a, Options& o) {
    if (f == "--step") {
      o.step = parseFloat(a.value(f), f);
    } else if (f == "--protocol") {
      o.protocol = parseProtocol(a.value(f));
    } else if (f == "--csv") {
      o.csv = a.value(f);
    } else if (f == "--png") {
      o.png_dir = a.value(f);
    } else if (f == "--grid-png") {
      o.grid_png_dir = a.value(f);
    } else if (f == "--grid-drop-height") {
      o.grid_drop_height = parseFloat(a.value(f), f);
    } else if (f == "--breakdown") {
      o.breakdown = true;
    } else {
      return false;
    }
    return true;
  };
  return parseToolArgs<Options>(argc, argv, help, /*accept_kitti=*/false, "--root/--sequence, --pcd or --sim", own);
}

std::string pct(double v) {
  if (std::isnan(v)) return "nan";
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", 100.0 * v);
  return b;
}

struct Loader {
  std::string name;
  std::function<Frame()> load;
  std::string group;  // the sequence (several sequences), else empty
};

std::vector<Loader> makeLoaders(const Options& o) {
  std::vector<Loader> out;
  if (!o.root.empty()) {
    const std::vector<std::string> sequences = splitSequences(o.sequence);
    const bool several = sequences.size() > 1;
    for (const std::string& seq : sequences) io::checkKittiSequence(o.root, seq);
    for (const std::string& seq : sequences) {
      std::error_code ec;
      int last = o.last;
      if (!o.have_last) {
        last = o.first - 1;
        while (fs::exists(io::kittiScanPath(o.root, seq, last + 1), ec) &&
               fs::exists(io::kittiLabelPath(o.root, seq, last + 1), ec)) {
          ++last;
        }
        if (last < o.first) {
          throw EvalError("no labelled frame at " + io::kittiScanPath(o.root, seq, o.first) + " / " +
                          io::kittiLabelPath(o.root, seq, o.first));
        }
        if (fs::exists(io::kittiScanPath(o.root, seq, last + 1), ec)) {
          std::cerr << "note: sequence " << seq << " frame " << last + 1 << " has no label file; evaluating frames "
                    << o.first << ".." << last << " (use --last to choose)\n";
        }
      }
      for (int i = o.first; i <= last; ++i) {
        const std::string bin = io::kittiScanPath(o.root, seq, i);
        const std::string label = io::kittiLabelPath(o.root, seq, i);
        const float h = o.sensor_height;
        const std::string stem = fs::path(bin).stem().string();
        out.push_back({several ? seq + "/" + stem : stem, [bin, label, h] { return loadKittiFrame(bin, label, h); },
                       several ? seq : std::string()});
      }
    }
  } else if (!o.pcds.empty()) {
    for (const std::string& p : o.pcds) {
      const float h = o.sensor_height;
      out.push_back({fs::path(p).stem().string(), [p, h] { return loadPcdFrame(p, true, h); }, std::string()});
    }
  } else {
    for (int i = 0; i < o.frames; ++i) {
      const SimRequest r = simRequest(o, i, o.step);
      out.push_back({o.sim_scene + "#" + std::to_string(i), [r] { return simulateFrame(r); }, std::string()});
    }
  }
  return out;
}

/// --method: the detector's methods (hfsd::parseMethod) or ransac; UsageError naming all of them.
void checkMethod(const std::string& method) {
  if (method == "ransac") return;
  try {
    hfsd::parseMethod(method);
  } catch (const hfsd::InvalidInput&) {
    throw UsageError("unknown --method '" + method + "' (known: local, paper, ransac)");
  }
}

// Detector parameters for this input: sensor preset (or the simulator's beam model), then
// the --param overrides, then validation.
ToolParams finalParams(const Options& o, const Frame& first) {
  ToolParams p;
  if (first.has_sensor_model) {
    p.detector.sensor = first.sensor_model;
  } else if (!o.sensor.empty()) {
    p.detector.sensor = hfsd::sensorPreset(o.sensor);
  } else if (!o.root.empty()) {
    p.detector.sensor = hfsd::sensorPreset("kitti");
  }
  if (o.method != "ransac") p.detector.method = hfsd::parseMethod(o.method);
  for (const std::string& a : o.params) applyParamOverride(p, a);
  hfsd::validateParams(p.detector);
  p.syncRanges();
  return p;
}

void printRowHeader() {
  std::printf("%-20s %8s %8s %7s %8s %8s %8s %8s %7s %7s %7s %7s %7s %7s %8s\n", "scan", "points", "scored", "invalid",
              "TP", "FP", "FN", "TN", "IoU%", "prec%", "rec%", "F1%", "IoUng%", "mIoU%", "ms");
}

void printRow(const std::string& name, std::uint64_t points, std::uint64_t invalid, const Confusion& c, double ms) {
  const Metrics m = computeMetrics(c);
  std::printf("%-20s %8llu %8llu %7llu %8llu %8llu %8llu %8llu %7s %7s %7s %7s %7s %7s %8.2f\n",
              name.substr(0, 20).c_str(), static_cast<unsigned long long>(points),
              static_cast<unsigned long long>(c.scored()), static_cast<unsigned long long>(invalid),
              static_cast<unsigned long long>(c.tp), static_cast<unsigned long long>(c.fp),
              static_cast<unsigned long long>(c.fn), static_cast<unsigned long long>(c.tn), pct(m.iou).c_str(),
              pct(m.precision).c_str(), pct(m.recall).c_str(), pct(m.f1).c_str(), pct(m.iou_nonground).c_str(),
              pct(m.miou).c_str(), ms);
}

// What the run scores and how: input, protocol, parameters, transform (the first scan's).
void printPreamble(const Options& o, const std::string& input, const ToolParams& params, const Frame& f) {
  const hfsd::Params& d = params.detector;
  std::printf("hfsd_eval: input %s, method %s, protocol %s\n", input.c_str(), o.method.c_str(), toString(o.protocol));
  std::printf("protocol  %s\n", describe(o.protocol));
  std::printf(
      "scoring   predicted ground = %s; kObstacle and kInvalid (no return / out of range) are "
      "predicted non-ground\n",
      o.protocol == Protocol::Benchmark ? "kGround and kTerrain" : "kGround (paved) alone");
  std::printf("totals    summed over all scored points of all scans; hz = scans / time of %s alone\n",
              o.method == "ransac" ? "the RANSAC fit" : "detect()");
  if (o.method == "ransac") {
    std::printf("params    ransac_distance=%g ransac_iterations=%d min_range=%g max_range=%g\n",
                params.ransac.distance_threshold, params.ransac.max_iterations, params.ransac.min_range,
                params.ransac.max_range);
  } else {
    std::printf(
        "params    method=%s normal_z_min=%g sigma_factor=%g min_range=%g max_range=%g projection=%s "
        "row_source=%s rows=%d cols=%d fov_up=%g fov_down=%g\n",
        hfsd::toString(d.method), d.normal_z_min, d.sigma_factor, d.min_range, d.max_range,
        hfsd::toString(d.projection), hfsd::toString(d.row_source), d.sensor.rows, d.sensor.cols, d.sensor.fov_up_deg,
        d.sensor.fov_down_deg);
  }
  const Eigen::Vector3f t = f.sensor_to_target.translation();
  std::printf("transform sensor_to_target translation (%g, %g, %g)%s\n\n", t.x(), t.y(), t.z(),
              f.sensor_to_target.linear().isIdentity(1e-6F) ? ", no rotation" : ", with rotation");
}

// One --csv row of a scan.
void writeCsvRow(std::ofstream& csv, const Options& o, const std::string& name, const Frame& f, const Confusion& c,
                 std::uint64_t n_ground, std::uint64_t n_obstacle, std::uint64_t n_invalid, double ms) {
  const Metrics m = computeMetrics(c);
  csv << name << ',' << f.view.size() << ',' << c.scored() << ',' << c.unscored << ',' << n_ground << ',' << n_obstacle
      << ',' << n_invalid << ',' << c.tp << ',' << c.fp << ',' << c.fn << ',' << c.tn << ',' << pct(m.iou) << ','
      << pct(m.precision) << ',' << pct(m.recall) << ',' << pct(m.f1) << ',' << pct(m.iou_nonground) << ','
      << pct(m.miou) << ',' << ms << '\n';
  if (!csv) throw EvalError("--csv '" + o.csv + "': write failed");
}

int run(const Options& o) {
  // Catch unknown --param names and bad values before any I/O (exit 2).
  {
    ToolParams dry;
    for (const std::string& a : o.params) applyParamOverride(dry, a);
    checkMethod(o.method);
    if (!o.sensor.empty() && o.sim_scene.empty()) hfsd::sensorPreset(o.sensor);
  }
  const std::vector<Loader> loaders = makeLoaders(o);

  if (!o.png_dir.empty()) {
    std::error_code ec;
    fs::create_directories(o.png_dir, ec);
    if (ec || !fs::is_directory(o.png_dir)) {
      throw EvalError("--png '" + o.png_dir + "': cannot create directory" + (ec ? ": " + ec.message() : ""));
    }
  }
  std::ofstream csv;
  if (!o.csv.empty()) {
    csv.open(o.csv, std::ios::trunc);
    if (!csv) throw EvalError("--csv '" + o.csv + "': cannot create file");
    csv << "scan,points,scored,unscored,pred_ground,pred_obstacle,pred_invalid,tp,fp,fn,tn,"
           "iou_pct,precision_pct,recall_pct,f1_pct,iou_nonground_pct,miou_pct,time_ms\n";
  }

  const std::string input = !o.root.empty() ? "kitti:" + o.root + " sequence " + o.sequence
                            : !o.pcds.empty()
                                ? "pcd (" + std::to_string(o.pcds.size()) + " files)"
                                : "sim:" + o.sim_scene + " sensor " + (o.sensor.empty() ? "os0-128" : o.sensor);
  std::unique_ptr<hfsd::FreeSpaceDetector> detector;
  std::unique_ptr<RansacBaseline> ransac;
  ToolParams params;
  Confusion total;
  SurfaceSplit surface;
  Breakdown total_breakdown;
  // Per sequence (several sequences): sums in the order the sequences were given.
  struct Group {
    std::string name;
    Confusion c;
    Breakdown b;
    std::uint64_t points = 0, invalid = 0;
    double ms = 0.0;
  };
  std::vector<Group> groups;
  std::uint64_t total_points = 0, total_invalid = 0;
  double total_ms = 0.0;
  std::size_t scans = 0;

  for (const Loader& l : loaders) {
    Frame f = l.load();
    if (!f.hasLabels()) throw EvalError("scan '" + l.name + "': no labels");
    if (scans == 0) {
      params = finalParams(o, f);
      printPreamble(o, input, params, f);
      printRowHeader();
      if (o.method == "ransac") {
        ransac = std::make_unique<RansacBaseline>(params.ransac);
      } else {
        detector = std::make_unique<hfsd::FreeSpaceDetector>(params.detector);
      }
    }

    const std::vector<std::uint8_t>* predicted = nullptr;
    double ms = 0.0;
    try {
      if (ransac) {
        ransac->setInput(f.view);  // PCL conversion, not timed
        const Stopwatch w;
        predicted = &ransac->segment();
        ms = w.elapsedMs();
      } else {
        const Stopwatch w;
        const hfsd::Result& res = detector->detect(f.view, f.sensor_to_target);
        ms = w.elapsedMs();
        predicted = &res.point_labels;
        if (!o.grid_png_dir.empty()) writeGridPng(o, l.name, res, f.sensor_to_target);
      }
    } catch (const hfsd::InvalidInput& e) {
      throw EvalError("scan '" + l.name + "': " + e.what());
    }

    const Confusion c = score(o.protocol, *predicted, f.labels);
    std::uint64_t n_ground = 0, n_obstacle = 0, n_invalid = 0;
    for (const std::uint8_t p : *predicted) {
      n_ground += hfsd::isGround(p);
      n_obstacle += p == hfsd::kObstacle;
      n_invalid += !hfsd::isGround(p) && p != hfsd::kObstacle;
    }
    printRow(l.name, f.view.size(), n_invalid, c, ms);
    std::fflush(stdout);
    Breakdown b;
    if (o.breakdown) {
      b = breakdown(f.view, f.sensor_to_target, *predicted, f.labels, o.protocol);
      total_breakdown += b;
    }
    if (!l.group.empty()) {
      if (groups.empty() || groups.back().name != l.group) groups.push_back({l.group, {}, {}, 0, 0, 0.0});
      Group& g = groups.back();
      g.c += c;
      g.b += b;
      g.points += f.view.size();
      g.invalid += n_invalid;
      g.ms += ms;
    }
    total += c;
    surface += surfaceSplit(*predicted, f.labels);
    total_points += f.view.size();
    total_invalid += n_invalid;
    total_ms += ms;
    ++scans;

    if (csv.is_open()) writeCsvRow(csv, o, l.name, f, c, n_ground, n_obstacle, n_invalid, ms);
    if (!o.png_dir.empty()) {
      std::string file = l.name;
      for (char& ch : file) {
        if (ch == '/' || ch == '#' || ch == ' ') ch = '_';
      }
      const std::string path = (fs::path(o.png_dir) / (file + ".png")).string();
      const cv::Mat img = renderBirdsEye(f.view, f.sensor_to_target, *predicted, f.labels, o.protocol);
      bool ok = false;
      try {
        ok = cv::imwrite(path, img);
      } catch (const cv::Exception& e) {
        throw EvalError("--png '" + path + "': " + e.what());
      }
      if (!ok) throw EvalError("--png '" + path + "': cv::imwrite failed");
    }
  }

  for (const Group& g : groups) printRow("SEQ " + g.name, g.points, g.invalid, g.c, g.ms);
  printRow("TOTAL", total_points, total_invalid, total, total_ms);
  std::printf("%s\n", surfaceLine(surface).c_str());
  if (o.breakdown) {
    for (const Group& g : groups) printBreakdown(g.b, "sequence " + g.name);
    printBreakdown(total_breakdown, "TOTAL");
  }
  const Metrics m = computeMetrics(total);
  const double hz = total_ms > 0.0 ? 1000.0 * static_cast<double>(scans) / total_ms : 0.0;
  std::printf(
      "\nRESULT protocol=%s method=%s scans=%zu points=%llu iou=%s precision=%s recall=%s f1=%s miou=%s "
      "hz=%.1f\n",
      toString(o.protocol), o.method.c_str(), scans, static_cast<unsigned long long>(total_points), pct(m.iou).c_str(),
      pct(m.precision).c_str(), pct(m.recall).c_str(), pct(m.f1).c_str(), pct(m.miou).c_str(), hz);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return hfsd::eval::toolMain("hfsd_eval", argc, argv, parseArgs, printUsage, run); }
