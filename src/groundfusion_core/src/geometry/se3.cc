#include "groundfusion_core/geometry/se3.h"

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>
#include <string>

namespace groundfusion {

Eigen::Matrix3d hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d W;
  W << 0.0, -w.z(), w.y(),  //
      w.z(), 0.0, -w.x(),   //
      -w.y(), w.x(), 0.0;
  return W;
}

Eigen::Vector3d vee(const Eigen::Matrix3d& W) {
  return Eigen::Vector3d(0.5 * (W(2, 1) - W(1, 2)), 0.5 * (W(0, 2) - W(2, 0)),
                         0.5 * (W(1, 0) - W(0, 1)));
}

Eigen::Matrix3d so3Exp(const Eigen::Vector3d& w) {
  const double theta2 = w.squaredNorm();
  const Eigen::Matrix3d W = hat(w);
  double a, b;  // R = I + a W + b W^2
  if (theta2 < 1e-10) {
    a = 1.0 - theta2 / 6.0;
    b = 0.5 - theta2 / 24.0;
  } else {
    const double theta = std::sqrt(theta2);
    a = std::sin(theta) / theta;
    b = (1.0 - std::cos(theta)) / theta2;
  }
  return Eigen::Matrix3d::Identity() + a * W + b * W * W;
}

Eigen::Vector3d so3Log(const Eigen::Matrix3d& R) {
  // Via the unit quaternion (Eigen uses Shepperd's method, stable everywhere),
  // then the angle from atan2, which is well conditioned near 0 and near pi.
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double n = v.norm();
  if (n < 1e-8) {
    // theta ~ 2 n / w, series of 2 atan(n / w) / n.
    const double w = q.w();
    return (2.0 / w) * (1.0 - n * n / (3.0 * w * w)) * v;
  }
  const double theta = 2.0 * std::atan2(n, q.w());
  return (theta / n) * v;
}

Eigen::Matrix3d so3LeftJacobian(const Eigen::Vector3d& w) {
  const double theta2 = w.squaredNorm();
  const Eigen::Matrix3d W = hat(w);
  double a, b;  // J = I + a W + b W^2
  if (theta2 < 1e-10) {
    a = 0.5 - theta2 / 24.0;
    b = 1.0 / 6.0 - theta2 / 120.0;
  } else {
    const double theta = std::sqrt(theta2);
    a = (1.0 - std::cos(theta)) / theta2;
    b = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Eigen::Matrix3d::Identity() + a * W + b * W * W;
}

Eigen::Matrix3d so3LeftJacobianInverse(const Eigen::Vector3d& w) {
  const double theta2 = w.squaredNorm();
  const Eigen::Matrix3d W = hat(w);
  double c;  // J^-1 = I - W / 2 + c W^2
  if (theta2 < 1e-10) {
    c = 1.0 / 12.0 + theta2 / 720.0;
  } else {
    const double theta = std::sqrt(theta2);
    // 1/theta^2 - (1 + cos) / (2 theta sin) written with cot(theta/2), which
    // stays finite up to theta = pi.
    c = 1.0 / theta2 - 0.5 / (theta * std::tan(0.5 * theta));
  }
  return Eigen::Matrix3d::Identity() - 0.5 * W + c * W * W;
}

Eigen::Matrix3d orthonormalize(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0.0) U.col(2) = -U.col(2);
  return U * V.transpose();
}

SE3::SE3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) : R_(orthonormalize(R)), t_(t) {}

SE3::SE3(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) : t_(t) {
  const double n = q.norm();
  if (!(n > 1e-12) || !std::isfinite(n)) {
    throw std::invalid_argument("SE3: quaternion has zero or non-finite norm");
  }
  R_ = Eigen::Quaterniond(q.coeffs() / n).toRotationMatrix();
}

SE3 SE3::fromMatrix(const Eigen::Matrix4d& T) {
  if (!T.allFinite()) throw std::invalid_argument("SE3::fromMatrix: non-finite entries");
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
    throw std::invalid_argument("SE3::fromMatrix: last row is not (0 0 0 1)");
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
  if (err > 1e-3 || R.determinant() <= 0.0) {
    throw std::invalid_argument("SE3::fromMatrix: rotation block is not a rotation (|R^T R - I| = " +
                                std::to_string(err) + ")");
  }
  return SE3(R, T.topRightCorner<3, 1>());
}

SE3 SE3::exp(const Vector6d& xi) {
  const Eigen::Vector3d v = xi.head<3>();
  const Eigen::Vector3d w = xi.tail<3>();
  return SE3(so3Exp(w), so3LeftJacobian(w) * v, kNoCheck);
}

SE3 SE3::fromXYYaw(double x, double y, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  Eigen::Matrix3d R;
  R << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return SE3(R, Eigen::Vector3d(x, y, 0.0), kNoCheck);
}

Vector6d SE3::log() const {
  const Eigen::Vector3d w = so3Log(R_);
  Vector6d xi;
  xi.head<3>() = so3LeftJacobianInverse(w) * t_;
  xi.tail<3>() = w;
  return xi;
}

Eigen::Quaterniond SE3::quaternion() const {
  Eigen::Quaterniond q(R_);
  q.normalize();
  return q;
}

Eigen::Matrix4d SE3::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R_;
  T.topRightCorner<3, 1>() = t_;
  return T;
}

Eigen::Isometry3d SE3::isometry() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_;
  T.translation() = t_;
  return T;
}

Matrix6d SE3::adjoint() const {
  Matrix6d A = Matrix6d::Zero();
  A.topLeftCorner<3, 3>() = R_;
  A.topRightCorner<3, 3>() = hat(t_) * R_;
  A.bottomRightCorner<3, 3>() = R_;
  return A;
}

double SE3::angle() const { return so3Log(R_).norm(); }

SE3 interpolate(const SE3& a, const SE3& b, double alpha) {
  return a * SE3::exp(alpha * (a.inverse() * b).log());
}

double rotationDistance(const SE3& a, const SE3& b) { return (a.inverse() * b).angle(); }

double translationDistance(const SE3& a, const SE3& b) {
  return (a.translation() - b.translation()).norm();
}

}  // namespace groundfusion
