// Tests of the evaluation library behind hfsd_eval / hfsd_bench: metrics, protocols,
// SemanticKITTI I/O, PCD layouts, the RANSAC baseline, and the paper method on a real frame.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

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

// A fresh temporary directory per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ =
        fs::temp_directory_path() / ("hfsd_test_eval_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

void writeLabels(const std::string& path, const std::vector<std::uint32_t>& labels) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(labels.data()), static_cast<std::streamsize>(labels.size() * 4));
}

// Error message of a throwing call, empty when it does not throw EvalError.
template <class F>
std::string evalErrorOf(F&& f) {
  try {
    f();
  } catch (const EvalError& e) {
    return e.what();
  }
  return "";
}

TEST(Metrics, HandCountedTenPoints) {
  // 4 TP, 1 FP, 2 FN, 3 TN. The upper 16 bits (instance ids) must be ignored.
  const std::uint32_t road = 40 | (7U << 16), car = 10 | (3U << 16);
  const std::vector<std::uint32_t> truth = {road, road, road, road, car, road, road, car, car, car};
  const std::vector<std::uint8_t> pred = {hfsd::kGround,   hfsd::kGround,   hfsd::kGround,   hfsd::kGround,
                                          hfsd::kGround,   hfsd::kObstacle, hfsd::kObstacle, hfsd::kObstacle,
                                          hfsd::kObstacle, hfsd::kObstacle};
  const Confusion c = score(Protocol::Hfsd, pred, truth);
  EXPECT_EQ(c.tp, 4U);
  EXPECT_EQ(c.fp, 1U);
  EXPECT_EQ(c.fn, 2U);
  EXPECT_EQ(c.tn, 3U);
  EXPECT_EQ(c.unscored, 0U);
  const Metrics m = computeMetrics(c);
  EXPECT_DOUBLE_EQ(m.iou, 4.0 / 7.0);
  EXPECT_DOUBLE_EQ(m.precision, 4.0 / 5.0);
  EXPECT_DOUBLE_EQ(m.recall, 4.0 / 6.0);
  EXPECT_DOUBLE_EQ(m.f1, 8.0 / 11.0);
  EXPECT_DOUBLE_EQ(m.iou_nonground, 3.0 / 6.0);
  EXPECT_DOUBLE_EQ(m.miou, 0.5 * (4.0 / 7.0 + 0.5));

  // Summing two scans sums the counts (not the per-scan ratios).
  Confusion sum = c;
  Confusion other;
  other.add(true, Truth::Ground);
  sum += other;
  EXPECT_DOUBLE_EQ(computeMetrics(sum).iou, 5.0 / 8.0);
  // Undefined ratios are NaN, never a made-up 0 or 100.
  EXPECT_TRUE(std::isnan(computeMetrics(Confusion()).iou));
}

TEST(Metrics, InvalidPredictionCountsAsNonGround) {
  const Confusion c = score(Protocol::Benchmark, {hfsd::kInvalid, hfsd::kInvalid}, {40, 50});
  EXPECT_EQ(c.fn, 1U);  // ground the detector could not use: a miss
  EXPECT_EQ(c.tn, 1U);
  EXPECT_THROW(score(Protocol::Benchmark, {hfsd::kGround}, {40, 40}), EvalError);
}

TEST(Protocols, ClassMapping) {
  for (const Protocol p : {Protocol::Hfsd, Protocol::Benchmark}) {
    for (const std::uint32_t g : {40U, 44U, 48U, 49U, 60U}) EXPECT_EQ(groundTruth(p, g), Truth::Ground) << g;
    EXPECT_EQ(groundTruth(p, 0), Truth::Unscored);
    EXPECT_EQ(groundTruth(p, 1), Truth::Unscored);
    EXPECT_EQ(groundTruth(p, 1 | (5U << 16)), Truth::Unscored);
    EXPECT_EQ(groundTruth(p, 50), Truth::NonGround);   // building
    EXPECT_EQ(groundTruth(p, 252), Truth::NonGround);  // moving car
    EXPECT_EQ(groundTruth(p, 40 | (9U << 16)), Truth::Ground);
  }
  // Terrain: ground only in the benchmark protocol.
  EXPECT_EQ(groundTruth(Protocol::Benchmark, 72), Truth::Ground);
  EXPECT_EQ(groundTruth(Protocol::Hfsd, 72), Truth::NonGround);
  // Vegetation: not scored in the benchmark, non-ground in hfsd.
  EXPECT_EQ(groundTruth(Protocol::Benchmark, 70), Truth::Unscored);
  EXPECT_EQ(groundTruth(Protocol::Hfsd, 70), Truth::NonGround);

  EXPECT_EQ(parseProtocol("hfsd"), Protocol::Hfsd);
  EXPECT_EQ(parseProtocol("benchmark"), Protocol::Benchmark);
  EXPECT_THROW(parseProtocol("patchwork"), UsageError);
}

TEST(KittiIo, BinRoundTripAndFrame) {
  TempDir dir;
  const std::vector<float> xyzi = {1.0F, 2.0F, -1.5F, 0.25F, -3.0F, 0.5F, 0.0F, 1.0F, 10.0F, -20.0F, 0.125F, 0.0F};
  const std::string bin = dir.file("000000.bin");
  io::writeKittiBin(bin, xyzi);
  EXPECT_EQ(fs::file_size(bin), xyzi.size() * 4);
  EXPECT_EQ(io::readKittiBin(bin), xyzi);

  writeLabels(dir.file("000000.label"), {40, 72 | (1U << 16), 10});
  const Frame f = loadKittiFrame(bin, dir.file("000000.label"), 1.73F);
  ASSERT_EQ(f.view.size(), 3U);
  EXPECT_EQ(f.view.point_step, 16U);
  EXPECT_FLOAT_EQ(hfsd::readField(f.view.point(0, 2), f.view.x), 10.0F);
  EXPECT_FLOAT_EQ(hfsd::readField(f.view.point(0, 1), f.view.z), 0.0F);
  EXPECT_EQ(f.labels, (std::vector<std::uint32_t>{40, 72 | (1U << 16), 10}));
  EXPECT_FLOAT_EQ(f.sensor_to_target.translation().z(), 1.73F);
  EXPECT_TRUE(f.sensor_to_target.linear().isIdentity());

  // A size that is not a multiple of 16 bytes is an error naming the file.
  std::ofstream(dir.file("bad.bin"), std::ios::binary).write("0123456789", 10);
  const std::string e = evalErrorOf([&] { io::readKittiBin(dir.file("bad.bin")); });
  EXPECT_NE(e.find("bad.bin"), std::string::npos) << e;
  EXPECT_NE(e.find("multiple of 16"), std::string::npos) << e;
  const std::string missing = evalErrorOf([&] { io::readKittiBin(dir.file("nope.bin")); });
  EXPECT_NE(missing.find("nope.bin"), std::string::npos) << missing;
  EXPECT_NE(missing.find("no such file"), std::string::npos) << missing;
}

TEST(KittiIo, LabelLengthMismatchIsAnError) {
  TempDir dir;
  writeLabels(dir.file("a.label"), {40, 40, 50});
  EXPECT_EQ(io::readKittiLabels(dir.file("a.label"), 3).size(), 3U);
  const std::string e = evalErrorOf([&] { io::readKittiLabels(dir.file("a.label"), 4); });
  EXPECT_NE(e.find("a.label"), std::string::npos) << e;
  EXPECT_NE(e.find("3 labels"), std::string::npos) << e;
  EXPECT_NE(e.find("4 points"), std::string::npos) << e;
  // A truncated file (not whole uint32s) as well.
  std::ofstream(dir.file("b.label"), std::ios::binary).write("abcdef", 6);
  EXPECT_NE(evalErrorOf([&] { io::readKittiLabels(dir.file("b.label"), 1); }).find("multiple of 4"), std::string::npos);
  // And through the frame loader.
  io::writeKittiBin(dir.file("s.bin"), std::vector<float>(4 * 4, 1.0F));
  EXPECT_THROW(loadKittiFrame(dir.file("s.bin"), dir.file("a.label"), 1.73F), EvalError);
}

TEST(PcdFrame, HonoursFieldOffsetsAndReadsLabels) {
  TempDir dir;
  // label first, x last: nothing about the layout may be assumed.
  const std::string path = dir.file("odd.pcd");
  std::ofstream(path) << "# .PCD v0.7\nVERSION 0.7\nFIELDS label intensity z y x\nSIZE 4 4 4 4 4\n"
                         "TYPE U F F F F\nCOUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\n"
                         "POINTS 4\nDATA ascii\n"
                         "40 0.5 -1.7 0.5 5\n72 0.5 -1.6 1.5 6\n50 0.1 1.0 2.5 7\n0 0 0 0 0\n";
  const Frame f = loadPcdFrame(path, true, 0.0F);
  ASSERT_EQ(f.view.width, 2U);
  ASSERT_EQ(f.view.height, 2U);
  EXPECT_EQ(f.view.point_step, 20U);
  EXPECT_EQ(f.view.x.offset, 16U);
  EXPECT_FLOAT_EQ(hfsd::readField(f.view.point(1, 0), f.view.x), 7.0F);
  EXPECT_FLOAT_EQ(hfsd::readField(f.view.point(1, 0), f.view.y), 2.5F);
  EXPECT_FLOAT_EQ(hfsd::readField(f.view.point(0, 1), f.view.z), -1.6F);
  EXPECT_EQ(f.labels, (std::vector<std::uint32_t>{40, 72, 50, 0}));

  // hfsd_sim's ground-truth field is gt_label; it wins over a field named label.
  const std::string gt = dir.file("gt.pcd");
  std::ofstream(gt)
      << "VERSION 0.7\nFIELDS x y z label gt_label\nSIZE 4 4 4 1 2\nTYPE F F F U U\nCOUNT 1 1 1 1 1\n"
         "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n5 0 -1.7 2 48\n6 1 -1.7 1 72\n";
  EXPECT_EQ(loadPcdFrame(gt, true, 0.0F).labels, (std::vector<std::uint32_t>{48, 72}));

  // Without a label field: an error when labels are required, fine otherwise.
  const std::string nolabel = dir.file("nolabel.pcd");
  std::ofstream(nolabel) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\n"
                            "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n";
  const std::string e = evalErrorOf([&] { loadPcdFrame(nolabel, true, 0.0F); });
  EXPECT_NE(e.find("nolabel.pcd"), std::string::npos) << e;
  EXPECT_NE(e.find("label"), std::string::npos) << e;
  EXPECT_FALSE(loadPcdFrame(nolabel, false, 0.0F).hasLabels());
  EXPECT_THROW(loadPcdFrame(dir.file("absent.pcd"), false, 0.0F), EvalError);
}

TEST(ToolParams, OverridesAndUnknownNames) {
  ToolParams p;
  applyParamOverride(p, "normal_z_min=0.8");
  applyParamOverride(p, "rows=128");
  applyParamOverride(p, "fov_down=-45");
  applyParamOverride(p, "projection=spherical");
  applyParamOverride(p, "ransac_distance=0.3");
  applyParamOverride(p, "step_height=0.3");
  EXPECT_FLOAT_EQ(p.detector.normal_z_min, 0.8F);
  EXPECT_EQ(p.detector.sensor.rows, 128);
  EXPECT_FLOAT_EQ(p.detector.sensor.fov_down_deg, -45.0F);
  EXPECT_EQ(p.detector.projection, hfsd::ProjectionMode::Spherical);
  EXPECT_DOUBLE_EQ(p.ransac.distance_threshold, 0.3F);
  EXPECT_FLOAT_EQ(p.detector.step_height, 0.3F);
  EXPECT_THROW(applyParamOverride(p, "normal_zmin=0.8"), UsageError);  // typo: unknown name
  EXPECT_THROW(applyParamOverride(p, "rows=12x"), UsageError);         // trailing garbage
  EXPECT_THROW(applyParamOverride(p, "sigma_factor"), UsageError);     // no value
  EXPECT_THROW(applyParamOverride(p, "projection=cylindrical"), UsageError);
  // Out of range: refused with the table's message, the value not clamped.
  try {
    applyParamOverride(p, "normal_z_min=1.5");
    ADD_FAILURE() << "normal_z_min=1.5 accepted";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("normal_z_min: 1.5 is outside [0, 1]"), std::string::npos) << e.what();
  }
  EXPECT_FLOAT_EQ(p.detector.normal_z_min, 0.8F);
}

// Reads argv the way hfsd_eval and hfsd_bench do: input options, anything else is the tool's.
InputOptions readInputs(std::vector<std::string> args, bool accept_kitti, std::vector<std::string>* other = nullptr) {
  args.insert(args.begin(), "tool");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  ArgReader a(static_cast<int>(argv.size()), argv.data());
  InputOptions o;
  while (!a.done()) {
    const std::string f = a.next();
    if (!readInputOption(f, a, accept_kitti, o) && other) other->push_back(f);
  }
  return o;
}

TEST(Cli, SharedInputOptions) {
  std::vector<std::string> other;
  const InputOptions o = readInputs(
      {"--root",          "/d",     "--sequence", "00",       "--first", "2",        "--last",   "5",     "--repeat",
       "--sensor-height", "1.5",    "--param",    "rows=64",  "--param", "cols=512", "--method", "paper", "--sensor",
       "hdl64",           "--seed", "7",          "--frames", "3"},
      false, &other);
  EXPECT_EQ(o.root, "/d");
  EXPECT_EQ(o.sequence, "00");
  EXPECT_EQ(o.first, 2);
  EXPECT_EQ(o.last, 5);
  EXPECT_TRUE(o.have_last);
  EXPECT_FLOAT_EQ(o.sensor_height, 1.5F);
  EXPECT_EQ(o.params, (std::vector<std::string>{"rows=64", "cols=512"}));
  EXPECT_EQ(o.method, "paper");
  EXPECT_EQ(o.sensor, "hdl64");
  EXPECT_EQ(o.seed, 7U);
  EXPECT_EQ(o.frames, 3);
  EXPECT_EQ(other, std::vector<std::string>{"--repeat"}) << "a tool's own flag is left to the tool";
  EXPECT_NO_THROW(checkInputOptions(o, "--root/--sequence"));

  // --kitti only where the tool accepts it; its files run to the next flag.
  other.clear();
  EXPECT_TRUE(readInputs({"--kitti", "a.bin"}, false, &other).kitti.empty());
  EXPECT_EQ(other, (std::vector<std::string>{"--kitti", "a.bin"})) << "--kitti read where not accepted";
  const InputOptions k = readInputs({"--kitti", "a.bin", "b.bin", "--sensor-height", "2"}, true);
  EXPECT_EQ(k.kitti, (std::vector<std::string>{"a.bin", "b.bin"}));
  EXPECT_FLOAT_EQ(k.sensor_height, 2.0F);

  // Bad values and combinations, each by name.
  const auto usage = [](const auto& f) {
    try {
      f();
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(usage([] { readInputs({"--seed", "-1"}, true); }).find("--seed must be >= 0"), std::string::npos);
  EXPECT_NE(usage([] { readInputs({"--frames", "0"}, true); }).find("--frames must be >= 1"), std::string::npos);
  EXPECT_NE(usage([] { readInputs({"--first", "x"}, true); }).find("--first"), std::string::npos);
  EXPECT_NE(usage([] { readInputs({"--pcd"}, true); }).find("--pcd needs at least one value"), std::string::npos);
  EXPECT_NE(usage([] { readInputs({"--sim"}, true); }).find("--sim needs a value"), std::string::npos);
  const auto check = [&](std::vector<std::string> args) {
    return usage([&] { checkInputOptions(readInputs(std::move(args), true), "the inputs"); });
  };
  EXPECT_NE(check({}).find("give exactly one input: the inputs"), std::string::npos);
  EXPECT_NE(check({"--sim", "hall", "--pcd", "a.pcd"}).find("exactly one input"), std::string::npos);
  EXPECT_NE(check({"--root", "/d"}).find("--root needs --sequence"), std::string::npos);
  EXPECT_NE(check({"--sequence", "00"}).find("--sequence needs --root"), std::string::npos);
  EXPECT_NE(check({"--root", "/d", "--sequence", "00", "--first", "-1"}).find("--first must be >= 0"),
            std::string::npos);
  EXPECT_NE(
      check({"--root", "/d", "--sequence", "00", "--first", "4", "--last", "3"}).find("--last must be >= --first"),
      std::string::npos);
  EXPECT_EQ(check({"--root", "/d", "--sequence", "00", "--first", "3", "--last", "3"}), "no error");
  EXPECT_EQ(check({"--sim", "yard"}), "no error");
}

TEST(Cli, SeveralSequences) {
  EXPECT_EQ(splitSequences("00"), std::vector<std::string>{"00"});
  EXPECT_EQ(splitSequences("00,02,03,04,06"), (std::vector<std::string>{"00", "02", "03", "04", "06"}));
  const auto usage = [](const std::string& list) {
    try {
      splitSequences(list);
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(usage("00,,02").find("empty sequence name"), std::string::npos);
  EXPECT_NE(usage("00,").find("empty sequence name"), std::string::npos);
  EXPECT_NE(usage("").find("empty sequence name"), std::string::npos);
  EXPECT_NE(usage("00,02,00").find("sequence 00 given twice"), std::string::npos);
}

TEST(Breakdown, Bands) {
  EXPECT_EQ(rangeBand(0.0F), 0);
  EXPECT_EQ(rangeBand(9.99F), 0);
  EXPECT_EQ(rangeBand(10.0F), 1);
  EXPECT_EQ(rangeBand(39.9F), 3);
  EXPECT_EQ(rangeBand(59.9F), 4);
  EXPECT_EQ(rangeBand(500.0F), 5);
  EXPECT_EQ(rangeBandName(0), "0-10");
  EXPECT_EQ(rangeBandName(4), "40-60");
  EXPECT_EQ(rangeBandName(5), "60-inf");
  EXPECT_EQ(heightBand(-0.5F), 0);
  EXPECT_EQ(heightBand(0.0F), 1);
  EXPECT_EQ(heightBand(0.2F), 2);
  EXPECT_EQ(heightBand(0.4F), 3);
  EXPECT_EQ(heightBand(0.7F), 4);
  EXPECT_EQ(heightBand(1.5F), 5);
  EXPECT_EQ(heightBand(7.0F), 6);
  EXPECT_EQ(heightBand(std::nanf("")), 7);
  EXPECT_EQ(heightBandName(7), "no-ground");
  EXPECT_EQ(className(72), "terrain");
  EXPECT_EQ(className(51), "fence");
  EXPECT_EQ(className(1234), "class-1234");
}

// Hand-placed points: road around (5, 0) at z = 0 (one point at 0.04, so the median is
// the middle one), a car side above it, a pole at 25 m with no ground near it, a missed
// sidewalk point at 15 m, a missed terrain point at 45 m.
TEST(Breakdown, CountsPerClassRangeAndHeight) {
  const std::uint32_t road = 40 | (9U << 16), car = 10, pole = 80, sidewalk = 48, terrain = 72, veg = 70;
  struct P {
    float x, y, z;
    std::uint32_t label;
    std::uint8_t pred;
  };
  const std::vector<P> pts = {
      {5.0F, 0.0F, 0.00F, road, hfsd::kGround},        {5.5F, 0.5F, 0.04F, road, hfsd::kGround},
      {4.6F, -0.4F, -0.02F, road, hfsd::kGround},      {5.2F, 0.2F, 0.40F, car, hfsd::kGround},  // FP 0.4 m up
      {5.1F, -0.3F, 0.05F, car, hfsd::kGround},         // FP at the ground (~0.05 above the median 0)
      {5.3F, 0.1F, 1.20F, car, hfsd::kObstacle},        // TN
      {25.0F, 3.0F, 1.00F, pole, hfsd::kGround},        // FP, no labelled ground within 1.5 m
      {15.0F, 0.0F, 0.10F, sidewalk, hfsd::kObstacle},  // FN at 15 m
      {45.0F, 0.0F, 0.30F, terrain, hfsd::kInvalid},    // FN at 45 m (invalid counts as non-ground)
      {6.0F, 0.0F, 0.50F, veg, hfsd::kGround},          // vegetation: not scored (benchmark)
  };
  std::vector<float> xyz;
  std::vector<std::uint32_t> labels;
  std::vector<std::uint8_t> pred;
  for (const P& p : pts) {
    // Sensor frame: 1.73 m above the target frame.
    xyz.insert(xyz.end(), {p.x, p.y, p.z - 1.73F});
    labels.push_back(p.label);
    pred.push_back(p.pred);
  }
  const hfsd::CloudView view = hfsd::packedFloatView(xyz.data(), pts.size(), 3);
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.translation() = Eigen::Vector3f(0.0F, 0.0F, 1.73F);

  const std::vector<float> g = localGroundHeight(view, t, labels, Protocol::Benchmark);
  ASSERT_EQ(g.size(), pts.size());
  EXPECT_NEAR(g[3], 0.0F, 1e-5F) << "median of 0, 0.04, -0.02";
  EXPECT_TRUE(std::isnan(g[6])) << "the pole has no labelled ground nearby";
  EXPECT_NEAR(g[8], 0.30F, 1e-5F) << "a ground point alone in its block is its own ground";

  const Breakdown b = breakdown(view, t, pred, labels, Protocol::Benchmark);
  EXPECT_EQ(b.per_class.at(10).fp, 2U);
  EXPECT_EQ(b.per_class.at(10).truth, 3U);
  EXPECT_EQ(b.per_class.at(80).fp, 1U);
  EXPECT_EQ(b.per_class.at(48).fn, 1U);
  EXPECT_EQ(b.per_class.at(72).fn, 1U);
  EXPECT_EQ(b.per_class.at(40).fn, 0U);
  EXPECT_EQ(b.per_class.count(70), 0U) << "vegetation is not scored under the benchmark protocol";
  EXPECT_EQ(b.per_range[0].fp, 2U);  // the car points at 5 m
  EXPECT_EQ(b.per_range[0].truth, 6U);
  EXPECT_EQ(b.per_range[1].fn, 1U);  // sidewalk at 15 m
  EXPECT_EQ(b.per_range[2].fp, 1U);  // pole at 25 m
  EXPECT_EQ(b.per_range[4].fn, 1U);  // terrain at 45 m
  EXPECT_EQ(b.fp_per_height[heightBand(0.05F)], 1U);
  EXPECT_EQ(b.fp_per_height[heightBand(0.40F)], 1U);
  EXPECT_EQ(b.fp_per_height[kHeightBands - 1], 1U);  // the pole: no ground
  EXPECT_EQ(b.fn_per_height[heightBand(0.0F)], 2U);  // a miss is labelled ground: its own cell holds it

  // Under the hfsd protocol terrain is non-ground: the terrain point is not a miss there,
  // and vegetation predicted ground is a false positive.
  const Breakdown h = breakdown(view, t, pred, labels, Protocol::Hfsd);
  EXPECT_EQ(h.per_class.at(72).fn, 0U);
  EXPECT_EQ(h.per_class.at(70).fp, 1U);

  Breakdown sum = b;
  sum += b;
  EXPECT_EQ(sum.per_class.at(10).fp, 4U);
  EXPECT_EQ(sum.per_range[4].fn, 2U);
  EXPECT_EQ(sum.fp_per_height[kHeightBands - 1], 2U);

  // Sizes must match.
  EXPECT_THROW(breakdown(view, t, std::vector<std::uint8_t>(3, 0), labels, Protocol::Benchmark), EvalError);
}

TEST(StageTimes, MedianAndNearestRankP95) {
  std::vector<double> s;
  for (int i = 20; i >= 1; --i) s.push_back(i);  // 1..20 ms, unsorted
  const TimingStats t = summarize(s);
  EXPECT_EQ(t.count, 20U);
  EXPECT_DOUBLE_EQ(t.median_ms, 10.5);
  EXPECT_DOUBLE_EQ(t.p95_ms, 19.0);  // ceil(0.95 * 20) = 19th smallest
  EXPECT_DOUBLE_EQ(t.hz(), 1000.0 / 10.5);
  StageTimes st;
  st.declare("b");
  st.add("a", 1.0);
  st.add("b", 2.0);
  ASSERT_EQ(st.stages().size(), 2U);
  EXPECT_EQ(st.stages()[0].name, "b");  // first-declared order kept
  EXPECT_DOUBLE_EQ(st.stats("a").median_ms, 1.0);
}

// One call's stages (two samples in "walk": their sum) become one sample each of the
// prefixed stages over many calls; totalMs sums every stage.
TEST(StageTimes, AddEachTakesOneCallsStagesBehindAPrefix) {
  StageTimes call;
  call.add("walk", 1.0);
  call.add("walk", 0.5);
  call.add("rays", 2.0);
  EXPECT_DOUBLE_EQ(call.totalMs(), 3.5);
  StageTimes runs;
  runs.declare(" grid: rays");
  runs.addEach(call, " grid: ");
  runs.addEach(call, " grid: ");
  ASSERT_EQ(runs.stages().size(), 2U);
  EXPECT_EQ(runs.stages()[0].name, " grid: rays");
  EXPECT_EQ(runs.stages()[1].name, " grid: walk");
  EXPECT_EQ(runs.find(" grid: walk")->samples_ms, (std::vector<double>{1.5, 1.5}));
  EXPECT_DOUBLE_EQ(runs.stats(" grid: rays").median_ms, 2.0);
  EXPECT_DOUBLE_EQ(runs.totalMs(), 7.0);
}

TEST(Ransac, PlaneInliersAreGroundAndRunsRepeat) {
  // A 20 x 20 m floor grid at z = -1.7 plus a 3 m high wall of points and one no-return.
  std::vector<float> pts;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) pts.insert(pts.end(), {-10.0F + 0.5F * i, -10.0F + 0.5F * j, -1.7F});
  }
  const std::size_t n_floor = pts.size() / 3;
  for (int i = 0; i < 20; ++i) {
    for (int k = 0; k < 10; ++k) pts.insert(pts.end(), {5.0F, -5.0F + 0.5F * i, -1.6F + 0.3F * k});
  }
  pts.insert(pts.end(), {0.0F, 0.0F, 0.0F});
  const hfsd::CloudView v = hfsd::packedFloatView(pts.data(), pts.size() / 3, 3);

  RansacBaseline r;
  r.setInput(v);
  const std::vector<std::uint8_t> first = r.segment();
  ASSERT_EQ(first.size(), v.size());
  std::size_t ground_on_floor = 0, ground_on_wall = 0;
  for (std::size_t i = 0; i < first.size() - 1; ++i) {
    (i < n_floor ? ground_on_floor : ground_on_wall) += hfsd::isGround(first[i]);
  }
  EXPECT_EQ(ground_on_floor, n_floor);
  EXPECT_EQ(ground_on_wall, 20U);  // only the wall's lowest row (0.1 m up) is within 0.2 m
  EXPECT_EQ(first.back(), hfsd::kInvalid);
  EXPECT_NEAR(std::abs(r.plane()[2]), 1.0F, 1e-3F);
  EXPECT_EQ(r.segment(), first);  // fixed seed: the same answer again
}

TEST(BirdsEye, ColoursAndPlacement) {
  // Ground point 5 m ahead predicted ground (TP), non-ground 5 m to the left predicted ground (FP).
  const std::vector<float> pts = {5.0F, 0.0F, -1.7F, 0.0F, 5.0F, -1.0F};
  const hfsd::CloudView v = hfsd::packedFloatView(pts.data(), 2, 3);
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.translation().z() = 1.73F;
  const cv::Mat img = renderBirdsEye(v, T, {hfsd::kGround, hfsd::kGround}, {40, 50}, Protocol::Hfsd);
  ASSERT_EQ(img.rows, 800);
  EXPECT_EQ(img.at<cv::Vec3b>(400 - 50, 400), colours::kTruePositive);   // ahead = up
  EXPECT_EQ(img.at<cv::Vec3b>(400, 400 - 50), colours::kFalsePositive);  // left = left
  EXPECT_THROW(renderBirdsEye(v, T, {hfsd::kGround}, {40, 50}, Protocol::Hfsd), EvalError);
  // Predicted terrain: its own colour where right (grass: ground in benchmark, not free in
  // hfsd), the error colours where wrong (a building called terrain is ground predicted).
  const cv::Mat t1 = renderBirdsEye(v, T, {hfsd::kTerrain, hfsd::kTerrain}, {72, 50}, Protocol::Benchmark);
  EXPECT_EQ(t1.at<cv::Vec3b>(400 - 50, 400), colours::kTerrainRight);
  EXPECT_EQ(t1.at<cv::Vec3b>(400, 400 - 50), colours::kFalsePositive);
  const cv::Mat t2 = renderBirdsEye(v, T, {hfsd::kTerrain, hfsd::kTerrain}, {72, 40}, Protocol::Hfsd);
  EXPECT_EQ(t2.at<cv::Vec3b>(400 - 50, 400), colours::kTerrainRight);   // grass not called free
  EXPECT_EQ(t2.at<cv::Vec3b>(400, 400 - 50), colours::kFalseNegative);  // road called terrain: missed
}

TEST(SimFrame, LabelsMatchPointsWhenSimulatorBuilt) {
  SimRequest r;
  r.scene = "flat";
  r.sensor = "os0-128";
  const Frame f = simulateFrame(r);
  ASSERT_TRUE(f.hasLabels());
  EXPECT_EQ(f.labels.size(), f.view.size());
  EXPECT_EQ(f.view.point_step, 48U);  // ouster-ros layout
  // On the flat floor the RANSAC plane is the floor: every scored ground point is an inlier.
  RansacBaseline rb;
  rb.setInput(f.view);
  const Metrics m = computeMetrics(score(Protocol::Hfsd, rb.segment(), f.labels));
  EXPECT_GT(m.recall, 0.99);
  EXPECT_THROW(
      [] {
        SimRequest bad;
        bad.scene = "moon";
        simulateFrame(bad);
      }(),
      UsageError);
}

std::string dataDir() {
  const fs::path p = fs::path(HFSD_SOURCE_DIR) / ".." / "shared" / "data";
  std::error_code ec;
  return fs::is_directory(p / "semantickitti", ec) ? p.string() : std::string();
}

TEST(RealData, PaperOnKittiFrame0) {
  const std::string data = dataDir();
  if (data.empty()) GTEST_SKIP() << "no ../shared/data next to the source tree (" << HFSD_SOURCE_DIR << ")";
  const std::string root = data + "/semantickitti";
  const Frame f = loadKittiFrame(io::kittiScanPath(root, "00", 0), io::kittiLabelPath(root, "00", 0), 1.73F);
  hfsd::Params p;
  p.method = hfsd::Method::Paper;
  p.sensor = hfsd::sensorPreset("kitti");
  hfsd::FreeSpaceDetector det(p);
  const hfsd::Result& res = det.detect(f.view, f.sensor_to_target);
  ASSERT_EQ(res.point_labels.size(), f.view.size());
  // Every KITTI point is a real return, so each gets ground or obstacle.
  for (const std::uint8_t l : res.point_labels) ASSERT_TRUE(l == hfsd::kGround || l == hfsd::kObstacle);
  const Metrics m = computeMetrics(score(Protocol::Benchmark, res.point_labels, f.labels));
  std::printf("[ RealData ] frame 000000 benchmark ground IoU %.2f %% (precision %.2f, recall %.2f)\n", 100 * m.iou,
              100 * m.precision, 100 * m.recall);
  EXPECT_GT(m.iou, 0.30);
  EXPECT_LT(m.iou, 0.95);
}

}  // namespace
