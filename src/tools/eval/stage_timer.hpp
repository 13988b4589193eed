// Wall-clock samples of named pipeline stages (hfsd_bench): the core's stage timer type
// (hfsd/stage_times.hpp), whose table lists the stages in the order they were first added.
#pragma once

#include "hfsd/stage_times.hpp"

namespace hfsd {
namespace eval {

using hfsd::StageTimes;
using hfsd::Stopwatch;
using hfsd::summarize;
using hfsd::timeMs;
using hfsd::TimingStats;

}  // namespace eval
}  // namespace hfsd
