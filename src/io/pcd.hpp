// PCD files as packed points (PCL's reader and writer, no ROS): any fields, offsets and
// point_step, organized or not.
#pragma once

#include <string>

#include "io/points.hpp"

namespace hfsd {
namespace io {

/// Reads a PCD file (ascii, binary or binary_compressed). Throws DataError naming the file
/// when it is missing, not a regular file or cannot be read.
PackedPoints readPcd(const std::string& path);

/// Writes `points` as a binary PCD file (viewpoint at the origin). Throws DataError.
void writePcd(const std::string& path, const PackedPoints& points);

}  // namespace io
}  // namespace hfsd
