// hfsd_manager_check: says when the nodelet manager hfsd.launch loads into does not exist.
// Debian's `nodelet load` waits for <manager>/load_nodelet without a word; hfsd.launch starts
// this beside it when it loads into a given manager (manager:=/lidar_manager).
//
//   hfsd_manager_check MANAGER [_timeout:=5]
//
// Exit: 0 the manager's load_nodelet service is there, 1 it did not appear within _timeout
// seconds (wall; one error naming it), 2 a missing, unknown option or argument (usage).
#include <cstdio>
#include <string>

#include <ros/ros.h>

namespace {

const char* const kUsage =
    "usage: hfsd_manager_check MANAGER [_timeout:=5]   (hfsd.launch starts it with manager:=NAME)\n"
    "Waits at most _timeout s (wall clock, default 5) for the nodelet manager MANAGER (its\n"
    "MANAGER/load_nodelet service) and says so when it is not there.\n"
    "Exit: 0 the manager is there, 1 it is not, 2 an unknown option or argument.\n";

}  // namespace

int main(int argc, char** argv) {
  std::string manager;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
  }
  ros::init(argc, argv, "hfsd_manager_check", ros::init_options::AnonymousName);
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind('-', 0) == 0 || !manager.empty()) {
      std::fprintf(stderr, "hfsd_manager_check: unknown %s '%s'\n%s", a[0] == '-' ? "option" : "argument", a.c_str(),
                   kUsage);
      return 2;
    }
    manager = a;
  }
  if (manager.empty()) {
    std::fprintf(stderr, "hfsd_manager_check: no MANAGER given\n%s", kUsage);
    return 2;
  }
  ros::NodeHandle nh, pnh("~");
  const double timeout = pnh.param("timeout", 5.0);
  const std::string service = nh.resolveName(manager) + "/load_nodelet";
  if (ros::service::waitForService(service, ros::Duration(timeout))) return 0;
  if (!ros::ok()) return 0;  // shut down while waiting: nothing to say
  ROS_ERROR(
      "no nodelet manager '%s': its service %s did not appear within %g s. Start the manager, or "
      "leave manager:=own for hfsd.launch to start one; the nodelet loader keeps waiting for it.",
      nh.resolveName(manager).c_str(), service.c_str(), timeout);
  return 1;
}
