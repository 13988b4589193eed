// OutputPublishers (nodelet_outputs.hpp). Apart from nodelet_outputs.cpp: the fuzz harnesses
// build the output messages without roscpp's publishers.
#include "ros/nodelet_outputs.hpp"

namespace hfsd {

WantedOutputs OutputPublishers::wanted() const {
  WantedOutputs w;
  forEachOutput([&](std::size_t k, const char*, auto, bool WantedOutputs::*wanted) {
    w.*wanted = publishers_[k].getNumSubscribers() > 0;
  });
  return w;
}

void OutputPublishers::publish(const Outputs& o) {
  if (keep_) {
    std::lock_guard<std::mutex> lock(kept_mutex_);
    forEachOutput([&](std::size_t, const char* topic, auto message, bool WantedOutputs::*) {
      if (o.*message) kept_[topic] = o.*message;
    });
  }
  forEachOutput([&](std::size_t k, const char*, auto message, bool WantedOutputs::*) {
    if (o.*message) publishers_[k].publish(o.*message);  // the shared pointer: zero-copy in-process
  });
}

void OutputPublishers::keepPublished(bool keep) {
  std::lock_guard<std::mutex> lock(kept_mutex_);
  keep_ = keep;
  if (!keep) kept_.clear();
}

std::map<std::string, boost::shared_ptr<const void>> OutputPublishers::lastPublished() const {
  std::lock_guard<std::mutex> lock(kept_mutex_);
  return kept_;
}

}  // namespace hfsd
