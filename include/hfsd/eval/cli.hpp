// Minimal command-line reading shared by hfsd_eval and hfsd_bench.
#pragma once

#include <string>
#include <vector>

#include "hfsd/eval/errors.hpp"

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

}  // namespace eval
}  // namespace hfsd
