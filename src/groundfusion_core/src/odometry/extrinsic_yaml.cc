#include <yaml-cpp/yaml.h>

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/io/atomic_file.h"
#include "groundfusion_core/odometry/camera_odometry.h"

namespace groundfusion {

namespace {
[[noreturn]] void fail(const std::string& path, const std::string& key, const std::string& what) {
  throw std::runtime_error(path + ": key '" + key + "': " + what);
}

std::vector<double> readVector(const YAML::Node& root, const std::string& path, const std::string& key,
                               size_t n) {
  const YAML::Node node = root[key];
  if (!node) fail(path, key, "missing (expected a list of " + std::to_string(n) + " numbers)");
  if (!node.IsSequence() || node.size() != n) {
    fail(path, key, "expected a list of " + std::to_string(n) + " numbers");
  }
  std::vector<double> v;
  for (const auto& e : node) {
    double x;
    try {
      x = e.as<double>();
    } catch (const YAML::Exception&) {
      fail(path, key, "expected numbers, got '" + e.as<std::string>("?") + "'");
    }
    if (!std::isfinite(x)) fail(path, key, "values must be finite");
    v.push_back(x);
  }
  return v;
}
}  // namespace

Extrinsic readExtrinsicYaml(const std::string& path, const std::string& block) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(path + ": cannot open the extrinsic file");
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ": not valid YAML (" + e.msg + ", line " +
                             std::to_string(e.mark.line + 1) + ")");
  }
  if (!root.IsMap()) throw std::runtime_error(path + ": expected a YAML mapping");
  if (!block.empty() && (!root[block] || !root[block].IsMap())) {
    fail(path, block, "missing (expected a mapping)");
  }
  const YAML::Node node = block.empty() ? root : root[block];
  Extrinsic ex;
  if (node["parent_frame"]) ex.parent_frame = node["parent_frame"].as<std::string>();
  if (node["child_frame"]) ex.child_frame = node["child_frame"].as<std::string>();
  if (node["source"]) ex.source = node["source"].as<std::string>();
  const auto t = readVector(node, path, "translation_m", 3);
  const std::string rot_key = node["quaternion_xyzw"] && !node["rotation_xyzw"] ? "quaternion_xyzw"
                                                                               : "rotation_xyzw";
  const auto q = readVector(node, path, rot_key, 4);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(norm - 1.0) > 1e-3) {
    fail(path, rot_key, "quaternion norm is " + std::to_string(norm) + " (expected 1)");
  }
  ex.T_parent_child = SE3(Eigen::Quaterniond(q[3], q[0], q[1], q[2]), Eigen::Vector3d(t[0], t[1], t[2]));
  return ex;
}

Extrinsic readExtrinsicSpec(const std::string& spec) {
  const size_t colon = spec.rfind(':');
  if (colon == std::string::npos) return readExtrinsicYaml(spec);
  return readExtrinsicYaml(spec.substr(0, colon), spec.substr(colon + 1));
}

void writeExtrinsicYaml(const std::string& path, const Extrinsic& ex) {
  std::ostringstream os;
  os << std::setprecision(12);
  const Eigen::Quaterniond q = ex.T_parent_child.quaternion();
  const Eigen::Vector3d& t = ex.T_parent_child.translation();
  os << "# Camera-to-base extrinsic T_B_C: the camera optical frame in the base frame.\n";
  os << "parent_frame: " << ex.parent_frame << "\n";
  os << "child_frame: " << ex.child_frame << "\n";
  os << "translation_m: [" << t.x() << ", " << t.y() << ", " << t.z() << "]\n";
  os << "rotation_xyzw: [" << q.x() << ", " << q.y() << ", " << q.z() << ", " << q.w() << "]\n";
  if (!ex.source.empty()) os << "source: \"" << ex.source << "\"\n";
  os << ex.extra_yaml;
  if (!ex.extra_yaml.empty() && ex.extra_yaml.back() != '\n') os << "\n";
  writeFileAtomically(path, os.str());
}

}  // namespace groundfusion
