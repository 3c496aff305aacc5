// Internal: typed, validated access to YAML nodes with ConfigError messages
// that name the file, the dotted key path and what was expected. Every reader
// also records which keys it consumed so that unknown (misspelt) keys are
// reported instead of silently ignored.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <set>
#include <string>
#include <vector>

#include "groundfusion_sim/config_error.h"

namespace groundfusion {
namespace sim {
namespace yaml {

/// Renders a node compactly for "got ..." in error messages.
std::string describe(const YAML::Node& node);

/// A map node being read. Keys read through it are remembered; finish()
/// throws for any key that was not read.
class MapReader {
 public:
  MapReader(const YAML::Node& node, const std::string& file, const std::string& key);

  bool has(const std::string& k) const;
  YAML::Node node(const std::string& k);  // marks k used (may be undefined)
  std::string path(const std::string& k) const;
  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }

  double number(const std::string& k);
  double number(const std::string& k, double def);
  double positive(const std::string& k);
  double positive(const std::string& k, double def);
  double nonNegative(const std::string& k, double def);
  double inRange(const std::string& k, double def, double lo, double hi);
  int integer(const std::string& k, int def, int lo, int hi);
  bool boolean(const std::string& k, bool def);
  std::string string(const std::string& k);
  std::string string(const std::string& k, const std::string& def);
  std::string oneOf(const std::string& k, const std::string& def,
                    const std::vector<std::string>& choices);
  /// A fixed-length list of numbers; `positive` requires every entry > 0.
  std::vector<double> numbers(const std::string& k, size_t n, bool positive = false);
  std::vector<double> numbers(const std::string& k, const std::vector<double>& def,
                              bool positive = false);
  Eigen::Vector2d vec2(const std::string& k);
  Eigen::Vector2d vec2(const std::string& k, const Eigen::Vector2d& def, bool positive = false);
  Eigen::Vector3d vec3(const std::string& k);
  Eigen::Vector3d vec3(const std::string& k, const Eigen::Vector3d& def, bool positive = false);
  Eigen::Vector3f color(const std::string& k, const Eigen::Vector3f& def);
  /// Angle written in degrees under k (e.g. "yaw_deg"), returned in radians.
  double degrees(const std::string& k, double def_rad);

  /// Throws for keys that were not read.
  void finish() const;

 private:
  YAML::Node node_;
  std::string file_;
  std::string key_;
  mutable std::set<std::string> used_;
};

/// Requires a sequence (empty if absent); returns it.
YAML::Node sequence(const YAML::Node& node, const std::string& file, const std::string& key);
/// key[i] path helper.
inline std::string indexed(const std::string& key, size_t i) {
  return key + "[" + std::to_string(i) + "]";
}
/// Converts a scalar to double or throws.
double scalarNumber(const YAML::Node& node, const std::string& file, const std::string& key);

}  // namespace yaml
}  // namespace sim
}  // namespace groundfusion
