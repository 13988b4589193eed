// Ground-segmentation metrics under the two SemanticKITTI evaluation protocols.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hfsd {
namespace eval {

/// Which labels count as ground (the data set's README: ../shared/data/README.md beside the project).
enum class Protocol {
  Hfsd,       ///< the paper's: ground = {40, 44, 48, 49, 60}; all else non-ground; 0, 1 unscored
  Benchmark,  ///< Patchwork++ convention: ground = {40, 44, 48, 49, 60, 72}; 70, 0, 1 unscored
};

/// "hfsd" / "benchmark"; throws UsageError listing both.
Protocol parseProtocol(const std::string& s);
const char* toString(Protocol p);
/// One line describing the class mapping of a protocol (for tool output and --help).
const char* describe(Protocol p);

/// Ground truth of one point under a protocol.
enum class Truth : std::uint8_t { Unscored, Ground, NonGround };

/// Truth of a raw SemanticKITTI label (the instance bits are ignored).
Truth groundTruth(Protocol protocol, std::uint32_t raw_label);

/// Point counts of one scan or of many (operator+=). "Positive" = ground.
struct Confusion {
  std::uint64_t tp = 0;        ///< predicted ground, truth ground
  std::uint64_t fp = 0;        ///< predicted ground, truth non-ground
  std::uint64_t fn = 0;        ///< predicted non-ground, truth ground
  std::uint64_t tn = 0;        ///< predicted non-ground, truth non-ground
  std::uint64_t unscored = 0;  ///< truth unscored (whatever the prediction)

  void add(bool predicted_ground, Truth truth) {
    switch (truth) {
      case Truth::Unscored: ++unscored; break;
      case Truth::Ground: predicted_ground ? ++tp : ++fn; break;
      case Truth::NonGround: predicted_ground ? ++fp : ++tn; break;
    }
  }
  std::uint64_t scored() const { return tp + fp + fn + tn; }
  std::uint64_t total() const { return scored() + unscored; }
  Confusion& operator+=(const Confusion& o) {
    tp += o.tp;
    fp += o.fp;
    fn += o.fn;
    tn += o.tn;
    unscored += o.unscored;
    return *this;
  }
};

/// Fractions in [0, 1]; NaN where the denominator is 0 (e.g. IoU of a scan without ground).
struct Metrics {
  double iou = 0.0;            ///< ground IoU = TP / (TP + FP + FN)
  double precision = 0.0;      ///< TP / (TP + FP)
  double recall = 0.0;         ///< TP / (TP + FN)
  double f1 = 0.0;             ///< 2 TP / (2 TP + FP + FN)
  double iou_nonground = 0.0;  ///< TN / (TN + FN + FP)
  double miou = 0.0;           ///< mean of iou and iou_nonground
};

Metrics computeMetrics(const Confusion& c);

/// Whether a predicted label counts as ground under a protocol: benchmark (ground
/// segmentation) both ground labels, kGround and kTerrain; hfsd (free space) kGround only.
bool predictedGround(Protocol protocol, std::uint8_t label);

/// Scores per-point predictions (hfsd::Label, counted by predictedGround(); kObstacle and
/// kInvalid are predicted non-ground) against raw SemanticKITTI labels.
/// Throws EvalError when the two vectors differ in length.
Confusion score(Protocol protocol, const std::vector<std::uint8_t>& predicted,
                const std::vector<std::uint32_t>& raw_labels);

/// How the ground labels split by surface: points of the paved classes (40, 44, 48, 49, 60),
/// terrain (72) and vegetation (70) predicted kGround (paved) or kTerrain.
struct SurfaceSplit {
  std::uint64_t paved_as_paved = 0, paved_as_terrain = 0;
  std::uint64_t terrain_as_paved = 0, terrain_as_terrain = 0;
  std::uint64_t vegetation_as_paved = 0, vegetation_as_terrain = 0;
  SurfaceSplit& operator+=(const SurfaceSplit& o);
};

SurfaceSplit surfaceSplit(const std::vector<std::uint8_t>& predicted, const std::vector<std::uint32_t>& raw_labels);

/// One line: "SURFACE paved_ground=N as_terrain=P% terrain_ground=N as_terrain=P% ..."
/// (each share of the points of that class predicted ground).
std::string surfaceLine(const SurfaceSplit& s);

}  // namespace eval
}  // namespace hfsd
