// Helpers of the in-process rostests (test_nodelet, test_time_jump, test_soak): waiting
// without wall-clock assertions, the nodelet's diagnostics values, its log messages, the
// process's resident memory.
#pragma once

#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>

namespace hfsd_test {

/// Polls `done` until it holds or `seconds` (wall) passed; returns its last value.
inline bool waitFor(const std::function<bool()>& done, double seconds) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::ok() && ros::WallTime::now() < end) {
    if (done()) return true;
    ros::WallDuration(0.002).sleep();  // the poll's interval: the event, not the sleep, ends the wait
  }
  return done();
}

/// Sets private parameters of a nodelet before it is loaded (bools, ints, doubles, strings
/// by the look of the value).
inline void setParams(const std::string& name, const std::map<std::string, std::string>& params) {
  ros::param::del(name);  // nothing left over from an earlier run against the same master
  for (const auto& [k, v] : params) {
    if (v == "true" || v == "false") {
      ros::param::set(name + "/" + k, v == "true");
    } else if (!v.empty() && (std::isdigit(static_cast<unsigned char>(v[0])) || v[0] == '-')) {
      if (v.find('.') == std::string::npos) {
        ros::param::set(name + "/" + k, std::stoi(v));
      } else {
        ros::param::set(name + "/" + k, std::stod(v));
      }
    } else {
      ros::param::set(name + "/" + k, v);
    }
  }
}

/// Diagnostics values of the status whose name starts with `prefix`.
class DiagnosticsCatcher {
 public:
  DiagnosticsCatcher() {
    sub_ = ros::NodeHandle().subscribe<diagnostic_msgs::DiagnosticArray>(
        "/diagnostics", 20, [this](const diagnostic_msgs::DiagnosticArrayConstPtr& a) {
          std::lock_guard<std::mutex> l(mutex_);
          for (const auto& s : a->status) {
            std::map<std::string, std::string>& values = latest_[s.name];
            values.clear();  // one message's values together
            for (const auto& kv : s.values) values[kv.key] = kv.value;
          }
        });
  }
  /// Waits for `key` of status `name` to satisfy `pred`.
  bool waitValue(const std::string& name, const std::string& key, const std::function<bool(const std::string&)>& pred,
                 double seconds, std::string* value = nullptr) {
    return waitFor(
        [&] {
          std::lock_guard<std::mutex> l(mutex_);
          auto s = latest_.find(name);
          if (s == latest_.end()) return false;
          auto v = s->second.find(key);
          if (v == s->second.end()) return false;
          if (value) *value = v->second;
          return pred(v->second);
        },
        seconds);
  }
  /// Waits for the values of status `name` (one diagnostics message's, all keys at once) to
  /// satisfy `pred`; `values` gets the last seen ones.
  bool waitStatus(const std::string& name, const std::function<bool(const std::map<std::string, std::string>&)>& pred,
                  double seconds, std::map<std::string, std::string>* values = nullptr) {
    return waitFor(
        [&] {
          std::lock_guard<std::mutex> l(mutex_);
          auto s = latest_.find(name);
          if (s == latest_.end()) return false;
          if (values) *values = s->second;
          return pred(s->second);
        },
        seconds);
  }
  /// Waits for `key` of status `name` to read `expected`; `value` gets the last seen value.
  bool waitEquals(const std::string& name, const std::string& key, const std::string& expected, double seconds,
                  std::string* value = nullptr) {
    return waitValue(
        name, key, [&](const std::string& v) { return v == expected; }, seconds, value);
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::map<std::string, std::map<std::string, std::string>> latest_;
};

/// Log messages of this process (rosout), to check what the nodelet logged and how often.
class LogCatcher {
 public:
  LogCatcher() {
    sub_ =
        ros::NodeHandle().subscribe<rosgraph_msgs::Log>("/rosout", 1000, [this](const rosgraph_msgs::LogConstPtr& m) {
          std::lock_guard<std::mutex> l(mutex_);
          log_.push_back(*m);
        });
  }
  /// Messages at `level` (rosgraph_msgs::Log::ERROR, WARN, ...) that contain `text`.
  std::size_t count(std::uint8_t level, const std::string& text) {
    std::lock_guard<std::mutex> l(mutex_);
    std::size_t n = 0;
    for (const auto& m : log_) n += m.level == level && m.msg.find(text) != std::string::npos;
    return n;
  }
  bool waitFor(std::uint8_t level, const std::string& text, double seconds = 60.0) {
    return hfsd_test::waitFor([&] { return count(level, text) > 0; }, seconds);
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::vector<rosgraph_msgs::Log> log_;
};

/// Resident memory of this process in KiB (VmRSS of /proc/self/status), 0 if unknown.
inline long residentKiB() {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return 0;
  char line[256];
  long kib = 0;
  while (std::fgets(line, sizeof line, f)) {
    if (std::strncmp(line, "VmRSS:", 6) == 0) {
      kib = std::strtol(line + 6, nullptr, 10);
      break;
    }
  }
  std::fclose(f);
  return kib;
}

}  // namespace hfsd_test
