// libFuzzer harness over the ROS side of the input path, the way the nodelet runs it: a
// sensor_msgs/PointCloud2 with an arbitrary field list (names, offsets, datatypes, counts,
// duplicates), layout and data goes through checkCloudMsg/viewOf, the detector and
// splitByLabel (the output builder, which writes memory).
//
// Checks: checkCloudMsg and viewOf agree (same message, viewOf throws exactly then); an
// accepted message is a valid core view; the outputs have exactly the members' size and
// layout, and members are the input's bytes when no transform is applied.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <sensor_msgs/PointCloud2.h>

#include "fuzz_checks.hpp"
#include "fuzz_input.hpp"
#include "hfsd/free_space_detector.hpp"
#include "ros/cloud_conversion.hpp"

namespace {

using sensor_msgs::PointCloud2;

void checkOutput(const PointCloud2& in, const hfsd::CloudView& view, const std::vector<std::uint8_t>& labels,
                 std::uint8_t cls, const hfsd::ros_conversion::OutputOptions& o, const PointCloud2& out) {
  hfsd_fuzz::checkLabelCloud(in, view, labels, cls, o.organized, o.sensor_to_output.matrix().isIdentity(0.0), out);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hfsd_fuzz::Reader in(data, size);
  hfsd_fuzz::CloudMsgHeader h;
  h.visit(in);

  PointCloud2 msg;
  msg.header.frame_id = "sensor";
  const int n_fields = h.n_fields % (hfsd_fuzz::CloudMsgHeader::kSlots + 1);
  for (int k = 0; k < n_fields; ++k) {
    sensor_msgs::PointField f;
    f.name = hfsd_fuzz::CloudMsgHeader::kNames[h.fields[k].name % 8];
    f.offset = h.fields[k].offset;
    f.datatype = h.fields[k].datatype;
    f.count = h.fields[k].count;
    msg.fields.push_back(f);
  }
  msg.width = h.width;
  msg.height = h.height;
  msg.point_step = h.point_step;
  msg.row_step = h.row_step;
  msg.is_bigendian = h.is_bigendian;
  msg.data.assign(in.rest(), in.rest() + in.restSize());

  const std::string error = hfsd::ros_conversion::checkCloudMsg(msg);
  hfsd::CloudView view;
  try {
    view = hfsd::ros_conversion::viewOf(msg);
  } catch (const hfsd::InvalidInput& e) {
    HFSD_FUZZ_REQUIRE(!error.empty() && error == e.what());
    return 0;
  }
  HFSD_FUZZ_REQUIRE(error.empty());
  HFSD_FUZZ_REQUIRE(hfsd::checkCloud(view).empty());
  HFSD_FUZZ_REQUIRE(view.data == msg.data.data() && view.data_size == msg.data.size());

  // The pipeline on it, with a small spherical image so every input runs fast.
  hfsd::Params p;
  p.method = (h.flags & 4) ? hfsd::Method::Local : hfsd::Method::Paper;
  p.projection = (h.flags & 8) ? hfsd::ProjectionMode::Spherical : hfsd::ProjectionMode::Auto;
  p.sensor = {16, 128, 15.0F, -15.0F, {}};
  hfsd::FreeSpaceDetector detector(p);
  const hfsd::Result& result = detector.detect(view);  // a valid view: must not throw
  HFSD_FUZZ_REQUIRE(result.point_labels.size() == view.size());

  hfsd::ros_conversion::OutputOptions o;
  o.organized = (h.flags & 1) != 0;
  if (h.flags & 2) {
    o.sensor_to_output.translate(Eigen::Vector3d(0.5, -0.2, 1.8));
    o.sensor_to_output.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  }
  PointCloud2 ground, obstacles;
  if (h.flags & 16) {  // labels that do not match the cloud are refused, not read past their end
    std::vector<std::uint8_t> wrong(result.point_labels);
    wrong.push_back(hfsd::kGround);
    bool threw = false;
    try {
      hfsd::ros_conversion::splitByLabel(msg, view, wrong, o, &ground, &obstacles);
    } catch (const hfsd::InvalidInput&) {
      threw = true;
    }
    HFSD_FUZZ_REQUIRE(threw);
  }
  hfsd::ros_conversion::splitByLabel(msg, view, result.point_labels, o, &ground, &obstacles);
  checkOutput(msg, view, result.point_labels, hfsd::kGround, o, ground);
  checkOutput(msg, view, result.point_labels, hfsd::kObstacle, o, obstacles);
  return 0;
}
