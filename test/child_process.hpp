// Runs an executable of the package as a child process for a test: exit code, stdout, stderr.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace hfsd_test {

struct Outcome {
  int code = -1;  // exit code; 124: ended by `timeout` (hung)
  std::string out, err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Runs `command` through the shell under `timeout` (which only ends a hung process; no
/// assertion depends on how long it takes).
inline Outcome runCommand(const std::string& command, int timeout_s) {
  static int n = 0;
  const std::string base =
      ::testing::TempDir() + "hfsd_child_" + std::to_string(::getpid()) + "_" + std::to_string(++n);
  const std::string full =
      "timeout " + std::to_string(timeout_s) + " " + command + " >" + base + ".out 2>" + base + ".err";
  const int status = std::system(full.c_str());
  Outcome r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

}  // namespace hfsd_test
