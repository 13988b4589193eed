#include "ros/nodelet_config.hpp"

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

}  // namespace hfsd
