#include "ros/nodelet_settings.hpp"

#include <cstdio>

#include <boost/any.hpp>
#include <xmlrpcpp/XmlRpcValue.h>

namespace hfsd {
namespace {

// A dynamic_reconfigure value as the table's text (doubles with 17 digits: read back exactly).
std::string textOf(const boost::any& v) {
  if (const double* d = boost::any_cast<double>(&v)) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", *d);
    return b;
  }
  if (const int* i = boost::any_cast<int>(&v)) return std::to_string(*i);
  if (const bool* b = boost::any_cast<bool>(&v)) return *b ? "true" : "false";
  if (const std::string* s = boost::any_cast<std::string>(&v)) return *s;
  throw InvalidInput("a dynamic_reconfigure value of an unexpected type");
}

}  // namespace

std::string stripSlash(const std::string& frame) {
  return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame;
}

ParamSet paramSetFrom(const HFSDConfig& config) {
  ParamSet set;
  for (const HFSDConfig::AbstractParamDescriptionConstPtr& d : HFSDConfig::__getParamDescriptions__()) {
    boost::any v;
    d->getValue(config, v);
    setParam(set, d->name, textOf(v));
  }
  set.wrapper.target_frame = stripSlash(set.wrapper.target_frame);
  set.wrapper.grid_frame = stripSlash(set.wrapper.grid_frame);
  const std::string problem = checkParamSet(set);
  if (!problem.empty()) throw InvalidInput(problem);
  return set;
}

Settings settingsFrom(const ParamSet& set) {
  Settings s;
  s.params = resolveSensor(set);
  s.params.keep_normals = false;  // switched on per cloud while someone subscribes to `normals`
  const WrapperParams& w = set.wrapper;
  s.target_frame = w.target_frame;
  s.output_in_sensor_frame = w.output_frame == "sensor";
  s.organized_output = w.organized_output;
  s.tf_timeout = w.tf_timeout;
  s.log_clouds = w.log_clouds;
  s.grid = set.grid;
  s.grid_frame = w.grid_frame;
  s.clusters = set.clusters;
  // What is in the way: the grid's height band (no ceiling or overhead beam is a cluster).
  s.clusters.min_height = s.grid.min_height;
  s.clusters.max_height = s.grid.max_height;
  return s;
}

Settings settingsFrom(const HFSDConfig& config) { return settingsFrom(paramSetFrom(config)); }

ParamSet readAtLoad(const ros::NodeHandle& nh, const std::vector<std::string>& names,
                    const std::function<void(const std::string&)>& error) {
  ParamSet set;
  for (const std::string& name : names) {
    XmlRpc::XmlRpcValue v;
    if (!nh.getParam(name, v)) continue;
    std::string text;
    switch (v.getType()) {
      case XmlRpc::XmlRpcValue::TypeInt: text = std::to_string(static_cast<int>(v)); break;
      case XmlRpc::XmlRpcValue::TypeDouble: text = textOf(static_cast<double>(v)); break;
      case XmlRpc::XmlRpcValue::TypeBoolean: text = static_cast<bool>(v) ? "true" : "false"; break;
      case XmlRpc::XmlRpcValue::TypeString: text = static_cast<std::string>(v); break;
      default: text = "(" + v.toXml() + ")"; break;
    }
    try {
      setParam(set, name, text);
    } catch (const InvalidInput& e) {
      error(std::string("refused parameter ") + e.what() + "; using the default " + getParam(set, name));
    }
  }
  return set;
}

std::string checkHeader(const std_msgs::Header& h) {
  if (stripSlash(h.frame_id).empty()) return "header.frame_id is empty: no sensor frame to transform from";
  if (h.stamp.isZero()) return "header.stamp is zero: no acquisition time to look the transform up at";
  return {};
}

}  // namespace hfsd
