// Strict reading of ROS parameters onto config structs, shared by the
// groundfusion nodes (SLAM, calibration, patterns, simulator).
//
// get(name, field) leaves `field` (the struct's default: the one place a
// default is written) when the parameter is not set, and throws
// ParameterError naming it when its type is wrong (never silently ignored;
// ints are accepted for doubles). Every name asked for is recorded with the
// value in effect, for the start-up log, and so that unknown() can name the
// parameters set under the node's namespace that nothing reads (misspelt).
// Not thread-safe with respect to the parameter server: use it at start-up.
#pragma once

#include <ros/node_handle.h>

#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace groundfusion_ros {

class ParameterError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ParamReader {
 public:
  explicit ParamReader(const ros::NodeHandle& nh) : nh_(nh) {}

  void get(const std::string& name, std::string& out);
  void get(const std::string& name, bool& out);
  void get(const std::string& name, int& out);
  void get(const std::string& name, double& out);
  void get(const std::string& name, float& out);

  /// Runs `validate`; a std::exception it throws becomes a ParameterError
  /// that names the parameters `names` with their values in effect.
  void check(const std::vector<std::string>& names, const std::function<void()>& validate) const;
  /// Throws ParameterError "parameter ~name = value is invalid: why".
  [[noreturn]] void fail(const std::string& name, const std::string& why) const;

  /// The parameters asked for, with the values in effect, in the order asked.
  const std::vector<std::pair<std::string, std::string>>& effective() const { return effective_; }
  /// Parameters set directly under the node handle's namespace that were
  /// never asked for and are not in `also_known`, sorted.
  std::vector<std::string> unknown(const std::vector<std::string>& also_known = {}) const;

 private:
  void record(const std::string& name, const std::string& value);
  std::string valueOf(const std::string& name) const;

  const ros::NodeHandle& nh_;
  std::vector<std::pair<std::string, std::string>> effective_;
};

/// The start-up log of a node's parameters: "<title> effective parameters:"
/// and one "  key: value" line each.
std::string effectiveParametersText(const std::string& title,
                                    const std::vector<std::pair<std::string, std::string>>& effective);
/// The warning for a parameter set under `ns` that the node does not read.
std::string unknownParameterText(const std::string& ns, const std::string& name);

/// `name` if set (strictly typed, see ParamReader), else `def`.
template <typename T>
T param(const ros::NodeHandle& nh, const std::string& name, T def) {
  ParamReader(nh).get(name, def);
  return def;
}
inline std::string param(const ros::NodeHandle& nh, const std::string& name, const char* def) {
  return param<std::string>(nh, name, def);
}

}  // namespace groundfusion_ros
