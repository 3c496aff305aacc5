#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/config/config_reader.h"
#include "groundfusion_core/io/atomic_file.h"
#include "groundfusion_core/odometry/camera_odometry.h"

namespace groundfusion {

Extrinsic readExtrinsicYaml(const std::string& path, const std::string& block) {
  ConfigReader root = ConfigReader::fromFile(path);
  if (!block.empty() && !root.has(block)) root.fail(block, "a mapping (the block is missing)");
  ConfigReader r = block.empty() ? root : root.section(block);
  Extrinsic ex;
  r.get("parent_frame", &ex.parent_frame);
  r.get("child_frame", &ex.child_frame);
  r.get("source", &ex.source);
  const std::vector<double> t = r.numbers("translation_m", 3);
  // The simulator's blocks spell the rotation quaternion_xyzw.
  const std::string rot_key =
      r.has("quaternion_xyzw") && !r.has("rotation_xyzw") ? "quaternion_xyzw" : "rotation_xyzw";
  const std::vector<double> q = r.numbers(rot_key, 4);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(norm - 1.0) > 1e-3) {
    r.fail(rot_key, "a unit quaternion", "norm " + std::to_string(norm));
  }
  // Other keys (the calibration's report, the other blocks) are not
  // interpreted, so finish() is not called.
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
