#include "groundfusion_core/geometry/se3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace groundfusion {
namespace {

constexpr double kPi = 3.14159265358979323846;

Vector6d randomTwist(std::mt19937& rng, double max_rot, double max_trans) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vector6d xi;
  for (int i = 0; i < 3; ++i) xi(i) = max_trans * u(rng);
  Eigen::Vector3d w(u(rng), u(rng), u(rng));
  w = w.normalized() * (max_rot * std::abs(u(rng)));
  xi.tail<3>() = w;
  return xi;
}

TEST(SO3Test, ExpMatchesAngleAxisClosedForm) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  for (double angle : {0.0, 1e-9, 1e-4, 0.3, 1.0, 2.5, kPi - 1e-6, kPi}) {
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    EXPECT_LT((so3Exp(angle * axis) - expected).norm(), 1e-12) << "angle " << angle;
  }
}

TEST(SO3Test, ExpAboutZIsYawRotation) {
  const double yaw = 0.7;
  Eigen::Matrix3d Rz;
  Rz << std::cos(yaw), -std::sin(yaw), 0, std::sin(yaw), std::cos(yaw), 0, 0, 0, 1;
  EXPECT_LT((so3Exp(Eigen::Vector3d(0, 0, yaw)) - Rz).norm(), 1e-14);
}

TEST(SO3Test, LogExpRoundTripRandom) {
  std::mt19937 rng(42);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d w = randomTwist(rng, kPi - 1e-3, 0.0).tail<3>();
    EXPECT_LT((so3Log(so3Exp(w)) - w).norm(), 1e-9) << w.transpose();
  }
}

TEST(SO3Test, LogSmallAngles) {
  for (double s : {1e-12, 1e-9, 1e-6, 1e-4}) {
    const Eigen::Vector3d w = s * Eigen::Vector3d(0.3, -0.4, 0.5);
    EXPECT_LT((so3Log(so3Exp(w)) - w).norm(), 1e-15 + 1e-10 * s) << s;
  }
  EXPECT_EQ(so3Log(Eigen::Matrix3d::Identity()).norm(), 0.0);
}

TEST(SO3Test, LogNearPi) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.2, 0.9, -0.4).normalized();
  for (double eps : {1e-3, 1e-6, 1e-9, 0.0}) {
    const double angle = kPi - eps;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    const Eigen::Vector3d w = so3Log(R);
    EXPECT_NEAR(w.norm(), angle, 1e-7) << eps;
    // At exactly pi the axis sign is ambiguous: both give the same rotation.
    EXPECT_LT((so3Exp(w) - R).norm(), 1e-9) << eps;
    if (eps >= 1e-6) {
      EXPECT_LT((w - angle * axis).norm(), 1e-6) << eps;
    }
  }
  // A rotation by exactly pi about x (trace = -1, the classic failure case).
  const Eigen::Matrix3d Rx = Eigen::Vector3d(1, -1, -1).asDiagonal();
  const Eigen::Vector3d w = so3Log(Rx);
  EXPECT_NEAR(w.norm(), kPi, 1e-12);
  EXPECT_NEAR(std::abs(w.x()), kPi, 1e-12);
}

TEST(SO3Test, LeftJacobianInverse) {
  std::mt19937 rng(7);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d w = randomTwist(rng, kPi - 1e-2, 0.0).tail<3>();
    EXPECT_LT((so3LeftJacobian(w) * so3LeftJacobianInverse(w) - Eigen::Matrix3d::Identity()).norm(),
              1e-10);
  }
  EXPECT_LT((so3LeftJacobian(Eigen::Vector3d::Zero()) - Eigen::Matrix3d::Identity()).norm(), 1e-15);
}

TEST(SO3Test, OrthonormalizeProjectsOntoRotations) {
  Eigen::Matrix3d R = so3Exp(Eigen::Vector3d(0.1, 0.2, 0.3));
  Eigen::Matrix3d noisy = R;
  noisy(0, 1) += 1e-4;
  const Eigen::Matrix3d P = orthonormalize(noisy);
  EXPECT_LT((P.transpose() * P - Eigen::Matrix3d::Identity()).norm(), 1e-14);
  EXPECT_NEAR(P.determinant(), 1.0, 1e-14);
  EXPECT_LT((P - R).norm(), 1e-4);
}

TEST(SE3Test, ExpLogRoundTripRandomTwists) {
  std::mt19937 rng(12345);
  for (int i = 0; i < 2000; ++i) {
    const Vector6d xi = randomTwist(rng, kPi - 1e-3, 3.0);
    const Vector6d back = SE3::exp(xi).log();
    EXPECT_LT((back - xi).norm(), 1e-8) << xi.transpose();
  }
}

TEST(SE3Test, LogExpRoundTripOnPoses) {
  std::mt19937 rng(99);
  for (int i = 0; i < 1000; ++i) {
    const SE3 T = SE3::exp(randomTwist(rng, kPi, 5.0));
    const SE3 back = SE3::exp(T.log());
    EXPECT_LT((back.matrix() - T.matrix()).norm(), 1e-9);
  }
}

TEST(SE3Test, ExpClosedFormPureTranslationAndScrew) {
  Vector6d xi;
  xi << 1.0, 2.0, 3.0, 0.0, 0.0, 0.0;
  EXPECT_LT((SE3::exp(xi).translation() - Eigen::Vector3d(1, 2, 3)).norm(), 1e-15);
  // Rotation by theta about z with velocity v along x: closed form of the
  // translation is (sin t / t, (1 - cos t) / t, 0) * v.
  const double t = 1.2;
  xi << 1.0, 0.0, 0.0, 0.0, 0.0, t;
  const Eigen::Vector3d expected(std::sin(t) / t, (1 - std::cos(t)) / t, 0.0);
  EXPECT_LT((SE3::exp(xi).translation() - expected).norm(), 1e-14);
  // Translation along the rotation axis is unchanged (a screw).
  xi << 0.0, 0.0, 0.5, 0.0, 0.0, t;
  EXPECT_LT((SE3::exp(xi).translation() - Eigen::Vector3d(0, 0, 0.5)).norm(), 1e-14);
}

TEST(SE3Test, LogNearPi) {
  for (double eps : {1e-3, 1e-6, 1e-8}) {
    Vector6d xi;
    xi << 0.3, -0.2, 0.7, 0.0, 0.0, kPi - eps;
    const Vector6d back = SE3::exp(xi).log();
    EXPECT_LT((back - xi).norm(), 1e-6) << eps;
  }
  Vector6d xi;
  xi << 0.3, -0.2, 0.7, 0.0, kPi, 0.0;
  const SE3 T = SE3::exp(xi);
  EXPECT_LT((SE3::exp(T.log()).matrix() - T.matrix()).norm(), 1e-9);
}

TEST(SE3Test, CompositionAndInverse) {
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    const SE3 A = SE3::exp(randomTwist(rng, 2.0, 2.0));
    const SE3 B = SE3::exp(randomTwist(rng, 2.0, 2.0));
    EXPECT_LT(((A * B).matrix() - A.matrix() * B.matrix()).norm(), 1e-12);
    EXPECT_LT(((A * A.inverse()).matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-12);
    const Eigen::Vector3d p(0.1, -2.0, 4.0);
    EXPECT_LT(((A * B) * p - A * (B * p)).norm(), 1e-12);
  }
}

TEST(SE3Test, QuaternionAndMatrixRoundTrips) {
  const Eigen::Quaterniond q = Eigen::Quaterniond(0.2, -0.5, 0.7, 0.1).normalized();
  const SE3 T(q, Eigen::Vector3d(1, 2, 3));
  const Eigen::Quaterniond q2 = T.quaternion();
  EXPECT_NEAR(std::abs(q2.dot(q)), 1.0, 1e-14);
  const SE3 T2 = SE3::fromMatrix(T.matrix());
  EXPECT_LT((T2.matrix() - T.matrix()).norm(), 1e-14);
  EXPECT_LT((T.isometry().matrix() - T.matrix()).norm(), 1e-15);
  // Unnormalised quaternions are normalised; a zero quaternion is refused.
  const SE3 T3(Eigen::Quaterniond(2.0 * q.coeffs()), Eigen::Vector3d::Zero());
  EXPECT_LT((T3.rotation() - T.rotation()).norm(), 1e-14);
  EXPECT_THROW(SE3(Eigen::Quaterniond(0, 0, 0, 0), Eigen::Vector3d::Zero()), std::invalid_argument);
}

TEST(SE3Test, FromMatrixRejectsNonRigid) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M(3, 0) = 1.0;
  EXPECT_THROW(SE3::fromMatrix(M), std::invalid_argument);
  M = Eigen::Matrix4d::Identity();
  M(0, 0) = 2.0;
  EXPECT_THROW(SE3::fromMatrix(M), std::invalid_argument);
  M = Eigen::Matrix4d::Identity();
  M(2, 2) = -1.0;  // a reflection
  EXPECT_THROW(SE3::fromMatrix(M), std::invalid_argument);
}

TEST(SE3Test, AdjointMapsTwists) {
  std::mt19937 rng(5);
  const SE3 T = SE3::exp(randomTwist(rng, 1.5, 1.0));
  const Vector6d xi = randomTwist(rng, 0.5, 0.5);
  const SE3 lhs = T * SE3::exp(xi) * T.inverse();
  const SE3 rhs = SE3::exp(T.adjoint() * xi);
  EXPECT_LT((lhs.matrix() - rhs.matrix()).norm(), 1e-12);
}

TEST(SE3Test, InterpolationIsGeodesic) {
  const SE3 a = SE3::fromXYYaw(0.0, 0.0, 0.0);
  const SE3 b = SE3::fromXYYaw(1.0, 0.0, 0.0);
  EXPECT_LT((interpolate(a, b, 0.25).translation() - Eigen::Vector3d(0.25, 0, 0)).norm(), 1e-15);
  std::mt19937 rng(8);
  for (int i = 0; i < 100; ++i) {
    const SE3 A = SE3::exp(randomTwist(rng, 2.0, 2.0));
    const Vector6d xi = randomTwist(rng, 2.0, 1.0);
    const SE3 B = A * SE3::exp(xi);
    EXPECT_LT((interpolate(A, B, 0.0).matrix() - A.matrix()).norm(), 1e-12);
    EXPECT_LT((interpolate(A, B, 1.0).matrix() - B.matrix()).norm(), 1e-9);
    // Constant twist: the point at alpha is A exp(alpha xi), exactly.
    for (double alpha : {0.1, 0.5, 0.9}) {
      EXPECT_LT((interpolate(A, B, alpha).matrix() - (A * SE3::exp(alpha * xi)).matrix()).norm(),
                1e-9);
    }
  }
  // Rotation angle grows linearly along the geodesic.
  const SE3 R90 = SE3::fromXYYaw(0, 0, kPi / 2);
  EXPECT_NEAR(interpolate(SE3(), R90, 0.5).angle(), kPi / 4, 1e-14);
}

TEST(SE3Test, PlanarPoseAndDistances) {
  const SE3 T = SE3::fromXYYaw(1.0, 2.0, 0.5);
  EXPECT_NEAR(T.angle(), 0.5, 1e-15);
  EXPECT_NEAR(T.log()(5), 0.5, 1e-15);
  EXPECT_NEAR(translationDistance(T, SE3()), std::sqrt(5.0), 1e-15);
  EXPECT_NEAR(rotationDistance(T, SE3::fromXYYaw(0, 0, 0.2)), 0.3, 1e-14);
}

}  // namespace
}  // namespace groundfusion
