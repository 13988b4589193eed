// hfsd_demo_monitor: subscribes `ground` and `obstacles`, prints one line per cloud and
// writes a bird's-eye PNG (ground green, obstacles red, 5 m grid, vehicle at the centre)
// of the latest cloud; exits after ~clouds clouds (0 = never) or ~timeout s without one.
// With ~grid it also subscribes `free_space_grid` and `obstacle_clusters` and writes
// <prefix>_grid.png: the occupancy grid (free light grey, occupied red, unknown dark) with the
// cluster boxes (yellow outlines) of the same cloud.
//
// Private parameters: clouds (5), out_dir (demo_out), prefix (cloud), half_size (m, 30),
// resolution (m per pixel, 0.05), timeout (s, 60), max_z (m; higher points are not drawn, 3),
// numbered (false: one <prefix>.png overwritten; true: <prefix>_01.png, _02.png, ...),
// grid (true), end_launch (false).
//
// When done it prints a summary line ("monitor <prefix>: done, ..."). With ~end_launch, run by
// roslaunch, it then ends the whole launch as Ctrl-C would (SIGINT to the roslaunch that
// started it), done or failed: demo.launch ends by itself, without a "REQUIRED process has
// died" banner after a normal end.
//
// Exit: 0 the clouds were seen, 1 a failure (one line on stderr naming it: e.g. no cloud
// within the timeout), 2 an unknown argument (usage).
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <visualization_msgs/MarkerArray.h>

#include "ros/cloud_conversion.hpp"
#include "node_main.hpp"

namespace {

class Monitor {
 public:
  Monitor(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
    pnh.param("clouds", clouds_, 5);
    pnh.param<std::string>("out_dir", out_dir_, "demo_out");
    pnh.param<std::string>("prefix", prefix_, "cloud");
    pnh.param("half_size", half_size_, 30.0);
    pnh.param("resolution", resolution_, 0.05);
    pnh.param("timeout", timeout_, 60.0);
    pnh.param("max_z", max_z_, 3.0);
    pnh.param("numbered", numbered_, false);
    pnh.param("end_launch", end_launch_, false);
    bool grid = true;
    pnh.param("grid", grid, true);
    std::filesystem::create_directories(out_dir_);
    ground_sub_ = nh.subscribe("ground", 2, &Monitor::groundCb, this);
    obstacles_sub_ = nh.subscribe("obstacles", 2, &Monitor::obstaclesCb, this);
    if (grid) {
      grid_sub_ = nh.subscribe("free_space_grid", 2, &Monitor::gridCb, this);
      markers_sub_ = nh.subscribe("obstacle_clusters", 2, &Monitor::markersCb, this);
    }
    last_ = ros::WallTime::now();
  }

  /// -1 while running, else the exit code: 0 done, 1 a failure (failure() names it).
  int status() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!failure_.empty()) return 1;
    if (clouds_ > 0 && seen_ >= clouds_) return 0;
    if ((ros::WallTime::now() - last_).toSec() > timeout_) {
      if (seen_ > 0) return 0;
      char text[96];
      std::snprintf(text, sizeof text, "no ground/obstacles cloud within the timeout (%g s)", timeout_);
      failure_ = text;
      return 1;
    }
    return -1;
  }
  std::string failure() {
    std::lock_guard<std::mutex> lock(mutex_);
    return failure_;
  }
  bool endLaunch() const { return end_launch_; }

  /// The closing line: clouds seen, their mean ground share, where the images are.
  void printSummary() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::printf("monitor %s: done, %d clouds, ground %.1f %% of their points on average, images in %s\n",
                prefix_.c_str(), seen_, seen_ ? ground_share_sum_ / seen_ : 0.0, out_dir_.c_str());
    std::fflush(stdout);
  }

 private:
  void gridCb(const nav_msgs::OccupancyGridConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    grids_[m->header.stamp] = m;
    renderGrids();
  }
  void markersCb(const visualization_msgs::MarkerArrayConstPtr& m) {
    if (m->markers.empty()) return;
    std::lock_guard<std::mutex> lock(mutex_);
    markers_[m->markers.front().header.stamp] = m;
    renderGrids();
  }

  // Writes <prefix>_grid.png for the newest grid whose boxes have arrived (the two topics come
  // in either order); older entries are dropped.
  void renderGrids() {
    for (auto g = grids_.rbegin(); g != grids_.rend(); ++g) {
      auto m = markers_.find(g->first);
      if (m == markers_.end()) continue;
      try {
        renderGrid(*g->second, *m->second);
      } catch (const std::exception& e) {
        failure_ = e.what();  // e.g. cannot write the PNG: the run fails, naming it
      }
      const ros::Time stamp = g->first;
      grids_.erase(grids_.begin(), grids_.upper_bound(stamp));
      markers_.erase(markers_.begin(), markers_.upper_bound(stamp));
      return;
    }
    while (grids_.size() > 5) grids_.erase(grids_.begin());
    while (markers_.size() > 5) markers_.erase(markers_.begin());
  }

  void renderGrid(const nav_msgs::OccupancyGrid& grid, const visualization_msgs::MarkerArray& markers) {
    constexpr int kPx = 3;  // pixels per cell
    const int w = static_cast<int>(grid.info.width), h = static_cast<int>(grid.info.height);
    const double res = grid.info.resolution, ox = grid.info.origin.position.x, oy = grid.info.origin.position.y;
    // x forward = up, y left = left: cell (ix, iy) -> row (h - 1 - ix), column (w - 1 - iy)
    cv::Mat img(w * kPx, h * kPx, CV_8UC3);
    std::size_t n[3] = {0, 0, 0};
    for (int iy = 0; iy < h; ++iy) {
      for (int ix = 0; ix < w; ++ix) {
        const std::int8_t v = grid.data[static_cast<std::size_t>(iy) * static_cast<std::size_t>(w) + ix];
        const int k = v < 0 ? 0 : v >= 50 ? 2 : 1;
        ++n[k];
        const cv::Scalar colour = k == 0   ? cv::Scalar(45, 45, 45)
                                  : k == 1 ? cv::Scalar(200, 200, 200)
                                           : cv::Scalar(0, 0, 220);
        cv::rectangle(img, cv::Rect((h - 1 - iy) * kPx, (w - 1 - ix) * kPx, kPx, kPx), colour, cv::FILLED);
      }
    }
    const auto pixel = [&](double x, double y) {
      return cv::Point(static_cast<int>((static_cast<double>(h) - (y - oy) / res) * kPx),
                       static_cast<int>((static_cast<double>(w) - (x - ox) / res) * kPx));
    };
    std::size_t boxes = 0;
    for (const auto& mk : markers.markers) {
      if (mk.type != visualization_msgs::Marker::CUBE || mk.header.frame_id != grid.header.frame_id) continue;
      const double x = mk.pose.position.x, y = mk.pose.position.y, sx = mk.scale.x / 2, sy = mk.scale.y / 2;
      if (mk.scale.x > 5.0 || mk.scale.y > 5.0) continue;  // walls and racks: the grid shows them
      cv::rectangle(img, pixel(x + sx, y + sy), pixel(x - sx, y - sy), cv::Scalar(0, 230, 255), 2);
      ++boxes;
    }
    const cv::Point vehicle = pixel(ox + w * res / 2, oy + h * res / 2);
    cv::circle(img, vehicle, 6, cv::Scalar(255, 128, 0), 2);
    cv::line(img, vehicle, vehicle - cv::Point(0, 18), cv::Scalar(255, 128, 0), 2);
    char text[240];
    std::snprintf(text, sizeof text,
                  "%s  free_space_grid %dx%d at %.2f m in %s: free %zu, occupied %zu, unknown %zu; %zu boxes",
                  prefix_.c_str(), w, h, res, grid.header.frame_id.c_str(), n[1], n[2], n[0], boxes);
    cv::putText(img, text, {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    const std::string file = out_dir_ + "/" + prefix_ + "_grid.png";
    if (!cv::imwrite(file, img)) throw std::runtime_error("cannot write " + file);
    if (!grid_written_) {
      std::printf(
          "monitor %s: free_space_grid %dx%d, %zu free, %zu occupied, %zu unknown cells, %zu cluster boxes -> %s\n",
          prefix_.c_str(), w, h, n[1], n[2], n[0], boxes, file.c_str());
      std::fflush(stdout);
      grid_written_ = true;
    }
  }

  void groundCb(const sensor_msgs::PointCloud2ConstPtr& m) { add(m, true); }
  void obstaclesCb(const sensor_msgs::PointCloud2ConstPtr& m) { add(m, false); }

  void add(const sensor_msgs::PointCloud2ConstPtr& m, bool ground) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& pair = pending_[m->header.stamp];
    (ground ? pair.first : pair.second) = m;
    if (!pair.first || !pair.second) return;
    try {
      render(*pair.first, *pair.second);
    } catch (const std::exception& e) {
      failure_ = e.what();  // e.g. cannot write the PNG: the run fails, naming it
    }
    // Drop this pair and anything older (a partner that never came).
    pending_.erase(pending_.begin(), std::next(pending_.find(m->header.stamp)));
    last_ = ros::WallTime::now();
  }

  void render(const sensor_msgs::PointCloud2& ground, const sensor_msgs::PointCloud2& obstacles) {
    const int size = static_cast<int>(2.0 * half_size_ / resolution_);
    cv::Mat img(size, size, CV_8UC3, cv::Scalar(30, 30, 30));
    for (int m = -static_cast<int>(half_size_); m <= static_cast<int>(half_size_); m += 5) {
      const int p = static_cast<int>((half_size_ - m) / resolution_);
      const cv::Scalar grid = m == 0 ? cv::Scalar(110, 110, 110) : cv::Scalar(60, 60, 60);
      cv::line(img, {p, 0}, {p, size - 1}, grid, 1);
      cv::line(img, {0, p}, {size - 1, p}, grid, 1);
    }
    const auto draw = [&](const sensor_msgs::PointCloud2& cloud, const cv::Vec3b& bgr) {
      const hfsd::CloudView v = hfsd::ros_conversion::viewOf(cloud);
      std::size_t n = 0;
      for (std::uint32_t r = 0; r < v.height; ++r) {
        for (std::uint32_t c = 0; c < v.width; ++c) {
          const std::uint8_t* pt = v.point(r, c);
          const float x = hfsd::readField(pt, v.x), y = hfsd::readField(pt, v.y), z = hfsd::readField(pt, v.z);
          if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
          ++n;
          if (z > max_z_) continue;  // ceilings and roofs would hide the floor
          // x forward = up, y left = left (REP-103 seen from above).
          const int row = static_cast<int>((half_size_ - x) / resolution_);
          const int col = static_cast<int>((half_size_ - y) / resolution_);
          if (row >= 0 && row < size && col >= 0 && col < size) img.at<cv::Vec3b>(row, col) = bgr;
        }
      }
      return n;
    };
    // Obstacles first: free space drawn over them stays visible under overhangs.
    const std::size_t n_obstacles = draw(obstacles, cv::Vec3b(0, 0, 230));
    const std::size_t n_ground = draw(ground, cv::Vec3b(0, 200, 0));
    const cv::Point centre(size / 2, size / 2);
    cv::circle(img, centre, 6, cv::Scalar(255, 255, 255), 2);
    cv::line(img, centre, centre - cv::Point(0, 18), cv::Scalar(255, 255, 255), 2);
    char text[200];
    std::snprintf(text, sizeof text,
                  "%s  ground %zu (green)  obstacles %zu (red)  frame %s  grid 5 m  z > %.1f m not drawn",
                  prefix_.c_str(), n_ground, n_obstacles, ground.header.frame_id.c_str(), max_z_);
    cv::putText(img, text, {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);

    char number[16] = "";
    if (numbered_) std::snprintf(number, sizeof number, "_%02d", seen_ + 1);
    const std::string file = out_dir_ + "/" + prefix_ + number + ".png";
    if (!cv::imwrite(file, img)) throw std::runtime_error("cannot write " + file);
    ++seen_;
    const std::size_t total = n_ground + n_obstacles;
    const double share = total ? 100.0 * static_cast<double>(n_ground) / static_cast<double>(total) : 0.0;
    ground_share_sum_ += share;
    std::printf("monitor %s #%d: ground %zu (%.1f %%), obstacles %zu, frame %s -> %s\n", prefix_.c_str(), seen_,
                n_ground, share, n_obstacles, ground.header.frame_id.c_str(), file.c_str());
    std::fflush(stdout);
  }

  int clouds_ = 5;
  std::string out_dir_, prefix_;
  double half_size_ = 30.0, resolution_ = 0.05, timeout_ = 60.0, max_z_ = 3.0;
  ros::Subscriber ground_sub_, obstacles_sub_, grid_sub_, markers_sub_;
  std::map<ros::Time, nav_msgs::OccupancyGridConstPtr> grids_;
  std::map<ros::Time, visualization_msgs::MarkerArrayConstPtr> markers_;
  bool grid_written_ = false;
  std::mutex mutex_;
  std::map<ros::Time, std::pair<sensor_msgs::PointCloud2ConstPtr, sensor_msgs::PointCloud2ConstPtr>> pending_;
  bool numbered_ = false;
  int seen_ = 0;
  double ground_share_sum_ = 0.0;  // % per cloud, summed
  bool end_launch_ = false;
  ros::WallTime last_;
  std::string failure_;  // guarded by mutex_
};

const char* const kUsage =
    "usage: hfsd_demo_monitor [_name:=value ...]   (rosrun hfsd hfsd_demo_monitor, or a launch file node)\n"
    "Subscribes ground and obstacles (and free_space_grid, obstacle_clusters with _grid:=true), prints\n"
    "one line per cloud and writes bird's-eye PNGs.\n"
    "Private parameters:\n"
    "  _clouds:=5        exit 0 after this many clouds (0 = never)\n"
    "  _timeout:=60      s without a cloud: exit 1\n"
    "  _out_dir:=demo_out _prefix:=cloud _numbered:=false _grid:=true\n"
    "  _end_launch:=false  when done (or failed), end the roslaunch that started it (SIGINT)\n"
    "  _half_size:=30 (m) _resolution:=0.05 (m per pixel) _max_z:=3 (m)\n"
    "Exit: 0 done, 1 a failure (named on stderr), 2 an unknown argument.\n";

/// A failure: one line on stderr; returns 1.
int fail(const std::string& what) { return hfsd::ros_node::fail("hfsd_demo_monitor", what); }

/// Ends the launch this monitor runs in, as Ctrl-C in its terminal would: SIGINT to the
/// parent process when that is roslaunch (a launch-prefix or a shell in between: a warning).
void endLaunch() {
  const pid_t parent = ::getppid();
  std::ifstream in("/proc/" + std::to_string(parent) + "/cmdline");
  std::string cmdline((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (cmdline.find("roslaunch") == std::string::npos) {
    std::fprintf(stderr,
                 "hfsd_demo_monitor: warning: end_launch: the parent process (%d) is not roslaunch; "
                 "the launch goes on\n",
                 static_cast<int>(parent));
    return;
  }
  ::kill(parent, SIGINT);
}

int run() {
  ros::NodeHandle nh, pnh("~");
  Monitor monitor(nh, pnh);
  ros::AsyncSpinner spinner(1);
  spinner.start();
  int code = -1;
  while (ros::ok() && (code = monitor.status()) < 0) ros::WallDuration(0.05).sleep();
  if (code < 0) return 0;  // shut down from outside (Ctrl-C, rosnode kill)
  if (code == 1) {
    fail(monitor.failure());
  } else {
    monitor.printSummary();
  }
  if (monitor.endLaunch()) endLaunch();
  return code;
}

}  // namespace

int main(int argc, char** argv) { return hfsd::ros_node::nodeMain("hfsd_demo_monitor", argc, argv, kUsage, run); }
