#include "hfsd/stage_times.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace hfsd {

TimingStats summarize(std::vector<double> s) {
  TimingStats t;
  t.count = s.size();
  if (s.empty()) return t;
  std::sort(s.begin(), s.end());
  const std::size_t n = s.size();
  t.median_ms = n % 2 ? s[n / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]);
  // Nearest rank: the smallest sample with at least 95 % of the samples at or below it.
  const std::size_t rank = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(n)));
  t.p95_ms = s[std::max<std::size_t>(rank, 1) - 1];
  t.mean_ms = std::accumulate(s.begin(), s.end(), 0.0) / static_cast<double>(n);
  t.min_ms = s.front();
  t.max_ms = s.back();
  return t;
}

StageTimes::Stage& StageTimes::get(std::string_view name) {
  for (Stage& s : stages_) {
    if (s.name == name) return s;
  }
  stages_.push_back(Stage{std::string(name), "", {}});
  return stages_.back();
}

void StageTimes::declare(std::string_view name, std::string_view note) {
  Stage& s = get(name);
  if (!note.empty()) s.note = std::string(note);
}

void StageTimes::add(std::string_view name, double ms) { get(name).samples_ms.push_back(ms); }

void StageTimes::addEach(const StageTimes& call, std::string_view prefix) {
  std::string name(prefix);
  for (const Stage& s : call.stages()) {
    name.resize(prefix.size());
    name += s.name;
    add(name, call.ms(s.name));
  }
}

double StageTimes::totalMs() const {
  double sum = 0.0;
  for (const Stage& s : stages_) sum += std::accumulate(s.samples_ms.begin(), s.samples_ms.end(), 0.0);
  return sum;
}

double StageTimes::ms(std::string_view name) const {
  const Stage* s = find(name);
  return s ? std::accumulate(s->samples_ms.begin(), s->samples_ms.end(), 0.0) : 0.0;
}

const StageTimes::Stage* StageTimes::find(std::string_view name) const {
  for (const Stage& s : stages_) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

TimingStats StageTimes::stats(std::string_view name) const {
  const Stage* s = find(name);
  return s ? summarize(s->samples_ms) : TimingStats();
}

void StageTimes::clearSamples() {
  for (Stage& s : stages_) s.samples_ms.clear();
}

}  // namespace hfsd
