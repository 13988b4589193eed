// Writes the seed corpus of the file-reader harnesses: OUT_DIR/pcd/* (fuzz_pcd) and
// OUT_DIR/kitti/* (fuzz_kitti). Well-formed files (a small organized cloud with the Ouster
// PCD's fields, in ascii, binary and binary_compressed as PCL writes them; a short KITTI scan
// and its labels) and broken ones: empty, header only, truncated, a field count that does not
// match, junk in ascii data, huge declared sizes, corrupt compressed data, random bytes.
// With DATA_DIR (../shared/data) the well-formed files are also cut from real scans (an
// Ouster PCD's first rows, a KITTI scan's first points); test/fuzz/corpus/ holds the seeds
// written without it (scripts/fuzz.sh adds the real ones at run time when the data is there).
// Usage: make_file_seeds OUT_DIR [DATA_DIR]
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

namespace {

using Bytes = std::vector<std::uint8_t>;

void write(const std::string& path, const Bytes& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "make_file_seeds: cannot write %s\n", path.c_str());
    std::exit(1);
  }
}

Bytes bytesOf(const std::string& s) { return Bytes(s.begin(), s.end()); }

Bytes readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

pcl::PCLPointField field(const std::string& name, std::uint32_t offset, std::uint8_t datatype) {
  pcl::PCLPointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = datatype;
  f.count = 1;
  return f;
}

// rows x cols points of an Ouster-like PCD (x y z intensity float32, ring uint16, range uint32).
pcl::PCLPointCloud2 synthetic(std::uint32_t rows, std::uint32_t cols) {
  pcl::PCLPointCloud2 c;
  c.height = rows;
  c.width = cols;
  c.point_step = 22;
  c.row_step = cols * c.point_step;
  c.fields = {field("x", 0, pcl::PCLPointField::FLOAT32),    field("y", 4, pcl::PCLPointField::FLOAT32),
              field("z", 8, pcl::PCLPointField::FLOAT32),    field("intensity", 12, pcl::PCLPointField::FLOAT32),
              field("ring", 16, pcl::PCLPointField::UINT16), field("range", 18, pcl::PCLPointField::UINT32)};
  c.data.resize(static_cast<std::size_t>(c.row_step) * rows);
  for (std::uint32_t r = 0; r < rows; ++r) {
    for (std::uint32_t k = 0; k < cols; ++k) {
      const float az = 6.2831853F * static_cast<float>(k) / static_cast<float>(cols);
      const float range = 1.8F / std::sin(0.05F + 0.03F * static_cast<float>(r));
      const float v[4] = {range * std::cos(az), range * std::sin(az), -1.8F, 10.0F * static_cast<float>(r)};
      const std::uint16_t ring = static_cast<std::uint16_t>(r);
      const std::uint32_t mm = static_cast<std::uint32_t>(range * 1000.0F);
      std::uint8_t* p = c.data.data() + static_cast<std::size_t>(r) * c.row_step + k * c.point_step;
      std::memcpy(p, v, 16);
      std::memcpy(p + 16, &ring, 2);
      std::memcpy(p + 18, &mm, 4);
    }
  }
  return c;
}

// `cloud` written by PCL as ascii, binary and binary_compressed: OUT/pcd/<name>_{ascii,...}.
void writePcdKinds(const std::string& dir, const std::string& name, const pcl::PCLPointCloud2& cloud) {
  pcl::PCDWriter w;
  const std::string base = dir + "/" + name;
  if (w.writeASCII(base + "_ascii", cloud) != 0 || w.writeBinary(base + "_binary", cloud) != 0 ||
      w.writeBinaryCompressed(base + "_binary_compressed", cloud) != 0) {
    std::fprintf(stderr, "make_file_seeds: PCL cannot write %s\n", base.c_str());
    std::exit(1);
  }
}

const char* kHeader =
    "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\n"
    "TYPE F F F F\nCOUNT 1 1 1 1\n";

// A kitti seed: uint32 end of the .bin bytes, uint8 label mode (1: as many labels as points).
Bytes kittiSeed(const Bytes& bin, const Bytes& labels, std::uint8_t mode) {
  Bytes out(5);
  const std::uint32_t split = static_cast<std::uint32_t>(bin.size());
  std::memcpy(out.data(), &split, 4);
  out[4] = mode;
  out.insert(out.end(), bin.begin(), bin.end());
  out.insert(out.end(), labels.begin(), labels.end());
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: make_file_seeds OUT_DIR [DATA_DIR]\n");
    return 2;
  }
  const std::string out = argv[1], pcd = out + "/pcd", kitti = out + "/kitti";
  const std::string data_dir = argc == 3 ? argv[2] : "";
  int n = 0;

  // ---- PCD: well-formed
  writePcdKinds(pcd, "organized_4x64", synthetic(4, 64));
  n += 3;
  pcl::PCLPointCloud2 empty_cloud = synthetic(1, 0);
  writePcdKinds(pcd, "no_points", empty_cloud);
  n += 3;
  if (!data_dir.empty()) {
    pcl::PCLPointCloud2 real;
    if (pcl::io::loadPCDFile(data_dir + "/ouster/os1-32_1024.pcd", real) == 0) {
      pcl::PCLPointCloud2 cut = real;  // its first 4 rows, first 128 columns
      cut.height = 4;
      cut.width = 128;
      cut.row_step = cut.width * cut.point_step;
      cut.data.clear();
      for (std::uint32_t r = 0; r < cut.height; ++r) {
        const auto row = real.data.begin() + static_cast<std::ptrdiff_t>(r) * real.row_step;
        cut.data.insert(cut.data.end(), row, row + cut.row_step);
      }
      writePcdKinds(pcd, "real_os1-32_4x128", cut);
      n += 3;
    }
  }

  // ---- PCD: broken
  const Bytes binary = readAll(pcd + "/organized_4x64_binary");
  const Bytes compressed = readAll(pcd + "/organized_4x64_binary_compressed");
  const std::string header = kHeader;
  std::vector<std::pair<std::string, Bytes>> bad = {
      {"empty", {}},
      {"header_only", bytesOf(header + "WIDTH 10\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 10\nDATA binary\n")},
      {"no_data_line", bytesOf(header + "WIDTH 10\nHEIGHT 1\nPOINTS 10\n")},
      {"truncated_binary", Bytes(binary.begin(), binary.begin() + static_cast<std::ptrdiff_t>(binary.size() / 2))},
      {"wrong_field_count", bytesOf("VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n"
                                    "DATA ascii\n1 2\n")},
      {"ascii_wrong_value_count", bytesOf(header + "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 4\n1 2 3\n")},
      {"ascii_junk", bytesOf(header + "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 4\n1 abc 3 4\n")},
      {"ascii_short", bytesOf(header + "WIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n1 2 3 4\n")},
      {"huge_points", bytesOf(header + "WIDTH 4000000000\nHEIGHT 1\nPOINTS 4000000000\nDATA binary\n0123456789abcdef")},
      {"huge_organized",
       bytesOf(header + "WIDTH 65536\nHEIGHT 16384\nPOINTS 1073741824\nDATA binary\n0123456789abcdef")},
      {"width_height_not_points",
       bytesOf(header + "WIDTH 65536\nHEIGHT 65536\nPOINTS 1\nDATA binary\n0123456789abcdef")},
      {"int64_field", bytesOf("FIELDS x y z t\nSIZE 4 4 4 8\nTYPE F F F U\nPOINTS 1\nDATA ascii\n1 2 3 4\n")},
      {"type_before_size", bytesOf("FIELDS x y z\nTYPE F F F\nSIZE 4 4 4\nPOINTS 1\nDATA ascii\n1 2 3\n")},
      {"data_kind_unknown", bytesOf(header + "POINTS 1\nDATA text\n1 2 3 4\n")},
  };
  // binary_compressed: cut inside the LZF data (PCL pads the file: cut after the sizes plus
  // half the compressed bytes); an uncompressed size of nearly 4 GB; corrupt LZF data.
  const std::size_t data_at = std::string(compressed.begin(), compressed.end()).find("DATA binary_compressed\n") + 23;
  std::uint32_t compressed_size = 0;
  std::memcpy(&compressed_size, &compressed[data_at], 4);
  bad.push_back(
      {"truncated_compressed",
       Bytes(compressed.begin(), compressed.begin() + static_cast<std::ptrdiff_t>(data_at + 8 + compressed_size / 2))});
  Bytes huge_compressed = compressed;
  const std::uint32_t claim = 0xFFFFFF00U;
  std::memcpy(&huge_compressed[data_at + 4], &claim, 4);
  bad.push_back({"compressed_size_claim", huge_compressed});
  Bytes corrupt = compressed;
  for (std::size_t i = data_at + 8; i < corrupt.size(); i += 7) corrupt[i] = 0xE0;  // back references before the start
  bad.push_back({"compressed_corrupt", corrupt});
  std::mt19937 rng(7);
  Bytes noise(4096);
  for (std::uint8_t& b : noise) b = static_cast<std::uint8_t>(rng());
  bad.push_back({"random_bytes", noise});
  for (const auto& [name, bytes] : bad) write(pcd + "/" + name, bytes);
  n += static_cast<int>(bad.size());

  // ---- KITTI: a scan of 256 points (x y z remission) and its labels, then broken pairs.
  Bytes bin(256 * 16), labels(256 * 4);
  for (std::size_t i = 0; i < 256; ++i) {
    const float az = 6.2831853F * static_cast<float>(i) / 256.0F;
    const float p[4] = {10.0F * std::cos(az), 10.0F * std::sin(az), -1.73F, 0.3F};
    const std::uint32_t label = i % 4 == 0 ? 10U : 40U;  // car, road
    std::memcpy(&bin[i * 16], p, 16);
    std::memcpy(&labels[i * 4], &label, 4);
  }
  std::vector<std::pair<std::string, Bytes>> kitti_seeds = {
      {"scan_256", kittiSeed(bin, labels, 1)},
      {"labels_one_short", kittiSeed(bin, Bytes(labels.begin(), labels.end() - 4), 1)},
      {"labels_for_more_points", kittiSeed(bin, labels, 0)},
      {"bin_not_multiple_of_16", kittiSeed(Bytes(bin.begin(), bin.end() - 3), labels, 1)},
      {"bin_empty", kittiSeed({}, {}, 1)},
      {"labels_not_multiple_of_4", kittiSeed(bin, Bytes(labels.begin(), labels.end() - 1), 1)},
  };
  if (!data_dir.empty()) {
    const Bytes real_bin = readAll(data_dir + "/semantickitti/sequences/00/velodyne/000000.bin");
    const Bytes real_labels = readAll(data_dir + "/semantickitti/sequences/00/labels/000000.label");
    if (real_bin.size() >= 1024 * 16 && real_labels.size() >= 1024 * 4) {  // its first 1024 points
      kitti_seeds.push_back(
          {"real_kitti_00_000000_1024", kittiSeed(Bytes(real_bin.begin(), real_bin.begin() + 1024 * 16),
                                                  Bytes(real_labels.begin(), real_labels.begin() + 1024 * 4), 1)});
    }
  }
  for (const auto& [name, bytes] : kitti_seeds) write(kitti + "/" + name, bytes);
  n += static_cast<int>(kitti_seeds.size());
  std::printf("make_file_seeds: %d pcd and kitti seeds in %s%s\n", n, out.c_str(),
              data_dir.empty() ? "" : (" (real ones from " + data_dir + ")").c_str());
  return 0;
}
