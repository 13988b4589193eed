// ros_conversion::splitByLabel on its own: the dense ground / obstacles clouds hold exactly the
// input's member points, in cloud order, every byte but x/y/z copied, x/y/z mapped to the
// output frame by the float map (r0 . p + t0, ...: products and sums in that order), for the
// point sizes the vector path takes (16, 32, 48 bytes) and those it leaves to the scalar loop,
// runs of every length (the vector path maps eight points at a time).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>

#include "hfsd/free_space_detector.hpp"
#include "ros/cloud_conversion.hpp"

namespace {

using sensor_msgs::PointCloud2;
using sensor_msgs::PointField;

// A cloud of `width` x `height` points of `step` bytes: float32 x, y, z at `x_offset`, every
// other byte a pattern of its own, so a byte copied from the wrong place shows.
PointCloud2 patternCloud(std::uint32_t width, std::uint32_t height, std::uint32_t step, std::uint32_t x_offset,
                         std::mt19937& rng) {
  PointCloud2 c;
  c.width = width;
  c.height = height;
  c.point_step = step;
  c.row_step = width * step;
  c.is_dense = true;
  for (const char* name : {"x", "y", "z"}) {
    PointField f;
    f.name = name;
    f.offset = x_offset + 4U * static_cast<std::uint32_t>(c.fields.size());
    f.datatype = PointField::FLOAT32;
    f.count = 1;
    c.fields.push_back(f);
  }
  c.data.resize(static_cast<std::size_t>(c.row_step) * height);
  for (std::size_t i = 0; i < c.data.size(); ++i) c.data[i] = static_cast<std::uint8_t>(i * 7 + 3);
  std::uniform_real_distribution<float> coord(-40.0F, 40.0F);
  for (std::size_t p = 0; p < static_cast<std::size_t>(width) * height; ++p) {
    const float v[3] = {coord(rng), coord(rng), coord(rng) * 0.1F};
    std::memcpy(c.data.data() + p * step + x_offset, v, sizeof v);
  }
  return c;
}

// Labels in runs of random length 1-20 (ground, obstacle, invalid).
std::vector<std::uint8_t> runLabels(std::size_t n, std::mt19937& rng) {
  std::vector<std::uint8_t> lab;
  std::uniform_int_distribution<int> len(1, 20), cls(0, 2);
  const std::uint8_t classes[3] = {hfsd::kGround, hfsd::kObstacle, hfsd::kInvalid};
  while (lab.size() < n) {
    const std::uint8_t l = classes[cls(rng)];
    for (int k = len(rng); k > 0 && lab.size() < n; --k) lab.push_back(l);
  }
  return lab;
}

TEST(SplitByLabel, DenseOutputsAreTheMembersMappedByTheFloatMap) {
  std::mt19937 rng(7);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, -0.4, 1.0).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.7, -1.25, 1.73);
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  // {point_step, x offset}: 16, 32, 48 with x first (the vector path), x not first with its 16
  // bytes inside the point, and 12 / 20 bytes (the scalar loop).
  const std::uint32_t layouts[][2] = {{16, 0}, {32, 0}, {48, 0}, {48, 16}, {12, 0}, {20, 4}, {32, 20}};
  for (const auto& layout : layouts) {
    for (const std::uint32_t width : {1U, 7U, 8U, 9U, 131U}) {
      SCOPED_TRACE("point_step " + std::to_string(layout[0]) + ", x at " + std::to_string(layout[1]) + ", width " +
                   std::to_string(width));
      const std::uint32_t height = 5;
      const PointCloud2 in = patternCloud(width, height, layout[0], layout[1], rng);
      const hfsd::CloudView view = hfsd::ros_conversion::viewOf(in);
      const std::vector<std::uint8_t> labels = runLabels(view.size(), rng);
      hfsd::ros_conversion::OutputOptions o;
      o.organized = false;
      o.frame_id = "base_link";
      o.sensor_to_output = T;
      PointCloud2 ground, obstacles;
      hfsd::ros_conversion::splitByLabel(in, view, labels, o, &ground, &obstacles);
      EXPECT_EQ(ground.header.frame_id, "base_link");
      for (const auto& [cls, out] :
           {std::pair<std::uint8_t, const PointCloud2*>{hfsd::kGround, &ground}, {hfsd::kObstacle, &obstacles}}) {
        std::size_t k = 0;  // the next output point
        for (std::size_t i = 0; i < labels.size(); ++i) {
          if (labels[i] != cls) continue;
          ASSERT_LT(k, out->width) << "more members than output points";
          const std::uint8_t* src = in.data.data() + i * layout[0];
          const std::uint8_t* dst = out->data.data() + k * layout[0];
          for (std::uint32_t b = 0; b < layout[0]; ++b) {
            if (b >= layout[1] && b < layout[1] + 12) continue;
            ASSERT_EQ(dst[b], src[b]) << "byte " << b << " of input point " << i;
          }
          float p[3], q[3];
          std::memcpy(p, src + layout[1], sizeof p);
          std::memcpy(q, dst + layout[1], sizeof q);
          for (int a = 0; a < 3; ++a) {
            const float want = R(a, 0) * p[0] + R(a, 1) * p[1] + R(a, 2) * p[2] + t[a];
            ASSERT_EQ(q[a], want) << "axis " << a << " of input point " << i;
          }
          ++k;
        }
        EXPECT_EQ(k, out->width) << "fewer members than output points";
        EXPECT_EQ(out->height, 1U);
      }
      // With the identity the points are their bytes.
      o.sensor_to_output = Eigen::Isometry3d::Identity();
      hfsd::ros_conversion::splitByLabel(in, view, labels, o, &ground, nullptr);
      std::size_t k = 0;
      for (std::size_t i = 0; i < labels.size(); ++i) {
        if (labels[i] != hfsd::kGround) continue;
        ASSERT_EQ(std::memcmp(ground.data.data() + k * layout[0], in.data.data() + i * layout[0], layout[0]), 0)
            << "input point " << i;
        ++k;
      }
      EXPECT_EQ(k, ground.width);
    }
  }
}

// The three outputs by surface: `ground` holds kGround and kTerrain, `drivable` kGround alone,
// `obstacles` kObstacle; dense (members in cloud order, their bytes) and organized (every
// point, non-members NaN, members mapped to the output frame).
TEST(SplitByLabel, GroundHoldsBothSurfacesDrivableThePavedOne) {
  std::mt19937 rng(11);
  const PointCloud2 in = patternCloud(64, 4, 16, 0, rng);
  const hfsd::CloudView view = hfsd::ros_conversion::viewOf(in);
  std::vector<std::uint8_t> labels(view.size());
  const std::uint8_t classes[4] = {hfsd::kInvalid, hfsd::kGround, hfsd::kObstacle, hfsd::kTerrain};
  for (std::size_t i = 0; i < labels.size(); ++i) labels[i] = classes[(i / 3 + i % 5) % 4];
  const auto members = [&](std::uint8_t a, std::uint8_t b) {
    std::vector<std::size_t> m;
    for (std::size_t i = 0; i < labels.size(); ++i) {
      if (labels[i] == a || labels[i] == b) m.push_back(i);
    }
    return m;
  };
  const std::vector<std::size_t> want[3] = {members(hfsd::kGround, hfsd::kTerrain), members(hfsd::kObstacle, 255),
                                            members(hfsd::kGround, 255)};
  hfsd::ros_conversion::OutputOptions o;
  PointCloud2 out[3];
  hfsd::ros_conversion::splitByLabel(in, view, labels, o, &out[0], &out[1], &out[2]);
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE("output " + std::to_string(k));
    ASSERT_EQ(out[k].width, want[k].size());
    for (std::size_t j = 0; j < want[k].size(); ++j) {
      ASSERT_EQ(std::memcmp(out[k].data.data() + j * 16, in.data.data() + want[k][j] * 16, 16), 0) << "member " << j;
    }
  }
  // Organized, through a transform: members mapped, the others NaN.
  o.organized = true;
  o.sensor_to_output = Eigen::Isometry3d::Identity();
  o.sensor_to_output.translation() = Eigen::Vector3d(0.0, 0.0, 2.0);
  hfsd::ros_conversion::splitByLabel(in, view, labels, o, &out[0], &out[1], &out[2]);
  bool (*const in_output[3])(std::uint8_t) = {[](std::uint8_t l) { return hfsd::isGround(l); },
                                              [](std::uint8_t l) { return l == hfsd::kObstacle; },
                                              [](std::uint8_t l) { return l == hfsd::kGround; }};
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE("organized output " + std::to_string(k));
    ASSERT_EQ(out[k].width * out[k].height, labels.size());
    for (std::size_t i = 0; i < labels.size(); ++i) {
      float p[3], q[3];
      std::memcpy(p, in.data.data() + i * 16, sizeof p);
      std::memcpy(q, out[k].data.data() + i * 16, sizeof q);
      if (in_output[k](labels[i])) {
        ASSERT_FLOAT_EQ(q[2], p[2] + 2.0F) << "point " << i;
      } else {
        ASSERT_TRUE(std::isnan(q[0]) && std::isnan(q[2])) << "point " << i;
      }
    }
  }
}

// A "ring" field of any integer or float datatype reaches the view (row_source ring / auto);
// one with count != 1 or an unknown datatype is not used, and a message without one has none.
TEST(ViewOf, RingFieldOfAnyNumericTypeIsPickedUp) {
  std::mt19937 rng(3);
  for (const std::uint8_t type :
       {PointField::UINT8, PointField::UINT16, PointField::INT32, PointField::FLOAT32, PointField::FLOAT64}) {
    PointCloud2 c = patternCloud(10, 1, 32, 0, rng);
    EXPECT_FALSE(hfsd::ros_conversion::viewOf(c).ring.present);
    PointField f;
    f.name = "ring";
    f.offset = 16;
    f.datatype = type;
    f.count = 1;
    c.fields.push_back(f);
    const std::uint16_t ring = 7;
    const float fring = 7.0F;
    const double dring = 7.0;
    for (std::uint32_t i = 0; i < c.width; ++i) {
      std::uint8_t* pt = c.data.data() + i * c.point_step + 16;
      std::memset(pt, 0, 8);
      if (type == PointField::FLOAT32)
        std::memcpy(pt, &fring, 4);
      else if (type == PointField::FLOAT64)
        std::memcpy(pt, &dring, 8);
      else
        std::memcpy(pt, &ring, type == PointField::UINT8 ? 1 : 2);
    }
    const hfsd::CloudView v = hfsd::ros_conversion::viewOf(c);
    ASSERT_TRUE(v.ring.present) << int(type);
    EXPECT_EQ(v.ring.offset, 16U);
    EXPECT_EQ(hfsd::readFieldDouble(v.point(0, 3), v.ring), 7.0) << int(type);
    c.fields.back().count = 2;
    EXPECT_FALSE(hfsd::ros_conversion::viewOf(c).ring.present);
  }
}

}  // namespace
