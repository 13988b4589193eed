// The messages the detector nodelet publishes for one cloud, built from the detector's
// result: only those somebody listens to, each in a recycled message of its output's pool
// (message_pool.hpp) when nobody holds that one any more. hfsd_bench times the nodelet path
// through these very functions. OutputPublishers: the output topics, published zero-copy.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <boost/shared_ptr.hpp>
#include <nav_msgs/OccupancyGrid.h>
#include <opencv2/core.hpp>
#include <pcl_msgs/PointIndices.h>
#include <ros/publisher.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <visualization_msgs/MarkerArray.h>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros/message_pool.hpp"
#include "ros/nodelet_settings.hpp"

namespace hfsd {

/// Which outputs have a subscriber.
struct WantedOutputs {
  bool ground = false, obstacles = false, drivable = false, labels = false, labels_color = false, normals = false;
  bool grid = false, markers = false, clusters_cloud = false, labelled = false, drop_edges = false;
  bool ground_indices = false, obstacle_indices = false;
};

/// The messages of one cloud; null where nobody listens.
struct Outputs {
  boost::shared_ptr<sensor_msgs::PointCloud2> ground, obstacles, drivable, clusters_cloud, labelled, drop_edges;
  boost::shared_ptr<sensor_msgs::Image> labels, labels_color, normals;
  boost::shared_ptr<nav_msgs::OccupancyGrid> grid;
  boost::shared_ptr<visualization_msgs::MarkerArray> markers;
  boost::shared_ptr<pcl_msgs::PointIndices> ground_indices, obstacle_indices;
};

/// Every output, in the order they are advertised and published: f(index, topic, its message
/// in Outputs, whether it is wanted in WantedOutputs).
template <class F>
void forEachOutput(F&& f) {
  f(0, "ground", &Outputs::ground, &WantedOutputs::ground);
  f(1, "obstacles", &Outputs::obstacles, &WantedOutputs::obstacles);
  f(2, "drivable", &Outputs::drivable, &WantedOutputs::drivable);
  f(3, "labels", &Outputs::labels, &WantedOutputs::labels);
  f(4, "labels_color", &Outputs::labels_color, &WantedOutputs::labels_color);
  f(5, "normals", &Outputs::normals, &WantedOutputs::normals);
  f(6, "free_space_grid", &Outputs::grid, &WantedOutputs::grid);
  f(7, "obstacle_clusters", &Outputs::markers, &WantedOutputs::markers);
  f(8, "obstacle_clusters_cloud", &Outputs::clusters_cloud, &WantedOutputs::clusters_cloud);
  f(9, "labelled", &Outputs::labelled, &WantedOutputs::labelled);
  f(10, "drop_edges", &Outputs::drop_edges, &WantedOutputs::drop_edges);
  f(11, "ground_indices", &Outputs::ground_indices, &WantedOutputs::ground_indices);
  f(12, "obstacle_indices", &Outputs::obstacle_indices, &WantedOutputs::obstacle_indices);
}

/// The detector's output topics: one publisher each (output_publishers.cpp). The messages are published as shared
/// pointers, so an in-process subscriber receives the very object (zero-copy). For tests in
/// the same process it can keep the newest message of each output (PublishedMessages).
class OutputPublishers {
 public:
  static constexpr std::size_t kCount = 13;
  template <class T>
  struct Type {
    using type = T;
  };

  /// Advertises every output: `advertise(Type<Message>{}, topic)` returns its publisher (the
  /// nodelet's NodeletLazy::advertise, so that a subscriber makes the nodelet subscribe).
  template <class Advertise>
  void advertise(Advertise&& advertise) {
    forEachOutput([&](std::size_t k, const char* topic, auto message, bool WantedOutputs::*) {
      using Message = typename std::decay_t<decltype(std::declval<Outputs&>().*message)>::element_type;
      publishers_[k] = advertise(Type<Message>{}, topic);
    });
  }
  /// The outputs that have a subscriber now.
  WantedOutputs wanted() const;
  /// Publishes every message of `o` (null ones are not built: nobody listens).
  void publish(const Outputs& o);

  /// Starts (or stops and forgets) keeping the messages handed to publish().
  void keepPublished(bool keep);
  /// Output topic -> the message last handed to publish() on it while kept.
  std::map<std::string, boost::shared_ptr<const void>> lastPublished() const;

 private:
  std::array<ros::Publisher, kCount> publishers_;
  std::atomic<bool> keep_{false};
  mutable std::mutex kept_mutex_;
  std::map<std::string, boost::shared_ptr<const void>> kept_;
};

/// One pool per recycled output (the marker array, nested vectors of strings, is made anew).
struct OutputPools {
  MessagePool<sensor_msgs::PointCloud2> ground, obstacles, drivable, clusters_cloud, labelled, drop_edges;
  MessagePool<sensor_msgs::Image> labels, labels_color, normals;
  MessagePool<nav_msgs::OccupancyGrid> grid;
  MessagePool<pcl_msgs::PointIndices> ground_indices, obstacle_indices;
};

/// Reused state of the output building (the grid and cluster builders, a colour image, scratch
/// buffers and the output messages' pools): after the first clouds of a size, building the
/// outputs allocates nothing while nobody holds the previous messages (the markers excepted).
struct OutputBuilders {
  OccupancyGridBuilder grid;
  ObstacleClusterer clusters;
  cv::Mat color;
  std::vector<float> local_ground;        ///< buildLabelled's per-pixel ground height
  ros_conversion::OutputOptions options;  ///< ground/obstacles/clusters_cloud frame (its string reused)
  OutputPools pools;
};

/// `ground_indices` / `obstacle_indices`: header = the input's, indices (ascending) of the
/// input points whose label `member` accepts (isGround: kGround and kTerrain, as `ground`;
/// row-major r * width + c for an organized cloud).
/// Throws hfsd::InvalidInput when point_labels does not match the cloud.
void buildIndices(const sensor_msgs::PointCloud2& in, const std::vector<std::uint8_t>& point_labels,
                  bool (*member)(std::uint8_t), pcl_msgs::PointIndices& out);

/// The label tests of buildIndices.
inline bool isObstacle(std::uint8_t label) { return label == kObstacle; }

/// `labelled`: `in` (header, layout, every byte) with two fields appended, `label` (uint8: 0
/// invalid, 1 ground paved, 2 obstacle, 3 ground terrain: Result::point_labels) and `height` (float32, m: the point's
/// target-frame z above the local ground, i.e. above the last ground pixel at or below its
/// pixel in its image column, walking up from the vehicle, or above Result::ground_height
/// where the column has none yet, as the grid and the clusters measure obstacles; NaN for
/// invalid points). An input field already named label or height is left out of the field
/// list (its bytes stay, as padding) so that the names mean these values.
/// `local_ground` is scratch space (resized to the image's pixels).
void buildLabelled(const sensor_msgs::PointCloud2& in, const CloudView& view, const Result& result,
                   const Eigen::Isometry3d& sensor_to_target, sensor_msgs::PointCloud2& out,
                   std::vector<float>& local_ground);

/// Builds the wanted outputs of `in` (viewed as `view`) from `result`. The grid and its drop
/// edges (in target_frame) need `target_to_grid` (neither without it); ground/obstacles are in target_frame unless the
/// settings say sensor. The messages come from `builders.pools`; an output not wanted lets its
/// pool go. Throws hfsd::InvalidInput when the result does not match the cloud.
Outputs buildOutputs(const sensor_msgs::PointCloud2& in, const CloudView& view, const Result& result, const Settings& s,
                     const Eigen::Isometry3d& sensor_to_target, const std::optional<Eigen::Isometry3d>& target_to_grid,
                     const WantedOutputs& want, OutputBuilders& builders);

}  // namespace hfsd
