// hfsd_label_view: a taller copy of an image for eyes (rviz): the label image of a 128 x 2048
// scan is a strip nobody can read when scaled into a panel. Subscribes `image`
// (sensor_msgs/Image, any encoding), publishes `image_tall`: every row repeated so that the
// image is at most ~max_aspect times wider than tall (nearest neighbour, header and encoding
// kept). Works only while someone subscribes to image_tall.
//
// Private parameters: max_aspect (width / height of the output, default 4; >= 1).
//
//   rosrun hfsd hfsd_label_view image:=labels_color
//
// Exit: 0 after a shutdown, 2 an unknown argument (usage).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include <boost/make_shared.hpp>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include "node_main.hpp"

namespace {

const char* const kUsage =
    "usage: hfsd_label_view [_max_aspect:=4] [image:=TOPIC] [image_tall:=TOPIC]\n"
    "Republishes `image` with its rows repeated so it is at most max_aspect times wider than tall.\n"
    "Exit: 0 after a shutdown, 2 an unknown argument.\n";

class LabelView {
 public:
  LabelView(ros::NodeHandle& nh, ros::NodeHandle& pnh) : nh_(nh) {
    pnh.param("max_aspect", max_aspect_, 4.0);
    if (!(max_aspect_ >= 1.0)) {
      ROS_WARN("hfsd_label_view: max_aspect %g is not >= 1, using 4", max_aspect_);
      max_aspect_ = 4.0;
    }
    pub_ = nh.advertise<sensor_msgs::Image>(
        "image_tall", 1, [this](const ros::SingleSubscriberPublisher&) { update(); },
        [this](const ros::SingleSubscriberPublisher&) { update(); });
  }

 private:
  /// Subscribes to the input only while the output has a subscriber.
  void update() {
    if (pub_.getNumSubscribers() > 0 && !sub_) {
      sub_ = nh_.subscribe("image", 1, &LabelView::imageCb, this);
    } else if (pub_.getNumSubscribers() == 0 && sub_) {
      sub_.shutdown();
    }
  }

  void imageCb(const sensor_msgs::ImageConstPtr& in) {
    if (in->height == 0 || in->width == 0 || in->step == 0 ||
        in->data.size() < static_cast<std::size_t>(in->step) * in->height) {
      ROS_ERROR_THROTTLE(5.0, "hfsd_label_view: image %u x %u, step %u, %zu bytes: not a whole image", in->width,
                         in->height, in->step, in->data.size());
      return;
    }
    const double aspect = static_cast<double>(in->width) / in->height;
    const auto k = static_cast<std::uint32_t>(std::clamp(std::ceil(aspect / max_aspect_), 1.0, 64.0));
    auto out = boost::make_shared<sensor_msgs::Image>();
    out->header = in->header;
    out->encoding = in->encoding;
    out->is_bigendian = in->is_bigendian;
    out->width = in->width;
    out->height = in->height * k;
    out->step = in->step;
    out->data.resize(static_cast<std::size_t>(out->step) * out->height);
    for (std::uint32_t r = 0; r < in->height; ++r) {
      const std::uint8_t* src = in->data.data() + static_cast<std::size_t>(r) * in->step;
      for (std::uint32_t j = 0; j < k; ++j) {
        std::memcpy(out->data.data() + (static_cast<std::size_t>(r) * k + j) * out->step, src, in->step);
      }
    }
    pub_.publish(out);
  }

  ros::NodeHandle nh_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
  double max_aspect_ = 4.0;
};

}  // namespace

int main(int argc, char** argv) {
  return hfsd::ros_node::nodeMain("hfsd_label_view", argc, argv, kUsage, [] {
    ros::NodeHandle nh, pnh("~");
    LabelView view(nh, pnh);
    ros::spin();
    return 0;
  });
}
