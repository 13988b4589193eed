// Command-line reading shared by hfsd_eval and hfsd_bench: the argument walker and the
// input options both tools take.
#pragma once

#include <cstdint>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "hfsd/cloud_view.hpp"
#include "tools/eval/errors.hpp"
#include "tools/eval/frame.hpp"
#include "tools/eval/tool_params.hpp"

namespace hfsd {
namespace eval {

/// Walks argv; flags take their values from the following arguments.
class ArgReader {
 public:
  ArgReader(int argc, char** argv) : args_(argv + 1, argv + argc) {}

  bool done() const { return pos_ >= args_.size(); }
  /// The next flag (advances).
  const std::string& next() { return args_[pos_++]; }
  /// The value of `flag` (the next argument); UsageError when there is none.
  std::string value(const std::string& flag) {
    if (done()) throw UsageError(flag + " needs a value");
    return args_[pos_++];
  }
  /// All following arguments up to the next one starting with "--" (at least one).
  std::vector<std::string> values(const std::string& flag) {
    std::vector<std::string> out;
    while (!done() && args_[pos_].rfind("--", 0) != 0) out.push_back(args_[pos_++]);
    if (out.empty()) throw UsageError(flag + " needs at least one value");
    return out;
  }

 private:
  std::vector<std::string> args_;
  std::size_t pos_ = 0;
};

/// The options hfsd_eval and hfsd_bench share: the input clouds, their mount and the method.
struct InputOptions {
  std::vector<std::string> kitti;  ///< --kitti FILE.bin... (only where accepted)
  std::string root, sequence;      ///< --root DIR --sequence SS
  int first = 0, last = -1;        ///< --first N --last M
  bool have_last = false;
  std::vector<std::string> pcds;    ///< --pcd FILE...
  std::string sim_scene, sensor;    ///< --sim SCENE, --sensor NAME
  std::uint32_t seed = 1;           ///< --seed N (>= 0)
  int frames = 1;                   ///< --frames N (>= 1)
  float sensor_height = 1.73F;      ///< --sensor-height H
  bool have_sensor_height = false;  ///< --sensor-height given (--sim: the height the detector is told)
  float mount_height = 0.0F;        ///< --mount-height H (--sim: the simulated sensor's; 0: the simulator's)
  std::string method;               ///< --method NAME (the tool's default until given)
  std::vector<std::string> params;  ///< --param name=value, repeatable
};

/// Reads `flag` and its values into `o` when it is one of InputOptions' flags (--kitti only
/// with `accept_kitti`); false, reading nothing, for any other flag. UsageError for a bad value.
bool readInputOption(const std::string& flag, ArgReader& a, bool accept_kitti, InputOptions& o);

/// The sequences of --sequence: comma-separated names ("00,02" -> {"00", "02"}); UsageError
/// for an empty name or a repeated one.
std::vector<std::string> splitSequences(const std::string& list);

/// The simulated frame `index` of the --sim options (scene, sensor, seed, --mount-height; the
/// detector is told --sensor-height when given, else the true mount), `step_m` apart.
SimRequest simRequest(const InputOptions& o, int index, float step_m);

/// UsageError unless exactly one input is given (`inputs`: their names for the message, e.g.
/// "--root/--sequence, --pcd or --sim"), --root comes with --sequence and first <= last.
void checkInputOptions(const InputOptions& o, const std::string& inputs);

/// UsageError for an argument no option of the tool reads: "unknown option '--x'", or
/// "unknown argument 'x'" when it does not start with '-'.
[[noreturn]] void unknownArgument(const std::string& arg);

/// The command line of a tool that reads InputOptions: --help or -h (help = true; nothing
/// after it is read or checked), the input options (readInputOption), the tool's own flags
/// (`own(flag, reader, options)` reads one and returns true, or returns false for a flag it
/// does not know: unknownArgument), then checkInputOptions(options, inputs).
template <class Options, class Own>
Options parseToolArgs(int argc, char** argv, bool& help, bool accept_kitti, const std::string& inputs, Own own) {
  Options o;
  ArgReader a(argc, argv);
  help = false;
  while (!a.done()) {
    const std::string f = a.next();
    if (f == "--help" || f == "-h") {
      help = true;
      return o;
    }
    if (!readInputOption(f, a, accept_kitti, o) && !own(f, a, o)) unknownArgument(f);
  }
  checkInputOptions(o, inputs);
  return o;
}

/// The tools' main(): the parameter list on --list-params (paramListText), the options from
/// `parse(argc, argv, help)`, the usage text on --help, else `run(options)`'s exit code. A usage error or a refused
/// value (UsageError, InvalidInput: a bad --param, method or sensor) prints "<tool>: <what>" and exits 2; any other
/// failure (a data error, ...) "<tool>: error: <what>" and exits 1.
template <class Parse, class Usage, class Run>
int toolMain(const char* tool, int argc, char** argv, Parse parse, Usage usage, Run run) {
  try {
    for (int i = 1; i < argc; ++i) {
      if (std::string(argv[i]) == "--list-params") {
        std::cout << paramListText();
        return 0;
      }
    }
    bool help = false;
    const auto o = parse(argc, argv, help);
    if (help) {
      usage(std::cout);
      return 0;
    }
    return run(o);
  } catch (const UsageError& e) {
    std::cerr << tool << ": " << e.what() << '\n';
    return 2;
  } catch (const InvalidInput& e) {
    std::cerr << tool << ": " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << tool << ": error: " << e.what() << '\n';
    return 1;
  }
}

}  // namespace eval
}  // namespace hfsd
