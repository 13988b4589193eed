// Wall time of named stages (steady_clock, ms): the core's per-call stage times
// (Result::stage_ms, OccupancyGridBuilder::stageMs, ObstacleClusterer::stageMs) and
// hfsd_bench's samples over many calls share one type. For diagnostics and benchmarks,
// never for decisions.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace hfsd {

/// Summary of a set of durations (ms). hz = 1000 / median.
struct TimingStats {
  std::size_t count = 0;
  double median_ms = 0.0;
  double p95_ms = 0.0;  ///< nearest-rank 95th percentile
  double mean_ms = 0.0;
  double min_ms = 0.0;
  double max_ms = 0.0;
  double hz() const { return median_ms > 0.0 ? 1000.0 / median_ms : 0.0; }
};

/// Summarises samples (copied and sorted); all zero for an empty set.
TimingStats summarize(std::vector<double> samples_ms);

/// Samples (ms) per named stage, stages in first-named order. A core stage holds the samples
/// of the last call only (usually one; the time of the call's stage is their sum, ms()).
class StageTimes {
 public:
  struct Stage {
    std::string name;
    std::string note;  ///< how it is measured (shown in hfsd_bench's table)
    std::vector<double> samples_ms;
  };

  /// Declares a stage (optional: add() declares it too) so it gets a place and a note.
  void declare(std::string_view name, std::string_view note = "");
  void add(std::string_view name, double ms);
  /// Adds each stage of `call` (one call's stages: its ms()) as a sample of the stage of the
  /// same name behind `prefix` (" grid: " + "walk").
  void addEach(const StageTimes& call, std::string_view prefix = "");
  /// The sum of the stage's samples; 0 when it does not exist or has none.
  double ms(std::string_view name) const;
  /// The sum of every stage's samples.
  double totalMs() const;
  const std::vector<Stage>& stages() const { return stages_; }
  /// nullptr when the stage does not exist.
  const Stage* find(std::string_view name) const;
  TimingStats stats(std::string_view name) const;
  /// Drops every sample; the stages keep their place and note (and their buffers).
  void clearSamples();
  void clear() { stages_.clear(); }

 private:
  Stage& get(std::string_view name);
  std::vector<Stage> stages_;
};

/// steady_clock stopwatch.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  void restart() { start_ = std::chrono::steady_clock::now(); }
  double elapsedMs() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// Runs f once and returns its duration in ms.
template <class F>
double timeMs(F&& f) {
  const Stopwatch w;
  std::forward<F>(f)();
  return w.elapsedMs();
}

/// Times consecutive stages of one call into `times` (its samples cleared first): lap(name)
/// adds the time since the previous lap (or since construction) to stage `name`.
class StageTimer {
 public:
  explicit StageTimer(StageTimes& times) : times_(times) {
    times_.clearSamples();
    last_ = std::chrono::steady_clock::now();
  }
  /// Adds the time since the previous lap to `name`, less `exclude_ms` (a part of it that is
  /// a stage of its own); returns the time since the previous lap.
  double lap(std::string_view name, double exclude_ms = 0.0) {
    const std::chrono::steady_clock::time_point now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    times_.add(name, ms - exclude_ms);
    last_ = now;
    return ms;
  }

 private:
  StageTimes& times_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace hfsd
