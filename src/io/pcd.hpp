// PCD files as packed points (PCL's reader and writer, no ROS): any fields, offsets and
// point_step, organized or not.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "io/points.hpp"

namespace hfsd {
namespace io {

/// Reads a PCD file (ascii, binary or binary_compressed). Throws DataError naming the file and
/// the problem when it is missing, a directory, unreadable, or not a PCD file PCL can read as
/// its header declares (hfsd::checkPcd: empty, header only, truncated, sizes that do not
/// match, junk in ascii data, ...), before anything the size of the declared cloud is allocated.
PackedPoints readPcd(const std::string& path);

/// readPcd on the bytes of a file; `name` names it in the error.
PackedPoints parsePcd(const std::uint8_t* data, std::size_t size, const std::string& name);

/// Writes `points` as a binary PCD file (viewpoint at the origin). Throws DataError.
void writePcd(const std::string& path, const PackedPoints& points);

}  // namespace io
}  // namespace hfsd
