#include "ros/grid_conversion.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

namespace hfsd {
namespace ros_conversion {

void toGridMsg(const FreeSpaceGrid& grid, const std_msgs::Header& header, nav_msgs::OccupancyGrid& out) {
  out.header = header;
  out.info.map_load_time = header.stamp;
  out.info.resolution = grid.resolution;
  out.info.width = static_cast<std::uint32_t>(grid.width);
  out.info.height = static_cast<std::uint32_t>(grid.height);
  out.info.origin.position.x = grid.origin.x();
  out.info.origin.position.y = grid.origin.y();
  out.info.origin.position.z = 0.0;
  out.info.origin.orientation.x = out.info.origin.orientation.y = out.info.origin.orientation.z = 0.0;
  out.info.origin.orientation.w = 1.0;
  out.data.resize(grid.data.size());
  if (!grid.data.empty()) std::memcpy(out.data.data(), grid.data.data(), grid.data.size());
}

FreeSpaceGrid fromGridMsg(const nav_msgs::OccupancyGrid& msg, Eigen::Isometry3f& cells_to_frame) {
  if (!(msg.info.resolution > 0.0F)) {
    throw InvalidInput("grid resolution " + std::to_string(msg.info.resolution) + " must be > 0");
  }
  const std::size_t cells = static_cast<std::size_t>(msg.info.width) * msg.info.height;
  if (msg.data.size() != cells) {
    throw InvalidInput("grid data holds " + std::to_string(msg.data.size()) +
                       " cells, width x height = " + std::to_string(cells));
  }
  FreeSpaceGrid g;
  g.width = static_cast<int>(msg.info.width);
  g.height = static_cast<int>(msg.info.height);
  g.resolution = msg.info.resolution;
  g.origin = Eigen::Vector2f::Zero();
  g.data.resize(cells);
  if (cells) std::memcpy(g.data.data(), msg.data.data(), cells);
  const auto& o = msg.info.origin;
  Eigen::Quaternionf q(static_cast<float>(o.orientation.w), static_cast<float>(o.orientation.x),
                       static_cast<float>(o.orientation.y), static_cast<float>(o.orientation.z));
  if (!(q.norm() > 1e-6F)) q = Eigen::Quaternionf::Identity();  // an all-zero quaternion: unset
  cells_to_frame = Eigen::Isometry3f::Identity();
  cells_to_frame.translate(Eigen::Vector3f(static_cast<float>(o.position.x), static_cast<float>(o.position.y),
                                           static_cast<float>(o.position.z)));
  cells_to_frame.rotate(q.normalized());
  return g;
}

namespace {

// A colour per id, well spread (golden-ratio hues), fully saturated.
std_msgs::ColorRGBA colourOf(std::uint32_t id) {
  const float h = std::fmod(static_cast<float>(id) * 0.6180339887F, 1.0F) * 6.0F;
  const float x = 1.0F - std::abs(std::fmod(h, 2.0F) - 1.0F);
  float r = 0.0F, g = 0.0F, b = 0.0F;
  switch (static_cast<int>(h)) {
    case 0:
      r = 1.0F;
      g = x;
      break;
    case 1:
      r = x;
      g = 1.0F;
      break;
    case 2:
      g = 1.0F;
      b = x;
      break;
    case 3:
      g = x;
      b = 1.0F;
      break;
    case 4:
      r = x;
      b = 1.0F;
      break;
    default:
      r = 1.0F;
      b = x;
      break;
  }
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = 0.5F;
  return c;
}

}  // namespace

void clusterMarkers(const ClusterResult& clusters, const std_msgs::Header& header,
                    visualization_msgs::MarkerArray& out) {
  out.markers.clear();
  out.markers.reserve(1 + 2 * clusters.clusters.size());
  visualization_msgs::Marker clear;
  clear.header = header;
  clear.action = visualization_msgs::Marker::DELETEALL;
  out.markers.push_back(clear);
  for (const ObstacleCluster& c : clusters.clusters) {
    visualization_msgs::Marker box;
    box.header = header;
    box.ns = "obstacle_clusters";
    box.id = static_cast<std::int32_t>(c.id);
    box.type = visualization_msgs::Marker::CUBE;
    box.action = visualization_msgs::Marker::ADD;
    const Eigen::Vector3f centre = 0.5F * (c.min + c.max);
    const Eigen::Vector3f size = (c.max - c.min).cwiseMax(Eigen::Vector3f::Constant(0.02F));  // rviz hides 0
    box.pose.position.x = centre.x();
    box.pose.position.y = centre.y();
    box.pose.position.z = centre.z();
    box.pose.orientation.w = 1.0;
    box.scale.x = size.x();
    box.scale.y = size.y();
    box.scale.z = size.z();
    box.color = colourOf(c.id);
    out.markers.push_back(box);

    visualization_msgs::Marker text = box;
    text.ns = "obstacle_cluster_ids";
    text.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
    text.pose.position.z = c.max.z() + 0.3;
    text.scale.x = text.scale.y = 0.0;
    text.scale.z = 0.35;
    text.color.r = text.color.g = text.color.b = text.color.a = 1.0F;
    text.text = std::to_string(c.id) + ": " + std::to_string(c.points) + " pts";
    out.markers.push_back(text);
  }
}

void dropEdgeCloud(const std::vector<DropEdge>& edges, const Result& result, const Eigen::Isometry3f& sensor_to_frame,
                   const std_msgs::Header& header, sensor_msgs::PointCloud2& out) {
  out.header = header;
  out.height = 1;
  out.fields.resize(4);
  const char* names[4] = {"x", "y", "z", "depth"};
  for (std::uint32_t k = 0; k < 4; ++k) {
    out.fields[k].name = names[k];
    out.fields[k].offset = 4 * k;
    out.fields[k].datatype = sensor_msgs::PointField::FLOAT32;
    out.fields[k].count = 1;
  }
  out.is_bigendian = false;
  out.point_step = 16;
  out.is_dense = true;
  const RangeImage& img = result.image;
  std::size_t n = 0;
  out.data.resize(edges.size() * 16);
  for (const DropEdge& e : edges) {
    if (e.row < 0 || e.col < 0 || e.row >= img.rows() || e.col >= img.cols()) continue;
    const Eigen::Vector3f p =
        sensor_to_frame *
        Eigen::Vector3f(img.x.at<float>(e.row, e.col), img.y.at<float>(e.row, e.col), img.z.at<float>(e.row, e.col));
    if (!p.allFinite()) continue;
    const float v[4] = {p.x(), p.y(), p.z(), e.depth};
    std::memcpy(out.data.data() + 16 * n, v, 16);
    ++n;
  }
  out.data.resize(16 * n);
  out.width = static_cast<std::uint32_t>(n);
  out.row_step = 16 * out.width;
}

}  // namespace ros_conversion
}  // namespace hfsd
