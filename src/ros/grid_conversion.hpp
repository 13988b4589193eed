// hfsd::FreeSpaceGrid <-> nav_msgs/OccupancyGrid and hfsd::ClusterResult ->
// visualization_msgs/MarkerArray, as plain functions (no node handle, no logging), shared by
// hfsd/FreeSpaceNodelet, hfsd/GridFusionNodelet, hfsd_demo_monitor and the tests.
#pragma once

#include <Eigen/Geometry>
#include <nav_msgs/OccupancyGrid.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/MarkerArray.h>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/occupancy_grid.hpp"

namespace hfsd {
namespace ros_conversion {

/// The grid as a message: same cells and values, info.origin = (origin.x, origin.y, 0) with
/// identity orientation, info.map_load_time = header.stamp.
void toGridMsg(const FreeSpaceGrid& grid, const std_msgs::Header& header, nav_msgs::OccupancyGrid& out);

/// A message's cells as a FreeSpaceGrid in the message's own cell frame (origin (0, 0)), and
/// the pose of that frame in header.frame_id (info.origin, any orientation). Throws
/// InvalidInput when the data size is not width x height or the resolution is not > 0.
FreeSpaceGrid fromGridMsg(const nav_msgs::OccupancyGrid& msg, Eigen::Isometry3f& cells_to_frame);

/// Boxes for rviz: first a DELETEALL marker (the previous cloud's boxes vanish, however many
/// there were), then per cluster a CUBE (namespace "obstacle_clusters", marker id = cluster
/// id, the cluster's axis-aligned box, a colour per id) and a TEXT_VIEW_FACING label above it
/// (namespace "obstacle_cluster_ids": "<id>: <points> pts"). `header` is the target frame's
/// (the boxes are in it) and the cloud's stamp.
void clusterMarkers(const ClusterResult& clusters, const std_msgs::Header& header,
                    visualization_msgs::MarkerArray& out);

/// The grid's drop edges as a cloud in `header`'s frame: one point per edge (the last ground
/// return before the drop, its pixel of `result`'s image mapped by `sensor_to_frame`), fields
/// x y z and depth (m the ground seen beyond lies below it), float32, height 1 (dense).
void dropEdgeCloud(const std::vector<DropEdge>& edges, const Result& result, const Eigen::Isometry3f& sensor_to_frame,
                   const std_msgs::Header& header, sensor_msgs::PointCloud2& out);

}  // namespace ros_conversion
}  // namespace hfsd
