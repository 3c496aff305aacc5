// Odometry into camera poses (DESIGN.md 2.2).
//
// The world frame W is the first camera frame. With base poses T_O_B(t) from
// odometry and the camera-to-base extrinsic T_B_C (the camera optical frame in
// base_footprint):
//     T_W_C(t) = T_B_C^-1 * T_O_B(t0)^-1 * T_O_B(t) * T_B_C
// and the frame-to-frame odometry motion in camera coordinates is
//     T_odo = T_W_C(t-1)^-1 * T_W_C(t) = T_B_C^-1 * T_O_B(t-1)^-1 T_O_B(t) * T_B_C.
// The paper writes the same as a rotation by the yaw angle about the base's z
// axis expressed in camera coordinates (Rodrigues) plus the moved camera centre.
// Plain value type; thread-safe for concurrent const use.
#pragma once

#include <string>

#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {

class CameraOdometry {
 public:
  explicit CameraOdometry(const SE3& T_B_C) : T_B_C_(T_B_C), T_C_B_(T_B_C.inverse()) {}

  /// Sets the base pose at t0, when the world (first camera) frame is defined.
  void setOrigin(const SE3& T_O_B0) {
    T_B0_O_ = T_O_B0.inverse();
    has_origin_ = true;
  }
  bool hasOrigin() const { return has_origin_; }

  /// T_W_C for a base pose T_O_B(t). Requires setOrigin().
  SE3 cameraPose(const SE3& T_O_B) const { return T_C_B_ * T_B0_O_ * T_O_B * T_B_C_; }

  /// The camera motion between two base poses, in camera coordinates.
  SE3 cameraMotion(const SE3& T_O_B_prev, const SE3& T_O_B_cur) const {
    return T_C_B_ * T_O_B_prev.inverse() * T_O_B_cur * T_B_C_;
  }

  /// The base pose T_O_B corresponding to a camera pose T_W_C (inverse of cameraPose()).
  SE3 basePose(const SE3& T_W_C) const { return T_B0_O_.inverse() * T_B_C_ * T_W_C * T_C_B_; }

  const SE3& cameraToBase() const { return T_B_C_; }

  /// The paper's form: camera rotation as a rotation by `dyaw` about the base's
  /// z axis expressed in camera coordinates, axis_C = R_C_B * e_z (Rodrigues).
  Eigen::Vector3d baseZAxisInCamera() const { return T_C_B_.rotation().col(2); }

 private:
  SE3 T_B_C_, T_C_B_;
  SE3 T_B0_O_;
  bool has_origin_ = false;
};

/// The camera-to-base extrinsic as stored in calibration/*.yaml:
///   parent_frame: base_footprint
///   child_frame: camera_rgb_optical_frame
///   translation_m: [x, y, z]                 # camera centre in the base frame
///   rotation_xyzw: [qx, qy, qz, qw]          # Hamilton, R_B_C
/// Optional: source, stamp, reprojection_error_px, notes (free text).
struct Extrinsic {
  std::string parent_frame = "base_footprint";
  std::string child_frame = "camera_rgb_optical_frame";
  SE3 T_parent_child;
  std::string source;  // who wrote it (calibration, simulator nominal mount, ...)
  /// Written after the pose keys verbatim (YAML lines, e.g. the calibration's
  /// residuals block); not read back.
  std::string extra_yaml;
};

/// Reads an extrinsic YAML; throws std::runtime_error naming the file and key.
/// With `block`, the keys are read from that mapping (e.g. the simulator's
/// extrinsics.yaml has `nominal_T_B_C:` and `true_T_B_C:` blocks, whose
/// rotation key is `quaternion_xyzw`; both spellings are accepted).
Extrinsic readExtrinsicYaml(const std::string& path, const std::string& block = "");
/// The same from "FILE" or "FILE:BLOCK" (the block after the last ':'), the
/// form the tools and nodes take on their command lines and parameters.
Extrinsic readExtrinsicSpec(const std::string& spec);
/// Writes it atomically (temp file + rename).
void writeExtrinsicYaml(const std::string& path, const Extrinsic& extrinsic);

}  // namespace groundfusion
