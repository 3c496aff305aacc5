// Least-squares alignment of point sets (Umeyama 1991, the closed form also
// used by evo and TUM's evaluate_ate.py): the similarity (s, R, t) minimising
// sum_i |target_i - (s R source_i + t)|^2, with s fixed to 1 for a rigid
// SE(3) alignment. Pure and thread-safe. Units: whatever the points are in
// (metres for trajectories); the scale is dimensionless.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {

/// p -> scale * R * p + t. With scale == 1 it is the rigid transform rigid().
struct Sim3Transform {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double scale = 1.0;

  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * (R * p) + t; }
  /// Applied to a pose T_A_X, giving T_B_X with a rescaled translation:
  /// rotation R * R_T, translation scale * R * t_T + t.
  SE3 apply(const SE3& T) const;
  /// The rotation and translation, ignoring the scale.
  SE3 rigid() const { return SE3(R, t); }
};

/// Umeyama alignment of `source` onto `target` (equal sizes, index-matched).
/// Throws std::invalid_argument if the sizes differ, there are fewer than 3
/// points, a point is not finite, or (with_scale) the source points all
/// coincide so that no scale can be estimated.
Sim3Transform umeyamaAlignment(const std::vector<Eigen::Vector3d>& source,
                               const std::vector<Eigen::Vector3d>& target, bool with_scale);

}  // namespace groundfusion
