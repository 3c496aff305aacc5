#include "yaml_util.h"

#include <cmath>
#include <sstream>

namespace groundfusion {
namespace sim {
namespace yaml {

std::string describe(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  YAML::Emitter out;
  out << YAML::Flow << node;
  std::string s = out.c_str();
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  if (node.IsMap()) return "a map " + s;
  if (node.IsSequence()) return "a list " + s;
  return "'" + s + "'";
}

double scalarNumber(const YAML::Node& node, const std::string& file, const std::string& key) {
  if (!node.IsDefined() || node.IsNull()) throw ConfigError(file, key, "a number", "nothing");
  if (!node.IsScalar()) throw ConfigError(file, key, "a number", describe(node));
  const std::string s = node.Scalar();
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end == s.c_str() || *end != '\0' || !std::isfinite(v)) {
    throw ConfigError(file, key, "a number", describe(node));
  }
  return v;
}

MapReader::MapReader(const YAML::Node& node, const std::string& file, const std::string& key)
    : node_(node), file_(file), key_(key) {
  if (!node.IsDefined() || node.IsNull()) {
    node_ = YAML::Node(YAML::NodeType::Map);
  } else if (!node.IsMap()) {
    throw ConfigError(file, key, "a map of keys", describe(node));
  }
}

std::string MapReader::path(const std::string& k) const {
  return key_.empty() ? k : key_ + "." + k;
}

bool MapReader::has(const std::string& k) const {
  const YAML::Node n = node_[k];
  return n.IsDefined() && !n.IsNull();
}

YAML::Node MapReader::node(const std::string& k) {
  used_.insert(k);
  return node_[k];
}

double MapReader::number(const std::string& k) {
  if (!has(k)) throw ConfigError(file_, path(k), "a number (required key is missing)");
  return scalarNumber(node(k), file_, path(k));
}

double MapReader::number(const std::string& k, double def) {
  if (!has(k)) {
    used_.insert(k);
    return def;
  }
  return number(k);
}

double MapReader::positive(const std::string& k) {
  if (!has(k)) throw ConfigError(file_, path(k), "a positive number (required key is missing)");
  const double v = number(k);
  if (!(v > 0.0)) throw ConfigError(file_, path(k), "a positive number", describe(node_[k]));
  return v;
}

double MapReader::positive(const std::string& k, double def) {
  if (!has(k)) {
    used_.insert(k);
    return def;
  }
  return positive(k);
}

double MapReader::nonNegative(const std::string& k, double def) {
  const double v = number(k, def);
  if (v < 0.0) throw ConfigError(file_, path(k), "a number >= 0", describe(node_[k]));
  return v;
}

double MapReader::inRange(const std::string& k, double def, double lo, double hi) {
  const double v = number(k, def);
  if (v < lo || v > hi) {
    std::ostringstream e;
    e << "a number in [" << lo << ", " << hi << "]";
    throw ConfigError(file_, path(k), e.str(), describe(node_[k]));
  }
  return v;
}

int MapReader::integer(const std::string& k, int def, int lo, int hi) {
  if (!has(k)) {
    used_.insert(k);
    return def;
  }
  const double v = number(k);
  std::ostringstream e;
  e << "an integer in [" << lo << ", " << hi << "]";
  if (v != std::floor(v) || v < lo || v > hi) {
    throw ConfigError(file_, path(k), e.str(), describe(node_[k]));
  }
  return static_cast<int>(v);
}

bool MapReader::boolean(const std::string& k, bool def) {
  if (!has(k)) {
    used_.insert(k);
    return def;
  }
  const YAML::Node n = node(k);
  if (n.IsScalar()) {
    const std::string s = n.Scalar();
    if (s == "true" || s == "True" || s == "yes" || s == "on") return true;
    if (s == "false" || s == "False" || s == "no" || s == "off") return false;
  }
  throw ConfigError(file_, path(k), "true or false", describe(n));
}

std::string MapReader::string(const std::string& k) {
  if (!has(k)) throw ConfigError(file_, path(k), "a string (required key is missing)");
  const YAML::Node n = node(k);
  if (!n.IsScalar()) throw ConfigError(file_, path(k), "a string", describe(n));
  return n.Scalar();
}

std::string MapReader::string(const std::string& k, const std::string& def) {
  if (!has(k)) {
    used_.insert(k);
    return def;
  }
  return string(k);
}

std::string MapReader::oneOf(const std::string& k, const std::string& def,
                             const std::vector<std::string>& choices) {
  const std::string v = string(k, def);
  for (const auto& c : choices) {
    if (c == v) return v;
  }
  std::string e = "one of";
  for (size_t i = 0; i < choices.size(); ++i) e += (i ? ", " : " ") + choices[i];
  throw ConfigError(file_, path(k), e, "'" + v + "'");
}

std::vector<double> MapReader::numbers(const std::string& k, size_t n, bool positive) {
  std::ostringstream e;
  e << n << (positive ? " positive numbers" : " numbers") << " in a list";
  if (!has(k)) throw ConfigError(file_, path(k), e.str() + " (required key is missing)");
  const YAML::Node l = node(k);
  if (!l.IsSequence() || l.size() != n) throw ConfigError(file_, path(k), e.str(), describe(l));
  std::vector<double> v(n);
  for (size_t i = 0; i < n; ++i) {
    if (!l[i].IsScalar()) throw ConfigError(file_, path(k), e.str(), describe(l));
    v[i] = scalarNumber(l[i], file_, indexed(path(k), i));
    if (positive && !(v[i] > 0.0)) throw ConfigError(file_, path(k), e.str(), describe(l));
  }
  return v;
}

std::vector<double> MapReader::numbers(const std::string& k, const std::vector<double>& def,
                                       bool positive) {
  if (!has(k)) {
    used_.insert(k);
    return def;
  }
  return numbers(k, def.size(), positive);
}

Eigen::Vector2d MapReader::vec2(const std::string& k) {
  const auto v = numbers(k, 2);
  return Eigen::Vector2d(v[0], v[1]);
}
Eigen::Vector2d MapReader::vec2(const std::string& k, const Eigen::Vector2d& def, bool positive) {
  const auto v = numbers(k, {def.x(), def.y()}, positive);
  return Eigen::Vector2d(v[0], v[1]);
}
Eigen::Vector3d MapReader::vec3(const std::string& k) {
  const auto v = numbers(k, 3);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}
Eigen::Vector3d MapReader::vec3(const std::string& k, const Eigen::Vector3d& def, bool positive) {
  const auto v = numbers(k, {def.x(), def.y(), def.z()}, positive);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Eigen::Vector3f MapReader::color(const std::string& k, const Eigen::Vector3f& def) {
  const auto v = numbers(k, {def.x(), def.y(), def.z()});
  for (double c : v) {
    if (c < 0.0 || c > 1.0) {
      throw ConfigError(file_, path(k), "an RGB colour [r, g, b] with entries in [0, 1]",
                        describe(node_[k]));
    }
  }
  return Eigen::Vector3f(v[0], v[1], v[2]);
}

double MapReader::degrees(const std::string& k, double def_rad) {
  return number(k, def_rad * 180.0 / M_PI) * M_PI / 180.0;
}

void MapReader::finish() const {
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string k = it->first.as<std::string>();
    if (!used_.count(k)) {
      std::string known;
      for (const auto& u : used_) known += (known.empty() ? "" : ", ") + u;
      throw ConfigError(file_, path(k), "a known key (" + known + ")", "unknown key '" + k + "'");
    }
  }
}

YAML::Node sequence(const YAML::Node& node, const std::string& file, const std::string& key) {
  if (!node.IsDefined() || node.IsNull()) return YAML::Node(YAML::NodeType::Sequence);
  if (!node.IsSequence()) throw ConfigError(file, key, "a list", describe(node));
  return node;
}

}  // namespace yaml
}  // namespace sim
}  // namespace groundfusion
