// libFuzzer harness over the PCD reader (hfsd::io::parsePcd, what readPcd runs on a file's
// bytes): hfsd::checkPcd, then PCL's header and body readers on what it accepted. Seeds:
// real and small PCD files in every DATA kind plus broken ones (make_file_seeds.cpp).
//
// Checks: a refusal is a DataError naming the file, one line, and is checkPcd's own reason
// unless the data is binary_compressed (corrupt LZF is only found by decompressing it); PCL
// never reads an accepted header differently; an accepted cloud has exactly the layout the
// header declares (width x height points of point_step bytes, every field inside the point).
#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz_input.hpp"
#include "hfsd/pcl/pcd_check.h"
#include "io/pcd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hfsd::PcdLayout layout;
  const std::string problem = hfsd::checkPcd(data, size, &layout);
  HFSD_FUZZ_REQUIRE(problem.find('\n') == std::string::npos);
  hfsd::io::PackedPoints p;
  try {
    p = hfsd::io::parsePcd(data, size, "in.pcd");
  } catch (const hfsd::io::DataError& e) {
    const std::string what = e.what();
    HFSD_FUZZ_REQUIRE(what.rfind("PCD 'in.pcd': ", 0) == 0 && what.find('\n') == std::string::npos);
    if (problem.empty()) {
      HFSD_FUZZ_REQUIRE(layout.data == hfsd::PcdLayout::Data::BinaryCompressed);
      HFSD_FUZZ_REQUIRE(what.find("corrupt LZF data") != std::string::npos);
    } else {
      HFSD_FUZZ_REQUIRE(what == "PCD 'in.pcd': " + problem);
    }
    return 0;
  }
  HFSD_FUZZ_REQUIRE(problem.empty());
  HFSD_FUZZ_REQUIRE(p.width == layout.width && p.height == layout.height && p.point_step == layout.point_step);
  HFSD_FUZZ_REQUIRE(p.row_step == p.width * p.point_step);
  HFSD_FUZZ_REQUIRE(p.bytes.size() == static_cast<std::size_t>(p.row_step) * p.height);
  HFSD_FUZZ_REQUIRE(p.bytes.size() <= 88 * size);  // nothing much bigger than the file
  HFSD_FUZZ_REQUIRE(p.fields.size() == layout.fields.size() && !p.is_bigendian);
  for (std::size_t i = 0; i < p.fields.size(); ++i) {
    const hfsd::PcdLayout::Field& f = layout.fields[i];
    HFSD_FUZZ_REQUIRE(p.fields[i].name == f.name && p.fields[i].offset == f.offset);
    HFSD_FUZZ_REQUIRE(p.fields[i].datatype == f.datatype && p.fields[i].count == f.count);
    HFSD_FUZZ_REQUIRE(f.offset + static_cast<std::uint64_t>(f.size) * f.count <= p.point_step);
  }
  // What the tools do next: a view of the points, checked by the core.
  const std::string view_problem = hfsd::checkCloud(p.view());
  HFSD_FUZZ_REQUIRE(view_problem.find('\n') == std::string::npos);
  return 0;
}
