#include "io/pcd.hpp"

#include <sstream>

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include "hfsd/pcl/pcd_check.h"

namespace hfsd {
namespace io {
namespace {

// PCL's console quiet while it reads what checkPcd accepted (its warnings would make a
// refusal more than one line); the previous level back afterwards.
class QuietPcl {
 public:
  QuietPcl() : level_(pcl::console::getVerbosityLevel()) { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(level_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL level_;
};

bool sameLayout(const pcl::PCLPointCloud2& blob, const PcdLayout& l) {
  if (blob.width != l.width || blob.height != l.height || blob.point_step != l.point_step ||
      blob.row_step != l.width * l.point_step || blob.fields.size() != l.fields.size() ||
      blob.data.size() != l.points() * l.point_step) {
    return false;
  }
  for (std::size_t i = 0; i < l.fields.size(); ++i) {
    const pcl::PCLPointField& f = blob.fields[i];
    if (f.name != l.fields[i].name || f.offset != l.fields[i].offset || f.datatype != l.fields[i].datatype ||
        f.count != l.fields[i].count) {
      return false;
    }
  }
  return true;
}

}  // namespace

PackedPoints parsePcd(const std::uint8_t* data, std::size_t size, const std::string& name) {
  PcdLayout layout;
  if (const std::string problem = checkPcd(data, size, &layout); !problem.empty()) {
    throw DataError("PCD '" + name + "': " + problem);
  }
  // PCL reads what was checked: the header alone, then the data from the offset it reports.
  const QuietPcl quiet;
  pcl::PCDReader reader;
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = 0;
  unsigned int data_idx = 0;
  std::istringstream header(std::string(reinterpret_cast<const char*>(data), layout.data_offset));
  if (reader.readHeader(header, blob, origin, orientation, version, data_type, data_idx) != 0 ||
      data_idx != layout.data_offset || data_type != static_cast<int>(layout.data) || !sameLayout(blob, layout)) {
    throw DataError("PCD '" + name + "': PCL reads the header differently from its checks");
  }
  int rc = 0;
  if (layout.points() == 0) {
    blob.data.clear();
  } else if (layout.data == PcdLayout::Data::Ascii) {
    std::istringstream body(std::string(reinterpret_cast<const char*>(data) + data_idx, size - data_idx));
    rc = reader.readBodyASCII(body, blob, version);
  } else {
    rc = reader.readBodyBinary(data, blob, version, layout.data == PcdLayout::Data::BinaryCompressed, data_idx);
  }
  if (rc != 0 || blob.data.size() != layout.points() * layout.point_step) {
    throw DataError("PCD '" + name + "': " +
                    (layout.data == PcdLayout::Data::BinaryCompressed ? "corrupt LZF data (PCL cannot decompress it)"
                                                                      : "PCL cannot read the data"));
  }
  PackedPoints p;
  p.width = blob.width;
  p.height = blob.height;
  p.point_step = blob.point_step;
  p.row_step = blob.row_step;
  p.is_bigendian = false;  // PCD data is little-endian
  for (const pcl::PCLPointField& f : blob.fields) p.fields.push_back({f.name, f.offset, f.datatype, f.count});
  p.bytes = std::move(blob.data);
  return p;
}

PackedPoints readPcd(const std::string& path) {
  std::vector<std::uint8_t> bytes;
  if (const std::string problem = readFileBytes(path, bytes); !problem.empty()) {
    throw DataError("PCD '" + path + "': " + problem);
  }
  return parsePcd(bytes.data(), bytes.size(), path);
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
