#include "io/pcd.hpp"

#include <filesystem>

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

namespace hfsd {
namespace io {

PackedPoints readPcd(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw DataError("PCD '" + path + "': no such file");
  if (!fs::is_regular_file(path, ec)) throw DataError("PCD '" + path + "': not a regular file");
  pcl::PCLPointCloud2 blob;
  if (pcl::io::loadPCDFile(path, blob) < 0) throw DataError("PCD '" + path + "': cannot be read (PCL loadPCDFile failed)");
  PackedPoints p;
  p.width = blob.width;
  p.height = blob.height;
  p.point_step = blob.point_step;
  p.row_step = blob.row_step;
  p.is_bigendian = blob.is_bigendian != 0;
  for (const pcl::PCLPointField& f : blob.fields) p.fields.push_back({f.name, f.offset, f.datatype, f.count});
  p.bytes = std::move(blob.data);
  return p;
}

void writePcd(const std::string& path, const PackedPoints& points) {
  pcl::PCLPointCloud2 pc;
  pc.width = points.width;
  pc.height = points.height;
  pc.point_step = points.point_step;
  pc.row_step = points.row_step;
  pc.is_bigendian = points.is_bigendian;
  pc.is_dense = false;  // organized clouds may hold no-returns
  for (const PackedPoints::Field& f : points.fields) {
    pcl::PCLPointField pf;
    pf.name = f.name;
    pf.offset = f.offset;
    pf.datatype = f.datatype;  // PCL uses the sensor_msgs/PointField codes
    pf.count = f.count;
    pc.fields.push_back(pf);
  }
  pc.data = points.bytes;
  if (pcl::io::savePCDFile(path, pc, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), true) != 0) {
    throw DataError("PCD '" + path + "': cannot be written");
  }
}

}  // namespace io
}  // namespace hfsd
