#include "io/points.hpp"

namespace hfsd {
namespace io {
namespace {

hfsd::FieldLayout coordinate(const PackedPoints& cloud, const char* name) {
  hfsd::FieldLayout f;
  const PackedPoints::Field* field = cloud.field(name);
  if (field == nullptr) return f;  // present = false
  f.offset = field->offset;
  f.type = field->datatype == PackedPoints::FLOAT64 ? hfsd::FieldType::Float64 : hfsd::FieldType::Float32;
  f.present = true;
  return f;
}

// The return strength: the first of intensity, reflectivity, remission stored as FLOAT32 or
// FLOAT64 (other types are left out: the detector then works without it).
hfsd::FieldLayout intensity(const PackedPoints& cloud) {
  for (const char* name : {"intensity", "reflectivity", "remission"}) {
    const PackedPoints::Field* field = cloud.field(name);
    if (field != nullptr && (field->datatype == PackedPoints::FLOAT32 || field->datatype == PackedPoints::FLOAT64)) {
      return coordinate(cloud, name);
    }
  }
  return {};
}

// The beam index: a "ring" field of any integer or float datatype.
hfsd::FieldLayout ring(const PackedPoints& cloud) {
  hfsd::FieldLayout f;
  const PackedPoints::Field* field = cloud.field("ring");
  if (field == nullptr || field->count != 1 || !hfsd::fieldTypeOfDatatype(field->datatype, f.type)) return {};
  f.offset = field->offset;
  f.present = true;
  return f;
}

}  // namespace

const PackedPoints::Field* PackedPoints::field(const std::string& name) const {
  for (const auto& f : fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

hfsd::CloudView PackedPoints::view() const {
  hfsd::CloudView v;
  v.data = bytes.data();
  v.data_size = bytes.size();
  v.width = width;
  v.height = height;
  v.point_step = point_step;
  v.row_step = row_step;
  v.x = coordinate(*this, "x");
  v.y = coordinate(*this, "y");
  v.z = coordinate(*this, "z");
  v.intensity = intensity(*this);
  v.ring = ring(*this);
  v.is_bigendian = is_bigendian;
  return v;
}

}  // namespace io
}  // namespace hfsd
