// libFuzzer harness over the KITTI readers (hfsd::io::parseKittiBin and parseKittiLabels, what
// readKittiBin and readKittiLabels run on a file's bytes) and kittiPoints. The input is a
// uint32 (where the .bin's bytes end), a uint8 (how many labels to expect: the scan's points,
// one more or one fewer) and then the two files' bytes. Seeds: the start of a real scan and
// its labels, broken ones (make_file_seeds.cpp).
//
// Checks: a scan is accepted exactly when its size is a positive multiple of 16 and then holds
// the file's floats in order; labels exactly when they are 4 bytes per expected point; every
// refusal names the file in one line; the packed points are a valid core view.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_input.hpp"
#include "io/kitti.hpp"

namespace {

void checkRefusal(const hfsd::io::DataError& e, const char* prefix) {
  const std::string what = e.what();
  HFSD_FUZZ_REQUIRE(what.rfind(prefix, 0) == 0 && what.find('\n') == std::string::npos);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hfsd_fuzz::Reader in(data, size);
  std::uint32_t split = 0;
  std::uint8_t mode = 0;
  in(split), in(mode);
  const std::size_t bin_size = split % (in.restSize() + 1);
  const std::uint8_t* bin = in.rest();
  const std::uint8_t* label = in.rest() + bin_size;
  const std::size_t label_size = in.restSize() - bin_size;

  std::vector<float> xyzi;
  try {
    xyzi = hfsd::io::parseKittiBin(bin, bin_size, "in.bin");
  } catch (const hfsd::io::DataError& e) {
    checkRefusal(e, "KITTI scan 'in.bin': ");
    HFSD_FUZZ_REQUIRE(bin_size == 0 || bin_size % 16 != 0);
    return 0;
  }
  HFSD_FUZZ_REQUIRE(bin_size > 0 && bin_size % 16 == 0 && xyzi.size() * 4 == bin_size);
  HFSD_FUZZ_REQUIRE(std::memcmp(xyzi.data(), bin, bin_size) == 0);
  const hfsd::io::PackedPoints points = hfsd::io::kittiPoints(xyzi);
  const hfsd::CloudView view = points.view();
  HFSD_FUZZ_REQUIRE(hfsd::checkCloud(view).empty() && view.size() == bin_size / 16);

  const std::size_t expected = view.size() + (mode % 3) - 1;  // n - 1, n or n + 1
  try {
    const std::vector<std::uint32_t> labels = hfsd::io::parseKittiLabels(label, label_size, expected, "in.label");
    HFSD_FUZZ_REQUIRE(label_size == 4 * expected && labels.size() == expected);
    HFSD_FUZZ_REQUIRE(expected == 0 || std::memcmp(labels.data(), label, label_size) == 0);
  } catch (const hfsd::io::DataError& e) {
    checkRefusal(e, "label file 'in.label': ");
    HFSD_FUZZ_REQUIRE(label_size != 4 * expected);
  }
  return 0;
}
