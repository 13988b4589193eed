// hfsd_node: hfsd/FreeSpaceNodelet in a process of its own, for users who run no nodelet
// manager. The nodelet is loaded in-process with nodelet::Loader under this node's name, so
// its private parameters are this node's (`_sensor:=os0-128`, <param> in a launch file) and
// the command line's remappings (points:=/os_cloud_node/points) apply to it as to any node.
// ~num_worker_threads sets the loader's threads, as for a manager.
//
//   rosrun hfsd hfsd_node points:=/velodyne_points _sensor:=kitti
//
// Exit: 0 after a shutdown (Ctrl-C, rosnode kill) or --help, 1 when the nodelet cannot be
// loaded, 2 an unknown option or argument.
#include <cstdio>
#include <string>
#include <vector>

#include <nodelet/loader.h>
#include <ros/ros.h>

#include "ros/nodelet_params.hpp"

namespace {

void usage(std::FILE* out) {
  std::fputs(
      "usage: hfsd_node [points:=TOPIC] [_name:=value ...]   (rosrun hfsd hfsd_node, or a node in a launch file)\n"
      "Runs hfsd/FreeSpaceNodelet in a process of its own (no nodelet manager); its private\n"
      "parameters and remappings are the nodelet's. _num_worker_threads:=N sets the loader's threads.\n"
      "Private parameters (defaults; README \"Parameters\"):\n",
      out);
  for (const hfsd::ParamSpec& s : hfsd::nodeletParamTable().specs()) {
    std::fprintf(out, "  _%s:=%s%s%s\n", s.name, *s.default_text ? s.default_text : "''", *s.unit ? "  " : "", s.unit);
  }
  std::fputs("Exit: 0 after a shutdown, 1 the nodelet cannot be loaded, 2 an unknown option or argument.\n", out);
}

}  // namespace

int main(int argc, char** argv) {
  // --help before ros::init: it needs no master and starts nothing.
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    }
  }
  ros::init(argc, argv, "hfsd");
  for (int i = 1; i < argc; ++i) {  // what ros::init left: neither name:=value nor __name
    const std::string a = argv[i];
    std::fprintf(stderr, "hfsd_node: unknown %s '%s'\n", a.rfind('-', 0) == 0 ? "option" : "argument", a.c_str());
    usage(stderr);
    return 2;
  }
  // The loader's own services (load_nodelet, unload_nodelet, list) and ~num_worker_threads
  // live in the private namespace, as in a manager.
  nodelet::Loader loader(ros::NodeHandle("~"));
  const nodelet::M_string remappings(ros::names::getRemappings());
  nodelet::V_string nodelet_argv;
  std::vector<std::string> args;
  ros::removeROSArgs(argc, argv, args);
  for (std::size_t i = 1; i < args.size(); ++i) nodelet_argv.push_back(args[i]);
  if (!loader.load(ros::this_node::getName(), "hfsd/FreeSpaceNodelet", remappings, nodelet_argv)) {
    std::fprintf(stderr,
                 "hfsd_node: cannot load hfsd/FreeSpaceNodelet (is the package's devel or install "
                 "space sourced?)\n");
    return 1;
  }
  ros::spin();
  return 0;
}
