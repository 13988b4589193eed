#include "tools/eval/cli.hpp"

#include "tools/eval/tool_params.hpp"

namespace hfsd {
namespace eval {

bool readInputOption(const std::string& f, ArgReader& a, bool accept_kitti, InputOptions& o) {
  if (f == "--kitti" && accept_kitti) {
    for (auto& p : a.values(f)) o.kitti.push_back(p);
  } else if (f == "--root") {
    o.root = a.value(f);
  } else if (f == "--sequence") {
    o.sequence = a.value(f);
  } else if (f == "--first") {
    o.first = parseInt(a.value(f), f);
  } else if (f == "--last") {
    o.last = parseInt(a.value(f), f);
    o.have_last = true;
  } else if (f == "--pcd") {
    for (auto& p : a.values(f)) o.pcds.push_back(p);
  } else if (f == "--sim") {
    o.sim_scene = a.value(f);
  } else if (f == "--sensor") {
    o.sensor = a.value(f);
  } else if (f == "--seed") {
    const int s = parseInt(a.value(f), f);
    if (s < 0) throw UsageError("--seed must be >= 0");
    o.seed = static_cast<std::uint32_t>(s);
  } else if (f == "--frames") {
    o.frames = parseInt(a.value(f), f);
    if (o.frames < 1) throw UsageError("--frames must be >= 1");
  } else if (f == "--sensor-height") {
    o.sensor_height = parseFloat(a.value(f), f);
    o.have_sensor_height = true;
  } else if (f == "--mount-height") {
    o.mount_height = parseFloat(a.value(f), f);
    if (!(o.mount_height > 0.0F)) throw UsageError("--mount-height must be > 0");
  } else if (f == "--method") {
    o.method = a.value(f);
  } else if (f == "--param") {
    o.params.push_back(a.value(f));
  } else {
    return false;
  }
  return true;
}

std::vector<std::string> splitSequences(const std::string& list) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = list.find(',', start);
    const std::string name = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (name.empty()) throw UsageError("--sequence '" + list + "': empty sequence name");
    for (const std::string& o : out) {
      if (o == name) throw UsageError("--sequence '" + list + "': sequence " + name + " given twice");
    }
    out.push_back(name);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

SimRequest simRequest(const InputOptions& o, int index, float step_m) {
  SimRequest r;
  r.scene = o.sim_scene;
  r.sensor = o.sensor.empty() ? "os0-128" : o.sensor;
  r.seed = o.seed;
  r.index = index;
  r.step_m = step_m;
  r.mount_height = o.mount_height;
  if (o.have_sensor_height) r.given_height = o.sensor_height;
  return r;
}

void unknownArgument(const std::string& arg) {
  throw UsageError(std::string(arg.rfind('-', 0) == 0 ? "unknown option '" : "unknown argument '") + arg +
                   "' (see --help)");
}

void checkInputOptions(const InputOptions& o, const std::string& inputs) {
  const int given =
      !o.kitti.empty() + (!o.root.empty() || !o.sequence.empty()) + !o.pcds.empty() + !o.sim_scene.empty();
  if (given != 1) throw UsageError("give exactly one input: " + inputs + " (see --help)");
  if (!o.root.empty() && o.sequence.empty()) throw UsageError("--root needs --sequence");
  if (o.root.empty() && !o.sequence.empty()) throw UsageError("--sequence needs --root");
  if (o.first < 0) throw UsageError("--first must be >= 0");
  if (o.have_last && o.last < o.first) throw UsageError("--last must be >= --first");
  if (o.mount_height > 0.0F && o.sim_scene.empty()) throw UsageError("--mount-height goes with --sim");
}

}  // namespace eval
}  // namespace hfsd
