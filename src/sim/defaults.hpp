// Defaults every simulating tool shares (hfsd_sim --step, hfsd_eval/hfsd_bench --sim --step,
// hfsd_replay ~sim_step), so one command line means the same scene sequence in each.
#pragma once

namespace hfsd {
namespace sim {

/// m the vehicle moves along +x from one simulated frame to the next.
constexpr float kDefaultFrameStep = 1.0F;

}  // namespace sim
}  // namespace hfsd
