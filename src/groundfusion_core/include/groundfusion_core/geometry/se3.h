// SO(3) and SE(3) on Eigen: exp/log maps, composition, inverse, geodesic
// interpolation, conversion to and from quaternions and 4x4 matrices.
//
// Conventions (used across the stack):
//  - A pose T_A_B maps coordinates in frame B into frame A: p_A = T_A_B * p_B.
//  - Twists are xi = (v, w): translation part first, rotation part second,
//    so that exp(xi) = [exp(w^)  J(w) v; 0 1].
//  - Quaternions are Hamilton, unit norm, stored (w, x, y, z) by Eigen.
//  - Units: metres and radians.
// All functions are pure and thread-safe.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace groundfusion {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// Skew-symmetric matrix with hat(a) * b == a.cross(b).
Eigen::Matrix3d hat(const Eigen::Vector3d& w);
/// Inverse of hat() (reads the off-diagonal entries of a skew matrix).
Eigen::Vector3d vee(const Eigen::Matrix3d& W);

/// Rodrigues' formula: rotation by |w| radians about w / |w|.
Eigen::Matrix3d so3Exp(const Eigen::Vector3d& w);
/// Rotation vector of R, with |result| in [0, pi]. Accurate near 0 and near pi.
Eigen::Vector3d so3Log(const Eigen::Matrix3d& R);
/// Left Jacobian of SO(3), J(w), and its inverse (used by the SE(3) maps).
Eigen::Matrix3d so3LeftJacobian(const Eigen::Vector3d& w);
Eigen::Matrix3d so3LeftJacobianInverse(const Eigen::Vector3d& w);
/// Projects a nearly orthonormal matrix onto SO(3) (closest in Frobenius norm).
Eigen::Matrix3d orthonormalize(const Eigen::Matrix3d& M);

/// A rigid transform. Rotation kept as a matrix (orthonormalised on every
/// construction from external data), translation as a vector.
class SE3 {
 public:
  SE3() : R_(Eigen::Matrix3d::Identity()), t_(Eigen::Vector3d::Zero()) {}
  SE3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);
  SE3(const Eigen::Quaterniond& q, const Eigen::Vector3d& t);

  static SE3 identity() { return SE3(); }
  /// From a 4x4 homogeneous matrix; throws std::invalid_argument if the last
  /// row is not (0 0 0 1) or the rotation block is far from orthonormal.
  static SE3 fromMatrix(const Eigen::Matrix4d& T);
  /// From a twist xi = (v, w).
  static SE3 exp(const Vector6d& xi);
  /// Planar pose of a ground robot: translation (x, y, 0), yaw about +z.
  static SE3 fromXYYaw(double x, double y, double yaw);
  static SE3 fromTranslation(const Eigen::Vector3d& t) {
    return SE3(Eigen::Matrix3d::Identity(), t);
  }

  /// Twist xi = (v, w) with exp(log(T)) == T and |w| <= pi.
  Vector6d log() const;
  SE3 inverse() const { return SE3(R_.transpose(), -(R_.transpose() * t_), kNoCheck); }
  SE3 operator*(const SE3& other) const {
    return SE3(R_ * other.R_, R_ * other.t_ + t_, kNoCheck);
  }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return R_ * p + t_; }

  const Eigen::Matrix3d& rotation() const { return R_; }
  const Eigen::Vector3d& translation() const { return t_; }
  Eigen::Quaterniond quaternion() const;
  Eigen::Matrix4d matrix() const;
  Eigen::Isometry3d isometry() const;
  /// 6x6 adjoint acting on twists ordered (v, w): Ad(T) xi = log(T exp(xi) T^-1).
  Matrix6d adjoint() const;

  /// Rotation angle in radians, in [0, pi].
  double angle() const;
  /// Re-orthonormalises the rotation (after many compositions).
  void normalize() { R_ = orthonormalize(R_); }

 private:
  struct NoCheck {};
  static constexpr NoCheck kNoCheck{};
  SE3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, NoCheck) : R_(R), t_(t) {}

  Eigen::Matrix3d R_;
  Eigen::Vector3d t_;
};

/// Geodesic interpolation on SE(3): a * exp(alpha * log(a^-1 * b)).
/// alpha = 0 gives a, alpha = 1 gives b; alpha outside [0, 1] extrapolates.
SE3 interpolate(const SE3& a, const SE3& b, double alpha);

/// Rotation angle (radians) and translation distance (metres) between two poses.
double rotationDistance(const SE3& a, const SE3& b);
double translationDistance(const SE3& a, const SE3& b);

}  // namespace groundfusion
