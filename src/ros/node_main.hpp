// main() of hfsd's ROS executables that take no arguments of their own (hfsd_replay,
// hfsd_demo_monitor, hfsd_label_view): ros::init takes the name:=value arguments out of argv,
// --help prints the usage, any other argument is refused, a failure is one line on stderr.
#pragma once

#include <cstdio>
#include <exception>
#include <string>

#include <ros/ros.h>

namespace hfsd {
namespace ros_node {

/// A failure: "<tool>: <what>" on stderr (ROS may be shut down already, its log would not
/// show it); returns 1, the exit code of a failure.
inline int fail(const char* tool, const std::string& what) {
  std::fprintf(stderr, "%s: %s\n", tool, what.c_str());
  std::fflush(stderr);
  return 1;
}

/// ros::init as node `tool`, then: --help or -h prints `usage` (exit 0); any other argument
/// left is "unknown option" or "unknown argument" with the usage (exit 2); else run()'s exit
/// code. An exception from any of it: fail (exit 1).
template <class Run>
int nodeMain(const char* tool, int argc, char** argv, const std::string& usage, Run run) {
  try {
    ros::init(argc, argv, tool);
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--help" || a == "-h") {
        std::fputs(usage.c_str(), stdout);
        return 0;
      }
      std::fprintf(stderr, "%s: unknown %s '%s'\n%s", tool, a.rfind('-', 0) == 0 ? "option" : "argument", a.c_str(),
                   usage.c_str());
      return 2;
    }
    return run();
  } catch (const std::exception& e) {
    return fail(tool, e.what());
  } catch (...) {
    return fail(tool, "unknown exception");
  }
}

}  // namespace ros_node
}  // namespace hfsd
