#include "tools/eval/frame.hpp"

#include <cstring>
#include <filesystem>
#include <sstream>

#include "tools/eval/errors.hpp"
#include "io/kitti.hpp"
#include "io/pcd.hpp"

namespace hfsd {
namespace eval {
namespace {

namespace fs = std::filesystem;

Eigen::Isometry3f lifted(float sensor_height) {
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.translation() = Eigen::Vector3f(0.0F, 0.0F, sensor_height);
  return t;
}

// Checks that coordinate `name` is present and FLOAT32 or FLOAT64.
void coordinate(const io::PackedPoints& points, const std::string& name, const std::string& path) {
  const io::PackedPoints::Field* f = points.field(name);
  if (f == nullptr) throw EvalError("PCD '" + path + "': field '" + name + "' missing");
  if (f->datatype != io::PackedPoints::FLOAT32 && f->datatype != io::PackedPoints::FLOAT64) {
    std::ostringstream s;
    s << "PCD '" << path << "': field '" << name << "' has datatype " << static_cast<int>(f->datatype)
      << " (only float32 and float64 coordinates are supported)";
    throw EvalError(s.str());
  }
}

// Reads one integer field value of any PCL integer type as uint32.
std::uint32_t readInteger(const std::uint8_t* p, std::uint8_t datatype) {
  switch (datatype) {
    case io::PackedPoints::INT8: {
      std::int8_t v;
      std::memcpy(&v, p, 1);
      return static_cast<std::uint32_t>(v);
    }
    case io::PackedPoints::UINT8: {
      std::uint8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case io::PackedPoints::INT16: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return static_cast<std::uint32_t>(v);
    }
    case io::PackedPoints::UINT16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case io::PackedPoints::INT32: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return static_cast<std::uint32_t>(v);
    }
    default: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }  // UINT32
  }
}

std::uint32_t integerSize(std::uint8_t datatype) {
  switch (datatype) {
    case io::PackedPoints::INT8:
    case io::PackedPoints::UINT8: return 1;
    case io::PackedPoints::INT16:
    case io::PackedPoints::UINT16: return 2;
    case io::PackedPoints::INT32:
    case io::PackedPoints::UINT32: return 4;
    default: return 0;
  }
}

}  // namespace

Frame loadKittiFrame(const std::string& bin_path, const std::string& label_path, float sensor_height) {
  auto points = std::make_shared<io::PackedPoints>(io::kittiPoints(io::readKittiBin(bin_path)));
  Frame f;
  f.name = fs::path(bin_path).stem().string();
  f.view = points->view();
  if (!label_path.empty()) f.labels = io::readKittiLabels(label_path, f.view.size());
  f.sensor_to_target = lifted(sensor_height);
  f.points = points;
  return f;
}

Frame loadPcdFrame(const std::string& path, bool require_labels, float sensor_height) {
  auto points = std::make_shared<io::PackedPoints>(io::readPcd(path));
  Frame f;
  f.name = fs::path(path).stem().string();
  f.view = points->view();
  for (const char* name : {"x", "y", "z"}) coordinate(*points, name, path);  // present, float32/64
  const std::string problem = hfsd::checkCloud(f.view);
  if (!problem.empty()) throw EvalError("PCD '" + path + "': " + problem);

  // hfsd_sim writes the ground truth as "gt_label"; files written before it as "label".
  const io::PackedPoints::Field* lf = points->field("gt_label");
  if (lf == nullptr) lf = points->field("label");
  if (lf != nullptr) {
    const std::uint32_t size = integerSize(lf->datatype);
    if (size == 0) {
      throw EvalError("PCD '" + path + "': field '" + lf->name + "' has datatype " + std::to_string(lf->datatype) +
                      " (an integer type is needed)");
    }
    if (lf->offset + size > points->point_step) {
      throw EvalError("PCD '" + path + "': field '" + lf->name + "' does not fit in point_step " +
                      std::to_string(points->point_step));
    }
    const hfsd::CloudView& v = f.view;
    f.labels.resize(v.size());
    std::size_t i = 0;
    for (std::uint32_t r = 0; r < v.height; ++r) {
      for (std::uint32_t c = 0; c < v.width; ++c, ++i) {
        f.labels[i] = readInteger(v.point(r, c) + lf->offset, lf->datatype);
      }
    }
  } else if (require_labels) {
    throw EvalError("PCD '" + path +
                    "': no 'gt_label' or 'label' field (hfsd_eval needs SemanticKITTI labels per point)");
  }
  f.sensor_to_target = lifted(sensor_height);
  f.points = points;
  return f;
}

}  // namespace eval
}  // namespace hfsd
