// The base path and camera mount the system-level tests drive through the
// synthetic room (synthetic_scene.h): the base drives forward at 0.3 m/s and
// yaws gently; the camera looks straight ahead from 1.0 m above it.
#pragma once

#include <cmath>

#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {
namespace test {

// Camera optical frame in the base (z forward = base x, x right = -base y,
// y down = -base z), 0.1 m ahead of the base centre and 1.0 m up.
inline SE3 extrinsic() {
  Eigen::Matrix3d R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return SE3(R, Eigen::Vector3d(0.1, 0.0, 1.0));
}

// The base in the odom frame at time t (s).
inline SE3 basePose(double t) { return SE3::fromXYYaw(0.3 * t, 0.02 * t, 0.25 * std::sin(t)); }

// The true camera pose in the world of the first camera frame.
inline SE3 groundTruthCamera(double t) {
  const SE3 T_B_C = extrinsic();
  return T_B_C.inverse() * basePose(0.0).inverse() * basePose(t) * T_B_C;
}

}  // namespace test
}  // namespace groundfusion
