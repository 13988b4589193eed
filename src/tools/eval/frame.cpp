#include "tools/eval/frame.hpp"

#include <cstring>
#include <filesystem>
#include <sstream>

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include "tools/eval/errors.hpp"
#include "tools/eval/kitti_io.hpp"

namespace hfsd {
namespace eval {
namespace {

namespace fs = std::filesystem;

Eigen::Isometry3f lifted(float sensor_height) {
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.translation() = Eigen::Vector3f(0.0F, 0.0F, sensor_height);
  return t;
}

const pcl::PCLPointField* findField(const pcl::PCLPointCloud2& blob, const std::string& name) {
  for (const auto& f : blob.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

hfsd::FieldLayout coordinate(const pcl::PCLPointCloud2& blob, const std::string& name, const std::string& path) {
  const pcl::PCLPointField* f = findField(blob, name);
  if (f == nullptr) throw EvalError("PCD '" + path + "': field '" + name + "' missing");
  hfsd::FieldLayout l;
  l.offset = f->offset;
  l.present = true;
  if (f->datatype == pcl::PCLPointField::FLOAT32) {
    l.type = hfsd::FieldType::Float32;
  } else if (f->datatype == pcl::PCLPointField::FLOAT64) {
    l.type = hfsd::FieldType::Float64;
  } else {
    std::ostringstream s;
    s << "PCD '" << path << "': field '" << name << "' has datatype " << static_cast<int>(f->datatype)
      << " (only float32 and float64 coordinates are supported)";
    throw EvalError(s.str());
  }
  return l;
}

// Reads one integer field value of any PCL integer type as uint32.
std::uint32_t readInteger(const std::uint8_t* p, std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8: { std::int8_t v; std::memcpy(&v, p, 1); return static_cast<std::uint32_t>(v); }
    case pcl::PCLPointField::UINT8: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
    case pcl::PCLPointField::INT16: { std::int16_t v; std::memcpy(&v, p, 2); return static_cast<std::uint32_t>(v); }
    case pcl::PCLPointField::UINT16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::INT32: { std::int32_t v; std::memcpy(&v, p, 4); return static_cast<std::uint32_t>(v); }
    default: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }  // UINT32
  }
}

std::uint32_t integerSize(std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8: case pcl::PCLPointField::UINT8: return 1;
    case pcl::PCLPointField::INT16: case pcl::PCLPointField::UINT16: return 2;
    case pcl::PCLPointField::INT32: case pcl::PCLPointField::UINT32: return 4;
    default: return 0;
  }
}

}  // namespace

Frame loadKittiFrame(const std::string& bin_path, const std::string& label_path, float sensor_height) {
  auto data = std::make_shared<std::vector<float>>(readKittiBin(bin_path));
  Frame f;
  f.name = fs::path(bin_path).stem().string();
  const std::size_t n = data->size() / kKittiFloatsPerPoint;
  f.view = hfsd::packedFloatView(data->data(), n, kKittiFloatsPerPoint);
  if (!label_path.empty()) f.labels = readKittiLabels(label_path, n);
  f.sensor_to_target = lifted(sensor_height);
  f.storage = data;
  return f;
}

Frame loadPcdFrame(const std::string& path, bool require_labels, float sensor_height) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw EvalError("PCD '" + path + "': no such file");
  if (!fs::is_regular_file(path, ec)) throw EvalError("PCD '" + path + "': not a regular file");
  auto blob = std::make_shared<pcl::PCLPointCloud2>();
  if (pcl::io::loadPCDFile(path, *blob) < 0) throw EvalError("PCD '" + path + "': cannot be read (PCL loadPCDFile failed)");

  Frame f;
  f.name = fs::path(path).stem().string();
  hfsd::CloudView& v = f.view;
  v.data = blob->data.data();
  v.data_size = blob->data.size();
  v.width = blob->width;
  v.height = blob->height;
  v.point_step = blob->point_step;
  v.row_step = blob->row_step;
  v.is_bigendian = blob->is_bigendian != 0;
  v.x = coordinate(*blob, "x", path);
  v.y = coordinate(*blob, "y", path);
  v.z = coordinate(*blob, "z", path);
  const std::string problem = hfsd::checkCloud(v);
  if (!problem.empty()) throw EvalError("PCD '" + path + "': " + problem);

  if (const pcl::PCLPointField* lf = findField(*blob, "label")) {
    const std::uint32_t size = integerSize(lf->datatype);
    if (size == 0) {
      throw EvalError("PCD '" + path + "': field 'label' has datatype " + std::to_string(lf->datatype) +
                      " (an integer type is needed)");
    }
    if (lf->offset + size > blob->point_step) {
      throw EvalError("PCD '" + path + "': field 'label' does not fit in point_step " +
                      std::to_string(blob->point_step));
    }
    f.labels.resize(v.size());
    std::size_t i = 0;
    for (std::uint32_t r = 0; r < v.height; ++r) {
      for (std::uint32_t c = 0; c < v.width; ++c, ++i) {
        f.labels[i] = readInteger(v.point(r, c) + lf->offset, lf->datatype);
      }
    }
  } else if (require_labels) {
    throw EvalError("PCD '" + path + "': no 'label' field (hfsd_eval needs SemanticKITTI labels per point)");
  }
  f.sensor_to_target = lifted(sensor_height);
  f.storage = blob;
  return f;
}

}  // namespace eval
}  // namespace hfsd
