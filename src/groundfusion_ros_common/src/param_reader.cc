#include "groundfusion_ros_common/param_reader.h"

#include <algorithm>
#include <set>
#include <sstream>

namespace groundfusion_ros {

namespace {

std::string typeName(XmlRpc::XmlRpcValue::Type t) {
  switch (t) {
    case XmlRpc::XmlRpcValue::TypeBoolean: return "bool";
    case XmlRpc::XmlRpcValue::TypeInt: return "int";
    case XmlRpc::XmlRpcValue::TypeDouble: return "double";
    case XmlRpc::XmlRpcValue::TypeString: return "string";
    case XmlRpc::XmlRpcValue::TypeArray: return "list";
    case XmlRpc::XmlRpcValue::TypeStruct: return "dict";
    default: return "unknown";
  }
}

template <typename T>
std::string str(const T& v) {
  std::ostringstream os;
  os << std::boolalpha << v;
  return os.str();
}

bool fetch(const ros::NodeHandle& nh, const std::string& name, XmlRpc::XmlRpcValue& v) {
  return nh.hasParam(name) && nh.getParam(name, v);
}

[[noreturn]] void wrongType(const ros::NodeHandle& nh, const std::string& name, const XmlRpc::XmlRpcValue& v,
                            const std::string& expected) {
  throw ParameterError("parameter " + nh.resolveName(name) + " must be a " + expected + ", got a " +
                       typeName(v.getType()));
}

}  // namespace

void ParamReader::record(const std::string& name, const std::string& value) {
  for (auto& kv : effective_) {
    if (kv.first == name) {
      kv.second = value;
      return;
    }
  }
  effective_.emplace_back(name, value);
}

std::string ParamReader::valueOf(const std::string& name) const {
  for (const auto& kv : effective_) {
    if (kv.first == name) return kv.second;
  }
  return "(unset)";
}

void ParamReader::get(const std::string& name, std::string& out) {
  XmlRpc::XmlRpcValue v;
  if (fetch(nh_, name, v)) {
    if (v.getType() != XmlRpc::XmlRpcValue::TypeString) wrongType(nh_, name, v, "string");
    out = static_cast<std::string>(v);
  }
  record(name, out.empty() ? "''" : out);
}

void ParamReader::get(const std::string& name, bool& out) {
  XmlRpc::XmlRpcValue v;
  if (fetch(nh_, name, v)) {
    if (v.getType() != XmlRpc::XmlRpcValue::TypeBoolean) wrongType(nh_, name, v, "bool");
    out = static_cast<bool>(v);
  }
  record(name, str(out));
}

void ParamReader::get(const std::string& name, int& out) {
  XmlRpc::XmlRpcValue v;
  if (fetch(nh_, name, v)) {
    if (v.getType() != XmlRpc::XmlRpcValue::TypeInt) wrongType(nh_, name, v, "int");
    out = static_cast<int>(v);
  }
  record(name, str(out));
}

void ParamReader::get(const std::string& name, double& out) {
  XmlRpc::XmlRpcValue v;
  if (fetch(nh_, name, v)) {
    if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) {
      out = static_cast<int>(v);
    } else if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
      out = static_cast<double>(v);
    } else {
      wrongType(nh_, name, v, "double");
    }
  }
  record(name, str(out));
}

void ParamReader::get(const std::string& name, float& out) {
  double d = out;
  get(name, d);
  out = static_cast<float>(d);
}

void ParamReader::check(const std::vector<std::string>& names, const std::function<void()>& validate) const {
  try {
    validate();
  } catch (const ParameterError&) {
    throw;
  } catch (const std::exception& e) {
    std::string which;
    for (const std::string& n : names) which += (which.empty() ? "~" : ", ~") + n + " = " + valueOf(n);
    throw ParameterError("invalid parameter" + std::string(names.size() > 1 ? "s " : " ") + which + ": " +
                         e.what());
  }
}

void ParamReader::fail(const std::string& name, const std::string& why) const {
  throw ParameterError("parameter ~" + name + " = " + valueOf(name) + " is invalid: " + why);
}

std::vector<std::string> ParamReader::unknown(const std::vector<std::string>& also_known) const {
  std::vector<std::string> all;
  if (!nh_.getParamNames(all)) return {};
  const std::string prefix = nh_.getNamespace() == "/" ? "/" : nh_.getNamespace() + "/";
  std::set<std::string> known(also_known.begin(), also_known.end());
  for (const auto& kv : effective_) known.insert(kv.first);
  std::set<std::string> out;
  for (const std::string& full : all) {
    if (full.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rel = full.substr(prefix.size());
    const std::string top = rel.substr(0, rel.find('/'));
    if (!top.empty() && !known.count(top)) out.insert(top);
  }
  return {out.begin(), out.end()};
}

std::string effectiveParametersText(const std::string& title,
                                    const std::vector<std::pair<std::string, std::string>>& effective) {
  std::string text = title + " effective parameters:";
  for (const auto& [key, value] : effective) text += "\n  " + key + ": " + value;
  return text;
}

std::string unknownParameterText(const std::string& ns, const std::string& name) {
  return "parameter " + ns + "/" + name + " is not one of this node's (misspelt?); ignored";
}

}  // namespace groundfusion_ros
