// Small synthetic scans for the ROS integration tests: a spinning sensor 1.8 m above a flat
// floor, a box and a wall, ray-cast analytically, in layouts real drivers use (padding,
// FLOAT64 coordinates, row padding), with an `index` field holding each point's input
// position so tests can match every output point to its input point.
#pragma once

#include <cstdint>
#include <string>

#include <sensor_msgs/PointCloud2.h>

namespace hfsd_test {

struct ScanOptions {
  int rows = 16;
  int cols = 360;
  bool organized = true;          ///< H x W with no-returns as zeros; false: 1 x N valid points only
  bool float64 = false;           ///< x/y/z FLOAT64 (point_step 40) instead of FLOAT32 (point_step 32)
  std::uint32_t row_padding = 0;  ///< extra bytes at the end of each row (row_step > width * point_step)
  bool nan_points = true;         ///< every 97th point of an organized cloud is NaN
  float sensor_height = 1.8F;
  std::string frame_id = "sensor";
};

/// Fields: x y z (FLOAT32 or FLOAT64), intensity FLOAT32, index UINT32; padding in between.
sensor_msgs::PointCloud2 makeScan(const ScanOptions& options = ScanOptions());

/// Reads field `name` of point (row, col) as double (FLOAT32/FLOAT64/UINT32 only).
double readAs(const sensor_msgs::PointCloud2& cloud, std::uint32_t row, std::uint32_t col, const std::string& name);

/// Offset of field `name`, or -1.
int fieldOffset(const sensor_msgs::PointCloud2& cloud, const std::string& name);

}  // namespace hfsd_test
