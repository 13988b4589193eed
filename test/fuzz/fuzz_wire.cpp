// libFuzzer harness over what a remote publisher can send: the fuzz input is the body of a
// serialized sensor_msgs/PointCloud2 as it arrives over TCPROS. It is deserialized the way
// roscpp does it for a subscription (ros::serialization::IStream over the bytes, then
// ros::serialization::deserialize), then goes through the detector nodelet's own per-cloud
// functions: checkArriving (view and header checks), detectAndBuild (detect, buildOutputs).
//
// roscpp resizes a vector to its claimed length before it checks that the bytes are there
// (a 4-byte length claiming 4 GB allocates 4 GB inside roscpp, before any callback runs): that
// is roscpp's, not ours. So the harness first walks the wire layout itself and refuses, without
// calling roscpp, an input whose `fields` or `data` length claims more than the bytes left (it
// returns 0: clang 14's libFuzzer ignores the return value, the -1 "reject" of later LLVM
// versions is not there yet, so such inputs may enter the corpus). A string claiming too much, or
// bytes ending inside a fixed-size value, is left to roscpp, which must throw
// StreamOverrunException (a refusal; what it allocated before is bounded by the input); any
// other input must deserialize.
//
// The header's seq (which the nodelet never reads) picks the outputs wanted and the settings;
// a frame_id equal to target_frame ("base_link") means identity, any other the transform tf
// would give (a fixed mounting: yaw 0.3 rad, 1.8 m up). The sensor image is 16 x 128 and the
// grid 10 m, so every input runs fast.
//
// Checks: deserialization succeeds exactly when the walk says the message is complete, and
// re-serializing gives back exactly those bytes; a refused cloud has an hfsd::InvalidInput with a
// reason (no other exception); an accepted one has a valid view over its data, a non-empty
// frame and a non-zero stamp, and must not throw in detection or output building; outputs
// exist exactly when wanted, with the input's stamp, the right frames and consistent sizes.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <tuple>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <ros/serialization.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/image_encodings.h>

#include "fuzz_checks.hpp"
#include "fuzz_input.hpp"
#include "hfsd/free_space_detector.hpp"
#include "ros/cloud_conversion.hpp"
#include "ros/nodelet_cloud.hpp"

namespace {

using sensor_msgs::PointCloud2;

/// What the wire layout of a PointCloud2 says about the bytes.
enum class Wire {
  Complete,       ///< every value is there (trailing bytes allowed: roscpp ignores them)
  Truncated,      ///< ends inside a fixed-size value or a string: roscpp throws StreamOverrun
  VectorTooLong,  ///< `fields` or `data` claims more than the bytes left: refused here
};

struct Walk {
  Wire wire = Wire::Complete;
  std::size_t consumed = 0;  ///< bytes of the message (Complete)
};

/// Walks header (seq, stamp, frame_id), height, width, fields {name, offset, datatype,
/// count}, is_bigendian, point_step, row_step, data, is_dense: little-endian u32 lengths.
Walk walkPointCloud2(const std::uint8_t* d, std::size_t n) {
  std::size_t pos = 0;
  const auto left = [&] { return n - pos; };
  const auto skip = [&](std::size_t k) {
    if (left() < k) return false;
    pos += k;
    return true;
  };
  std::uint32_t len = 0;
  const auto u32 = [&] {
    if (left() < 4) return false;
    std::memcpy(&len, d + pos, 4);
    pos += 4;
    return true;
  };
  const auto string = [&] { return u32() && skip(len); };
  if (!skip(4 + 8) || !string() || !skip(4 + 4)) return {Wire::Truncated};  // header, height, width
  if (!u32()) return {Wire::Truncated};
  const std::size_t kMinField = 4 + 4 + 1 + 4;  // an empty name, offset, datatype, count
  if (len > left() / kMinField) return {Wire::VectorTooLong};
  for (std::uint32_t k = 0, n_fields = len; k < n_fields; ++k) {
    if (!string() || !skip(4 + 1 + 4)) return {Wire::Truncated};
  }
  if (!skip(1 + 4 + 4) || !u32()) return {Wire::Truncated};  // is_bigendian, point_step, row_step
  if (len > left()) return {Wire::VectorTooLong};
  pos += len;
  if (!skip(1)) return {Wire::Truncated};  // is_dense
  return {Wire::Complete, pos};
}

// Settings picked by header.seq above the eight "wanted" bits.
constexpr std::uint32_t kPaper = 1U << 8, kOrganized = 1U << 9, kSensorFrame = 1U << 10, kGridFrame = 1U << 11,
                        kNoGridTf = 1U << 12, kSpherical = 1U << 13, kDropEdges = 1U << 14, kIndices = 1U << 15;
constexpr int kSettingBits = 5;  // kPaper .. kGridFrame, kSpherical: which of the settings below

hfsd::Settings settingsOf(int variant) {
  const hfsd::ParamTable<hfsd::NodeletParams>& table = hfsd::nodeletParamTable();
  hfsd::NodeletParams set;
  table.set(set, "rows", "16");
  table.set(set, "cols", "128");
  table.set(set, "fov_up", "15");
  table.set(set, "fov_down", "-15");
  table.set(set, "grid_size", "10");
  if (variant & 1) table.set(set, "method", "paper");
  if (variant & 2) table.set(set, "organized_output", "true");
  if (variant & 4) table.set(set, "output_frame", "sensor");
  if (variant & 8) table.set(set, "grid_frame", "odom");
  if (variant & 16) table.set(set, "projection", "spherical");
  return hfsd::settingsFrom(set);
}

const hfsd::Settings& settingsFor(std::uint32_t seq) {
  static const std::vector<hfsd::Settings> all = [] {
    std::vector<hfsd::Settings> v;
    for (int k = 0; k < (1 << kSettingBits); ++k) v.push_back(settingsOf(k));
    return v;
  }();
  const int variant = ((seq & kPaper) ? 1 : 0) | ((seq & kOrganized) ? 2 : 0) | ((seq & kSensorFrame) ? 4 : 0) |
                      ((seq & kGridFrame) ? 8 : 0) | ((seq & kSpherical) ? 16 : 0);
  return all[static_cast<std::size_t>(variant)];
}

void checkImage(const sensor_msgs::Image& img, const cv::Mat& of, const std::string& encoding,
                std::uint32_t pixel_bytes, const ros::Time& stamp, const std::string& frame) {
  HFSD_FUZZ_REQUIRE(img.encoding == encoding && img.header.stamp == stamp && img.header.frame_id == frame);
  HFSD_FUZZ_REQUIRE(static_cast<int>(img.height) == of.rows && static_cast<int>(img.width) == of.cols);
  HFSD_FUZZ_REQUIRE(img.step == img.width * pixel_bytes && img.data.size() == std::size_t{img.step} * img.height);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const Walk walk = walkPointCloud2(data, size);
  if (walk.wire == Wire::VectorTooLong) return 0;  // roscpp would allocate the claim first

  // As roscpp's subscription does: an IStream over the received bytes, in a buffer of their
  // size from new[] (roscpp's connection reads into one; never null, even for 0 bytes).
  const std::unique_ptr<std::uint8_t[]> buffer(new std::uint8_t[size]);
  if (size > 0) std::memcpy(buffer.get(), data, size);
  PointCloud2 msg;
  try {
    ros::serialization::IStream stream(buffer.get(), static_cast<std::uint32_t>(size));
    ros::serialization::deserialize(stream, msg);
  } catch (const ros::serialization::StreamOverrunException&) {
    HFSD_FUZZ_REQUIRE(walk.wire == Wire::Truncated);
    return 0;  // roscpp drops it before any callback
  }
  HFSD_FUZZ_REQUIRE(walk.wire == Wire::Complete);
  HFSD_FUZZ_REQUIRE(ros::serialization::serializationLength(msg) == walk.consumed);
  {
    std::vector<std::uint8_t> again(walk.consumed);
    ros::serialization::OStream out(again.data(), static_cast<std::uint32_t>(again.size()));
    ros::serialization::serialize(out, msg);
    HFSD_FUZZ_REQUIRE(std::memcmp(again.data(), data, walk.consumed) == 0);
  }

  // cloudCallback: the checks in front of the tf queue.
  hfsd::CloudView view;
  try {
    view = hfsd::checkArriving(msg);
  } catch (const hfsd::InvalidInput& e) {  // the nodelet counts it as malformed, with this text
    const std::string why = e.what();
    HFSD_FUZZ_REQUIRE(!why.empty());
    const std::string layout = hfsd::ros_conversion::checkCloudMsg(msg);
    // what() ends at a NUL byte, which a field name from the wire may hold.
    const std::string expected = (layout.empty() ? hfsd::checkHeader(msg.header) : layout).c_str();
    if (why != expected)
      std::fprintf(stderr, "refused with '%s', the checks say '%s'\n", why.c_str(), expected.c_str());
    HFSD_FUZZ_REQUIRE(why == expected);
    return 0;
  }
  HFSD_FUZZ_REQUIRE(hfsd::ros_conversion::checkCloudMsg(msg).empty() && hfsd::checkHeader(msg.header).empty());
  HFSD_FUZZ_REQUIRE(hfsd::checkCloud(view).empty());
  HFSD_FUZZ_REQUIRE(view.data == msg.data.data() && view.data_size == msg.data.size());
  const std::string sensor_frame = hfsd::stripSlash(msg.header.frame_id);
  HFSD_FUZZ_REQUIRE(!sensor_frame.empty() && !msg.header.stamp.isZero());

  // process: the transforms tf would give, then detect and build what is wanted.
  const std::uint32_t seq = msg.header.seq;
  const hfsd::Settings& s = settingsFor(seq);
  Eigen::Isometry3d sensor_to_target = Eigen::Isometry3d::Identity();
  if (sensor_frame != s.target_frame) {
    sensor_to_target.translate(Eigen::Vector3d(0.0, 0.0, 1.8));
    sensor_to_target.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  }
  std::optional<Eigen::Isometry3d> target_to_grid;
  if (!(seq & kNoGridTf)) {
    target_to_grid = Eigen::Isometry3d::Identity();
    if (!s.grid_frame.empty()) target_to_grid->translate(Eigen::Vector3d(12.5, -3.0, 0.0));
  }
  hfsd::WantedOutputs want;
  bool* const wanted[] = {&want.ground,  &want.obstacles, &want.labels,  &want.labels_color,
                          &want.normals, &want.grid,      &want.markers, &want.clusters_cloud};
  for (int k = 0; k < 8; ++k) *wanted[k] = (seq >> k) & 1U;
  want.drop_edges = (seq & kDropEdges) != 0;
  want.ground_indices = want.obstacle_indices = (seq & kIndices) != 0;

  hfsd::FreeSpaceDetector detector(s.params);
  hfsd::OutputBuilders builders;
  builders.grid.setParams(s.grid);
  builders.clusters.setParams(s.clusters);
  hfsd::Outputs out;
  // An accepted cloud must not throw here: the nodelet would drop it as an exception.
  const hfsd::Result& r =
      hfsd::detectAndBuild(detector, msg, view, s, sensor_to_target, target_to_grid, want, builders, out);

  HFSD_FUZZ_REQUIRE(r.point_labels.size() == view.size() && r.n_points == view.size());
  std::size_t n_ground = 0, n_obstacle = 0;
  for (const std::uint8_t l : r.point_labels) {
    HFSD_FUZZ_REQUIRE(l <= hfsd::kTerrain);
    n_ground += hfsd::isGround(l);
    n_obstacle += l == hfsd::kObstacle;
  }
  HFSD_FUZZ_REQUIRE(n_ground == r.n_ground && n_obstacle == r.n_obstacle);

  const ros::Time& stamp = msg.header.stamp;
  const std::string& cloud_frame = s.output_in_sensor_frame ? sensor_frame : s.target_frame;
  const bool identity = s.output_in_sensor_frame || sensor_to_target.matrix().isIdentity(0.0);
  HFSD_FUZZ_REQUIRE(!out.ground == !want.ground && !out.obstacles == !want.obstacles);
  if (out.ground) {
    HFSD_FUZZ_REQUIRE(out.ground->header.frame_id == cloud_frame);
    hfsd_fuzz::checkLabelCloud(msg, view, r.point_labels, hfsd::kGround, s.organized_output, identity, *out.ground);
  }
  if (out.obstacles) {
    HFSD_FUZZ_REQUIRE(out.obstacles->header.frame_id == cloud_frame);
    hfsd_fuzz::checkLabelCloud(msg, view, r.point_labels, hfsd::kObstacle, s.organized_output, identity,
                               *out.obstacles);
  }

  HFSD_FUZZ_REQUIRE(!out.labels == !want.labels && !out.labels_color == !want.labels_color);
  if (out.labels) {
    checkImage(*out.labels, r.labels, sensor_msgs::image_encodings::MONO8, 1, stamp, msg.header.frame_id);
    for (const std::uint8_t l : out.labels->data) HFSD_FUZZ_REQUIRE(l <= hfsd::kTerrain);
  }
  if (out.labels_color) {
    checkImage(*out.labels_color, r.labels, sensor_msgs::image_encodings::RGB8, 3, stamp, msg.header.frame_id);
  }
  // Normals are made exactly while wanted (detectAndBuild switches keep_normals).
  HFSD_FUZZ_REQUIRE(detector.params().keep_normals == want.normals);
  HFSD_FUZZ_REQUIRE(!out.normals == !(want.normals && !r.normals.empty()));
  if (out.normals) {
    checkImage(*out.normals, r.normals, sensor_msgs::image_encodings::TYPE_32FC3, 12, stamp, s.target_frame);
  }

  HFSD_FUZZ_REQUIRE(!out.grid == !(want.grid && target_to_grid));
  if (out.grid) {
    const auto& g = *out.grid;
    HFSD_FUZZ_REQUIRE(g.header.stamp == stamp &&
                      g.header.frame_id == (s.grid_frame.empty() ? s.target_frame : s.grid_frame));
    HFSD_FUZZ_REQUIRE(g.info.width > 0 && g.data.size() == std::size_t{g.info.width} * g.info.height);
    for (const std::int8_t c : g.data) HFSD_FUZZ_REQUIRE(c == -1 || (c >= 0 && c <= 100));
  }

  HFSD_FUZZ_REQUIRE(!out.drop_edges == !(want.drop_edges && target_to_grid));
  if (out.drop_edges) {
    const auto& e = *out.drop_edges;
    HFSD_FUZZ_REQUIRE(e.header.stamp == stamp && e.header.frame_id == s.target_frame && e.height == 1);
    HFSD_FUZZ_REQUIRE(e.point_step == 16 && e.data.size() == std::size_t{e.width} * 16);
    for (std::size_t i = 0; i < e.data.size(); i += 4) {
      float v;
      std::memcpy(&v, e.data.data() + i, 4);
      HFSD_FUZZ_REQUIRE(std::isfinite(v));
    }
  }

  // ground_indices / obstacle_indices: the input's header, ascending indices of the points of
  // their class, as many as it has.
  HFSD_FUZZ_REQUIRE(!out.ground_indices == !want.ground_indices && !out.obstacle_indices == !want.obstacle_indices);
  for (const auto& [indices, label, count] : {std::tuple{out.ground_indices.get(), hfsd::kGround, n_ground},
                                              std::tuple{out.obstacle_indices.get(), hfsd::kObstacle, n_obstacle}}) {
    if (!indices) continue;
    HFSD_FUZZ_REQUIRE(indices->header.stamp == stamp && indices->header.frame_id == msg.header.frame_id &&
                      indices->header.seq == msg.header.seq);
    HFSD_FUZZ_REQUIRE(indices->indices.size() == count);
    std::int64_t previous = -1;
    for (const std::int32_t i : indices->indices) {
      HFSD_FUZZ_REQUIRE(i > previous && static_cast<std::size_t>(i) < r.point_labels.size());
      HFSD_FUZZ_REQUIRE(hfsd_fuzz::inOutput(r.point_labels[static_cast<std::size_t>(i)], label));
      previous = i;
    }
  }

  HFSD_FUZZ_REQUIRE(!out.markers == !want.markers && !out.clusters_cloud == !want.clusters_cloud);
  const hfsd::ClusterResult& clusters = builders.clusters.result();
  if (out.markers) {
    for (const auto& m : out.markers->markers) HFSD_FUZZ_REQUIRE(m.header.frame_id == s.target_frame);
  }
  if (out.clusters_cloud) {
    const PointCloud2& c = *out.clusters_cloud;
    HFSD_FUZZ_REQUIRE(clusters.point_cluster.size() == view.size());
    std::size_t members = 0;
    for (const std::int32_t id : clusters.point_cluster) {
      HFSD_FUZZ_REQUIRE(id >= -1 && id < static_cast<std::int32_t>(clusters.clusters.size()));
      members += id >= 0;
    }
    HFSD_FUZZ_REQUIRE(c.header.frame_id == cloud_frame && c.header.stamp == stamp);
    HFSD_FUZZ_REQUIRE(c.height == 1 && c.width == members && c.is_dense);
    HFSD_FUZZ_REQUIRE(!c.fields.empty() && c.fields.back().name == "cluster" &&
                      c.fields.back().offset >= msg.point_step && c.fields.back().offset + 4 == c.point_step);
    HFSD_FUZZ_REQUIRE(c.row_step == c.width * c.point_step && c.data.size() == c.row_step);
    // Every member carries its cluster id, in cloud order.
    std::size_t k = 0;
    for (const std::int32_t id : clusters.point_cluster) {
      if (id < 0) continue;
      std::uint32_t written = 0;
      std::memcpy(&written, c.data.data() + k * c.point_step + c.fields.back().offset, 4);
      HFSD_FUZZ_REQUIRE(written == static_cast<std::uint32_t>(id));
      ++k;
    }
  }
  return 0;
}
