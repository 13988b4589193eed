#include "ros/nodelet_outputs.hpp"

#include <boost/make_shared.hpp>

#include "ros/cloud_conversion.hpp"
#include "ros/grid_conversion.hpp"

namespace hfsd {

Outputs buildOutputs(const sensor_msgs::PointCloud2& in, const CloudView& view, const Result& result,
                     const Settings& s, const Eigen::Isometry3d& sensor_to_target,
                     const std::optional<Eigen::Isometry3d>& target_to_grid, const WantedOutputs& want,
                     OutputBuilders& b) {
  Outputs out;
  ros_conversion::OutputOptions o;
  o.organized = s.organized_output;
  if (s.output_in_sensor_frame) {
    o.frame_id = stripSlash(in.header.frame_id);
  } else {
    o.sensor_to_output = sensor_to_target;
    o.frame_id = s.target_frame;
  }
  if (want.ground) out.ground = boost::make_shared<sensor_msgs::PointCloud2>();
  if (want.obstacles) out.obstacles = boost::make_shared<sensor_msgs::PointCloud2>();
  ros_conversion::splitByLabel(in, view, result.point_labels, o, out.ground.get(), out.obstacles.get());

  // The images have the range image's layout; labels are per pixel of the sensor's image,
  // normals are unit vectors in target_frame (zero where none).
  if (want.labels) {
    out.labels = boost::make_shared<sensor_msgs::Image>();
    ros_conversion::toImageMsg(result.labels, in.header, *out.labels);
  }
  if (want.labels_color) {
    ros_conversion::labelsToColor(result.labels, b.color);
    out.labels_color = boost::make_shared<sensor_msgs::Image>();
    ros_conversion::toImageMsg(b.color, in.header, *out.labels_color);
  }
  if (want.normals && !result.normals.empty()) {
    std_msgs::Header h = in.header;
    h.frame_id = s.target_frame;
    out.normals = boost::make_shared<sensor_msgs::Image>();
    ros_conversion::toImageMsg(result.normals, h, *out.normals);
  }

  if ((want.grid || want.drop_edges) && target_to_grid) {
    const std::string& frame = s.grid_frame.empty() ? s.target_frame : s.grid_frame;
    const FreeSpaceGrid& grid = b.grid.build(result, (*target_to_grid * sensor_to_target).cast<float>(),
                                             target_to_grid->translation().head<2>().cast<float>());
    if (want.grid) {
      std_msgs::Header h = in.header;
      h.frame_id = frame;
      out.grid = boost::make_shared<nav_msgs::OccupancyGrid>();
      ros_conversion::toGridMsg(grid, h, *out.grid);
    }
    if (want.drop_edges) {
      std_msgs::Header h = in.header;
      h.frame_id = s.target_frame;
      out.drop_edges = boost::make_shared<sensor_msgs::PointCloud2>();
      ros_conversion::dropEdgeCloud(b.grid.dropEdges(), result, sensor_to_target.cast<float>(), h, *out.drop_edges);
    }
  }

  if (want.markers || want.clusters_cloud) {
    const ClusterResult& clusters = b.clusters.cluster(result, sensor_to_target.cast<float>());
    if (want.markers) {
      std_msgs::Header h = in.header;
      h.frame_id = s.target_frame;  // the boxes are in the detector's frame
      out.markers = boost::make_shared<visualization_msgs::MarkerArray>();
      ros_conversion::clusterMarkers(clusters, h, *out.markers);
    }
    if (want.clusters_cloud) {
      out.clusters_cloud = boost::make_shared<sensor_msgs::PointCloud2>();
      ros_conversion::clusterCloud(in, view, clusters.point_cluster, o, *out.clusters_cloud);
    }
  }
  return out;
}

}  // namespace hfsd
