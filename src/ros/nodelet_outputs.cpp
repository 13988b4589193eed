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

void buildIndices(const sensor_msgs::PointCloud2& in, const std::vector<std::uint8_t>& point_labels,
                  bool (*member)(std::uint8_t), pcl_msgs::PointIndices& out) {
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  if (point_labels.size() != n) {
    throw InvalidInput("point_labels has " + std::to_string(point_labels.size()) + " labels for a cloud of " +
                       std::to_string(n) + " points");
  }
  out.header = in.header;
  std::size_t members = 0;
  for (const std::uint8_t l : point_labels) members += member(l) ? 1 : 0;
  out.indices.resize(members);  // n <= INT32_MAX (checkCloud): every index fits
  std::int32_t* dst = out.indices.data();
  for (std::size_t i = 0; i < n; ++i) {
    if (member(point_labels[i])) *dst++ = static_cast<std::int32_t>(i);
  }
}

void buildLabelled(const sensor_msgs::PointCloud2& in, const CloudView& view, const Result& result,
                   const Eigen::Isometry3d& sensor_to_target, sensor_msgs::PointCloud2& out,
                   std::vector<float>& local_ground) {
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
  local_ground.resize(pixels);
  for (int c = 0; c < cols; ++c) {
    float g = result.ground_height;
    for (int r = rows - 1; r >= 0; --r) {
      if (isGround(result.labels.at<std::uint8_t>(r, c))) g = result.z_target.at<float>(r, c);
      local_ground[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c)] = g;
    }
  }

  // Layout: the input's bytes, then label (uint8) and height (float32, 4-byte aligned).
  out.header = in.header;
  out.height = in.height;
  out.width = in.width;
  out.is_bigendian = in.is_bigendian;
  out.is_dense = in.is_dense;
  // Field by field into the existing elements: a recycled message keeps its strings' memory.
  std::size_t kept = 0;
  for (const auto& f : in.fields) kept += f.name != "label" && f.name != "height";
  out.fields.resize(kept + 2);
  std::size_t k = 0;
  for (const auto& f : in.fields) {
    if (f.name != "label" && f.name != "height") out.fields[k++] = f;
  }
  const std::uint32_t label_offset = in.point_step;
  const std::uint32_t height_offset = (in.point_step + 1U + 3U) & ~3U;
  sensor_msgs::PointField& label_field = out.fields[k++];
  label_field.name = "label";
  label_field.offset = label_offset;
  label_field.datatype = sensor_msgs::PointField::UINT8;
  label_field.count = 1;
  sensor_msgs::PointField& height_field = out.fields[k];
  height_field.name = "height";
  height_field.offset = height_offset;
  height_field.datatype = sensor_msgs::PointField::FLOAT32;
  height_field.count = 1;
  out.point_step = height_offset + 4U;
  out.row_step = out.point_step * out.width;
  out.data.assign(static_cast<std::size_t>(out.row_step) * out.height, 0);

  std::uint8_t* dst = out.data.data();
  for (std::uint32_t r = 0; r < view.height; ++r) {
    for (std::uint32_t c = 0; c < view.width; ++c, dst += out.point_step)
      std::memcpy(dst, view.point(r, c), view.point_step);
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
                                                readFieldDouble(p, view.z))) +
                       tz;
      *height = static_cast<float>(z - local_ground[static_cast<std::size_t>(px)]);
    }
  }
}

Outputs buildOutputs(const sensor_msgs::PointCloud2& in, const CloudView& view, const Result& result, const Settings& s,
                     const Eigen::Isometry3d& sensor_to_target, const std::optional<Eigen::Isometry3d>& target_to_grid,
                     const WantedOutputs& want, OutputBuilders& b) {
  Outputs out;
  OutputPools& pools = b.pools;
  // A message from the output's pool while wanted; the pool lets go of its messages otherwise.
  const auto take = [](auto& pool, bool wanted) {
    if (!wanted) pool.clear();
    return wanted ? pool.acquire() : nullptr;
  };
  // Headers and frame names are assigned into the messages' own strings (no temporaries):
  // recycled messages keep their capacity.
  ros_conversion::OutputOptions& o = b.options;
  o.organized = s.organized_output;
  if (s.output_in_sensor_frame) {
    const std::string& f = in.header.frame_id;
    const std::size_t skip = !f.empty() && f[0] == '/' ? 1 : 0;  // as stripSlash
    o.frame_id.assign(f, skip, std::string::npos);
    o.sensor_to_output = Eigen::Isometry3d::Identity();
  } else {
    o.sensor_to_output = sensor_to_target;
    o.frame_id = s.target_frame;
  }
  out.ground = take(pools.ground, want.ground);
  out.obstacles = take(pools.obstacles, want.obstacles);
  out.drivable = take(pools.drivable, want.drivable);
  ros_conversion::splitByLabel(in, view, result.point_labels, o, out.ground.get(), out.obstacles.get(),
                               out.drivable.get());

  out.ground_indices = take(pools.ground_indices, want.ground_indices);
  if (out.ground_indices) buildIndices(in, result.point_labels, isGround, *out.ground_indices);
  out.obstacle_indices = take(pools.obstacle_indices, want.obstacle_indices);
  if (out.obstacle_indices) buildIndices(in, result.point_labels, isObstacle, *out.obstacle_indices);

  // The images have the range image's layout; labels are per pixel of the sensor's image,
  // normals are unit vectors in target_frame (zero where none).
  out.labels = take(pools.labels, want.labels);
  if (out.labels) ros_conversion::toImageMsg(result.labels, in.header, *out.labels);
  out.labels_color = take(pools.labels_color, want.labels_color);
  if (out.labels_color) {
    ros_conversion::labelsToColor(result.labels, b.color);
    ros_conversion::toImageMsg(b.color, in.header, *out.labels_color);
  }
  out.normals = take(pools.normals, want.normals && !result.normals.empty());
  if (out.normals) {
    ros_conversion::toImageMsg(result.normals, in.header, *out.normals);
    out.normals->header.frame_id = s.target_frame;
  }

  const bool grid_wanted = want.grid && target_to_grid, edges_wanted = want.drop_edges && target_to_grid;
  out.grid = take(pools.grid, grid_wanted);
  out.drop_edges = take(pools.drop_edges, edges_wanted);
  if (grid_wanted || edges_wanted) {
    const FreeSpaceGrid& grid = b.grid.build(result, (*target_to_grid * sensor_to_target).cast<float>(),
                                             target_to_grid->translation().head<2>().cast<float>());
    if (out.grid) {
      ros_conversion::toGridMsg(grid, in.header, *out.grid);
      out.grid->header.frame_id = s.grid_frame.empty() ? s.target_frame : s.grid_frame;
    }
    if (out.drop_edges) {
      ros_conversion::dropEdgeCloud(b.grid.dropEdges(), result, sensor_to_target.cast<float>(), in.header,
                                    *out.drop_edges);
      out.drop_edges->header.frame_id = s.target_frame;
    }
  }

  out.labelled = take(pools.labelled, want.labelled);
  if (out.labelled) buildLabelled(in, view, result, sensor_to_target, *out.labelled, b.local_ground);

  out.clusters_cloud = take(pools.clusters_cloud, want.clusters_cloud);
  if (want.markers || want.clusters_cloud) {
    const ClusterResult& clusters = b.clusters.cluster(result, sensor_to_target.cast<float>());
    if (want.markers) {
      std_msgs::Header h = in.header;
      h.frame_id = s.target_frame;  // the boxes are in the detector's frame
      out.markers = boost::make_shared<visualization_msgs::MarkerArray>();
      ros_conversion::clusterMarkers(clusters, h, *out.markers);
    }
    if (out.clusters_cloud) ros_conversion::clusterCloud(in, view, clusters.point_cluster, o, *out.clusters_cloud);
  }
  return out;
}

}  // namespace hfsd
