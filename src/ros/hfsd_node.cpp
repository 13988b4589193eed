// hfsd_node: hfsd/FreeSpaceNodelet in a process of its own, for users who run no nodelet
// manager. The nodelet is loaded in-process with nodelet::Loader under this node's name, so
// its private parameters are this node's (`_sensor:=os0-128`, <param> in a launch file) and
// the command line's remappings (points:=/os_cloud_node/points) apply to it as to any node.
// ~num_worker_threads sets the loader's threads, as for a manager.
//
//   rosrun hfsd hfsd_node points:=/velodyne_points _sensor:=kitti
//
// Exit: 0 after a shutdown (Ctrl-C, rosnode kill), 1 when the nodelet cannot be loaded.
#include <cstdio>
#include <string>
#include <vector>

#include <nodelet/loader.h>
#include <ros/ros.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "hfsd");
  // The loader's own services (load_nodelet, unload_nodelet, list) and ~num_worker_threads
  // live in the private namespace, as in a manager.
  nodelet::Loader loader(ros::NodeHandle("~"));
  const nodelet::M_string remappings(ros::names::getRemappings());
  nodelet::V_string nodelet_argv;
  std::vector<std::string> args;
  ros::removeROSArgs(argc, argv, args);
  for (std::size_t i = 1; i < args.size(); ++i) nodelet_argv.push_back(args[i]);
  if (!loader.load(ros::this_node::getName(), "hfsd/FreeSpaceNodelet", remappings, nodelet_argv)) {
    std::fprintf(stderr, "hfsd_node: cannot load hfsd/FreeSpaceNodelet (is the package's devel or install "
                         "space sourced?)\n");
    return 1;
  }
  ros::spin();
  return 0;
}
