// Error types of the evaluation tools: they decide the exit code of hfsd_eval / hfsd_bench.
#pragma once

#include <stdexcept>

#include "io/points.hpp"

namespace hfsd {
namespace eval {

/// A data problem (missing or unreadable file, wrong label count, bad PCD fields): the I/O
/// unit's error. The message names the file and the problem. Tools exit with status 1.
using EvalError = io::DataError;

/// A bad command line (unknown flag or parameter, malformed value). Tools exit with status 2.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace eval
}  // namespace hfsd
