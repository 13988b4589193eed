// Wall-clock samples of named pipeline stages (hfsd_bench). Add a stage by name; the table
// lists the stages in the order they were first added.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace hfsd {
namespace eval {

/// Summary of a set of durations (ms). hz = 1000 / median.
struct TimingStats {
  std::size_t count = 0;
  double median_ms = 0.0;
  double p95_ms = 0.0;   ///< nearest-rank 95th percentile
  double mean_ms = 0.0;
  double min_ms = 0.0;
  double max_ms = 0.0;
  double hz() const { return median_ms > 0.0 ? 1000.0 / median_ms : 0.0; }
};

/// Summarises samples (copied and sorted); all zero for an empty set.
TimingStats summarize(std::vector<double> samples_ms);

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

/// Samples per stage, stages in first-added order.
class StageTimes {
 public:
  struct Stage {
    std::string name;
    std::string note;  ///< how it is measured (shown in the table)
    std::vector<double> samples_ms;
  };

  /// Declares a stage (optional: add() declares it too) so it gets a place and a note.
  void declare(const std::string& name, const std::string& note = "");
  void add(const std::string& name, double ms);
  const std::vector<Stage>& stages() const { return stages_; }
  /// nullptr when the stage does not exist.
  const Stage* find(const std::string& name) const;
  TimingStats stats(const std::string& name) const;
  void clear() { stages_.clear(); }

 private:
  Stage& get(const std::string& name);
  std::vector<Stage> stages_;
};

}  // namespace eval
}  // namespace hfsd
