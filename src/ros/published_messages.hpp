// For tests in the same process: the nodelet can keep the messages it handed to publish(), so
// a test can check that an in-process subscriber received those very objects (zero-copy), not
// copies. Off by default; when on, it keeps the newest message of each output alive.
#pragma once

#include <map>
#include <string>

#include <boost/shared_ptr.hpp>

namespace hfsd {

class PublishedMessages {
 public:
  virtual ~PublishedMessages() = default;
  /// Starts (or stops and forgets) keeping the messages handed to publish().
  virtual void keepPublished(bool keep) = 0;
  /// Output topic (e.g. "ground") -> the message last handed to publish() on it while kept.
  virtual std::map<std::string, boost::shared_ptr<const void>> lastPublished() const = 0;
};

}  // namespace hfsd
