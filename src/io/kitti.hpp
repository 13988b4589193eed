// SemanticKITTI files: velodyne/NNNNNN.bin (float32 x, y, z, remission per point) and
// labels/NNNNNN.label (uint32 per point: lower 16 bits class, upper 16 bits instance).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "io/points.hpp"

namespace hfsd {
namespace io {

constexpr std::uint32_t kKittiFloatsPerPoint = 4;

/// Reads a KITTI .bin scan: 4 floats per point. Throws DataError naming the file when it is
/// missing, a directory, unreadable, empty, or its size is not a multiple of 16 bytes.
std::vector<float> readKittiBin(const std::string& path);

/// readKittiBin on the bytes of a file; `name` names it in the error.
std::vector<float> parseKittiBin(const std::uint8_t* data, std::size_t size, const std::string& name);

/// Writes a KITTI .bin scan (size must be a multiple of 4 floats). Throws DataError.
void writeKittiBin(const std::string& path, const std::vector<float>& xyzi);

/// The scan as packed points: fields x, y, z, intensity (FLOAT32), one row.
PackedPoints kittiPoints(const std::vector<float>& xyzi);

/// Writes a SemanticKITTI .label file (one uint32 per point). Throws DataError.
void writeKittiLabels(const std::string& path, const std::vector<std::uint32_t>& labels);

/// Reads a SemanticKITTI .label file and checks that it holds exactly `expected_points`
/// labels. Throws DataError naming the file on a missing/unreadable file or a length mismatch.
std::vector<std::uint32_t> readKittiLabels(const std::string& path, std::size_t expected_points);

/// readKittiLabels on the bytes of a file; `name` names it in the error.
std::vector<std::uint32_t> parseKittiLabels(const std::uint8_t* data, std::size_t size, std::size_t expected_points,
                                            const std::string& name);

/// The semantic class of a raw label (lower 16 bits).
inline std::uint32_t semanticClass(std::uint32_t raw_label) { return raw_label & 0xFFFFU; }

/// DIR/sequences/SS/velodyne/NNNNNN.bin and DIR/sequences/SS/labels/NNNNNN.label.
std::string kittiScanPath(const std::string& root, const std::string& sequence, int index);
std::string kittiLabelPath(const std::string& root, const std::string& sequence, int index);

/// Throws DataError naming the directory when DIR/sequences/SS/velodyne does not exist.
void checkKittiSequence(const std::string& root, const std::string& sequence);

}  // namespace io
}  // namespace hfsd
