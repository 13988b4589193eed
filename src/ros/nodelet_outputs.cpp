#include "ros/nodelet_outputs.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <boost/make_shared.hpp>
#include <sensor_msgs/point_cloud2_iterator.h>

#include "ros/cloud_conversion.hpp"
#include "ros/grid_conversion.hpp"

namespace hfsd {

void buildLabelled(const sensor_msgs::PointCloud2& in, const CloudView& view, const Result& result,
                   const Eigen::Isometry3d& sensor_to_target, sensor_msgs::PointCloud2& out) {
  const std::size_t n = view.size();
  const RangeImage& img = result.image;
  const int rows = img.rows(), cols = img.cols();
  const std::size_t pixels = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  if (result.point_labels.size() != n || img.point_pixel.size() != n || result.labels.rows != rows ||
      result.labels.cols != cols || result.z_target.rows != rows || result.z_target.cols != cols) {
    throw InvalidInput("detector result does not match the cloud (" + std::to_string(n) + " points)");
  }

  // The local ground under each pixel: per column from the bottom row (nearest the vehicle)
  // up, the target-frame z of the last ground pixel, Result::ground_height before the first.
  std::vector<float> local_ground(pixels);
  for (int c = 0; c < cols; ++c) {
    float g = result.ground_height;
    for (int r = rows - 1; r >= 0; --r) {
      if (result.labels.at<std::uint8_t>(r, c) == kGround) g = result.z_target.at<float>(r, c);
      local_ground[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c)] = g;
    }
  }

  // Layout: the input's bytes, then label (uint8) and height (float32, 4-byte aligned).
  out.header = in.header;
  out.height = in.height;
  out.width = in.width;
  out.is_bigendian = in.is_bigendian;
  out.is_dense = in.is_dense;
  out.fields.clear();
  for (const auto& f : in.fields) {
    if (f.name != "label" && f.name != "height") out.fields.push_back(f);
  }
  const std::uint32_t label_offset = in.point_step;
  const std::uint32_t height_offset = (in.point_step + 1U + 3U) & ~3U;
  sensor_msgs::PointField f;
  f.name = "label";
  f.offset = label_offset;
  f.datatype = sensor_msgs::PointField::UINT8;
  f.count = 1;
  out.fields.push_back(f);
  f.name = "height";
  f.offset = height_offset;
  f.datatype = sensor_msgs::PointField::FLOAT32;
  out.fields.push_back(f);
  out.point_step = height_offset + 4U;
  out.row_step = out.point_step * out.width;
  out.data.assign(static_cast<std::size_t>(out.row_step) * out.height, 0);

  std::uint8_t* dst = out.data.data();
  for (std::uint32_t r = 0; r < view.height; ++r) {
    for (std::uint32_t c = 0; c < view.width; ++c, dst += out.point_step) std::memcpy(dst, view.point(r, c), view.point_step);
  }

  const Eigen::Vector3d zrow = sensor_to_target.linear().row(2).transpose();
  const double tz = sensor_to_target.translation().z();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  sensor_msgs::PointCloud2Iterator<std::uint8_t> label(out, "label");
  sensor_msgs::PointCloud2Iterator<float> height(out, "height");
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < view.height; ++r) {
    for (std::uint32_t c = 0; c < view.width; ++c, ++i, ++label, ++height) {
      *label = result.point_labels[i];
      const std::int32_t px = img.point_pixel[i];
      if (result.point_labels[i] == kInvalid || px < 0) {
        *height = nan;
        continue;
      }
      const std::uint8_t* p = view.point(r, c);
      const double z = zrow.dot(Eigen::Vector3d(readFieldDouble(p, view.x), readFieldDouble(p, view.y),
                                                readFieldDouble(p, view.z))) + tz;
      *height = static_cast<float>(z - local_ground[static_cast<std::size_t>(px)]);
    }
  }
}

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

  if (want.labelled) {
    out.labelled = boost::make_shared<sensor_msgs::PointCloud2>();
    buildLabelled(in, view, result, sensor_to_target, *out.labelled);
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
