#include "groundfusion_core/fusion/planar_motion.h"

#include <gtest/gtest.h>

#include <cmath>

#include "groundfusion_core/fusion/odometry_fusion.h"
#include "synthetic_scene.h"

namespace groundfusion {
namespace {

using test::SyntheticScene;

Eigen::Matrix3d rotX(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).matrix(); }
Eigen::Matrix3d rotY(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).matrix(); }
Eigen::Matrix3d rotZ(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).matrix(); }

double angleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

PinholeCamera camera() { return test::halfKinectCamera(); }

// The synthetic room has y down and its floor at y = 2: a camera at the origin
// pitched down by `pitch` sees the floor 2 m below it, with the normal
// (world -y, towards the camera) at R^T (0, -1, 0) in its own frame.
struct TiltedView {
  SE3 T_W_C;
  Eigen::Vector3d normal_C;
  double height_m = 2.0;
};
TiltedView tiltedView(double pitch, double roll) {
  TiltedView v;
  const Eigen::Matrix3d R = rotX(-pitch) * rotZ(roll);  // -x rotation tilts the optical axis down
  v.T_W_C = SE3(R, Eigen::Vector3d::Zero());
  v.normal_C = R.transpose() * Eigen::Vector3d(0, -1, 0);
  return v;
}

TEST(PlanarMotionTest, ExpectedFloorFromTheExtrinsic) {
  // Optical frame looking along base x from 0.4 m, pitched down by 0.2 rad.
  Eigen::Matrix3d R0;
  R0 << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const SE3 T_B_C(rotY(0.2) * R0, Eigen::Vector3d(0.1, 0.0, 0.4));
  Eigen::Vector3d n;
  double h;
  expectedFloor(T_B_C, &n, &h);
  EXPECT_NEAR(h, 0.4, 1e-15);
  // Every floor point (base z = 0) satisfies n . p_C + h = 0.
  for (const Eigen::Vector3d& p_B : {Eigen::Vector3d(1.0, 0.3, 0.0), Eigen::Vector3d(2.5, -1.0, 0.0)}) {
    const Eigen::Vector3d p_C = T_B_C.inverse() * p_B;
    EXPECT_NEAR(n.dot(p_C) + h, 0.0, 1e-12);
  }
  EXPECT_NEAR(n.norm(), 1.0, 1e-12);
}

TEST(PlanarMotionTest, ProjectionKeepsPlanarPosesAndRemovesTiltAndHeight) {
  const Eigen::Vector3d n = Eigen::Vector3d(0.1, -0.9, -0.4).normalized();
  // A planar pose: rotation about n, translation perpendicular to it.
  const Eigen::Vector3d in_plane = n.cross(Eigen::Vector3d::UnitX()).normalized();
  const SE3 planar(Eigen::AngleAxisd(0.7, n).matrix(), 1.3 * in_plane + 0.4 * n.cross(in_plane));
  const SE3 p = projectToPlanarMotion(planar, n);
  EXPECT_LT((p.matrix() - planar.matrix()).norm(), 1e-12);

  // Tilted by 0.01 rad about an in-plane axis and lifted by 3 cm: back on the
  // manifold, with the same turn about n and the same in-plane position.
  const SE3 off(Eigen::AngleAxisd(0.01, in_plane).matrix() * planar.rotation(),
                planar.translation() + 0.03 * n);
  const SE3 q = projectToPlanarMotion(off, n);
  EXPECT_LT((q.rotation() * n - n).norm(), 1e-12);
  EXPECT_NEAR(n.dot(q.translation()), 0.0, 1e-12);
  EXPECT_LT((q.translation() - planar.translation()).norm(), 1e-12);
  EXPECT_LT(so3Log(planar.rotation().transpose() * q.rotation()).norm(), 1e-4);  // O(swing^2)
  // Idempotent.
  EXPECT_LT((projectToPlanarMotion(q, n).matrix() - q.matrix()).norm(), 1e-12);
}

TEST(PlanarMotionTest, FitsTheFloorFromAWrongGuess) {
  const SyntheticScene room = SyntheticScene::room();
  const TiltedView view = tiltedView(0.35, 0.05);
  const RgbdFrame f = room.render(camera(), view.T_W_C, 0.0);
  // The extrinsic's guess is 1 degree and 4 cm off.
  const Eigen::Vector3d guess = Eigen::AngleAxisd(0.0175, Eigen::Vector3d::UnitX()) * view.normal_C;
  FloorFitConfig c;
  const FloorPlane fit = fitFloorPlane(f.depth, camera(), guess, 1.96, c);
  ASSERT_TRUE(fit.ok) << fit.message;
  EXPECT_LT(angleBetween(fit.normal, view.normal_C), 1e-6);
  EXPECT_NEAR(fit.height_m, view.height_m, 1e-6);
  EXPECT_GT(fit.points, c.min_points);
  EXPECT_LT(fit.rms_m, 1e-4);

  // With Kinect-like noise the normal is still within 0.05 degrees.
  const RgbdFrame noisy = room.render(camera(), view.T_W_C, 0.0, 0.001, 0.0015, 7);
  const FloorPlane nfit = fitFloorPlane(noisy.depth, camera(), guess, 1.96, c);
  ASSERT_TRUE(nfit.ok) << nfit.message;
  EXPECT_LT(angleBetween(nfit.normal, view.normal_C), 0.05 * M_PI / 180.0);
  EXPECT_NEAR(nfit.height_m, view.height_m, 0.005);
}

TEST(PlanarMotionTest, NoFloorIsReportedNotGuessed) {
  const SyntheticScene room = SyntheticScene::room();
  const PinholeCamera cam = camera();
  FloorFitConfig c;
  // Looking level: the floor is outside the field of view.
  const TiltedView level = tiltedView(0.0, 0.0);
  const RgbdFrame f = room.render(cam, level.T_W_C, 0.0);
  const FloorPlane none = fitFloorPlane(f.depth, cam, level.normal_C, 2.0, c);
  EXPECT_FALSE(none.ok);
  EXPECT_NE(none.message.find("depth points within the band"), std::string::npos) << none.message;

  // The floor is there but tilted beyond max_tilt_rad from the guess.
  const TiltedView down = tiltedView(0.35, 0.0);
  const RgbdFrame g = room.render(cam, down.T_W_C, 0.0);
  FloorFitConfig strict = c;
  strict.max_tilt_rad = 0.01;
  strict.initial_band_m = 0.3;  // wide enough to find the floor from the wrong guess
  const Eigen::Vector3d guess = Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitZ()) * down.normal_C;
  const FloorPlane tilted = fitFloorPlane(g.depth, cam, guess, 2.0, strict);
  EXPECT_FALSE(tilted.ok);
  EXPECT_NE(tilted.message.find("from the expected"), std::string::npos) << tilted.message;

  // Bad input names what is wrong.
  EXPECT_NE(fitFloorPlane(cv::Mat(), cam, down.normal_C, 2.0, c).message.find("CV_32FC1"),
            std::string::npos);
  const cv::Mat small(10, 10, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_NE(fitFloorPlane(small, cam, down.normal_C, 2.0, c).message.find("10x10"),
            std::string::npos);
  EXPECT_FALSE(fitFloorPlane(g.depth, cam, Eigen::Vector3d::Zero(), 2.0, c).ok);
  FloorFitConfig bad = c;
  bad.band_sigmas = 0.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(PlanarMotionTest, EstimatorAveragesAndRefusesOutliers) {
  FloorNormalEstimator est(3, 0.02);
  FloorPlane p;
  p.ok = true;
  p.height_m = 0.5;
  const Eigen::Vector3d n0 = Eigen::Vector3d(0, -1, 0);
  for (double a : {0.001, -0.001, 0.0}) {
    EXPECT_FALSE(est.ready());
    p.normal = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()) * n0;
    EXPECT_TRUE(est.add(p));
  }
  EXPECT_TRUE(est.ready());
  EXPECT_LT(angleBetween(est.normal(), n0), 1e-9);
  EXPECT_NEAR(est.heightM(), 0.5, 1e-12);
  // A ramp (0.1 rad) is refused and counted; a failed fit is ignored.
  p.normal = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()) * n0;
  EXPECT_FALSE(est.add(p));
  EXPECT_EQ(est.refused(), 1);
  FloorPlane failed;
  EXPECT_FALSE(est.add(failed));
  EXPECT_EQ(est.frames(), 3);
  EXPECT_LT(angleBetween(est.normal(), n0), 1e-9);
}

TEST(PlanarMotionTest, HookPullsEachIterationOntoTheManifold) {
  const Eigen::Vector3d n = Eigen::Vector3d(0, -0.9, -0.3).normalized();
  const Eigen::Vector3d in_plane = n.cross(Eigen::Vector3d::UnitX()).normalized();
  const SE3 T_W_R(Eigen::AngleAxisd(0.3, n).matrix(), 0.5 * in_plane);  // on the manifold
  // The visual estimate of this iteration: 1 cm above the plane, tilted 0.005 rad.
  // (R_W_R n = n, so the reference's frame has the same height direction.)
  const SE3 T_R_C_vis(Eigen::AngleAxisd(0.005, in_plane).matrix(), 0.02 * in_plane + 0.01 * n);
  TrackingIteration it;
  for (FusionMode mode : {FusionMode::kFixed, FusionMode::kAdaptive, FusionMode::kTight}) {
    FusionConfig c;
    c.mode = mode;
    c.planar_weight = 1.0;
    OdometryFusionHook hook(c);
    hook.setOdometryMotion(T_R_C_vis, SE3(), SE3());  // odometry agrees with vision
    hook.setPlanarConstraint(T_W_R, n);
    const SE3 T_W_C = T_W_R * hook.afterUpdate(it, T_R_C_vis);
    EXPECT_LT((T_W_C.rotation() * n - n).norm(), 1e-12) << toString(mode);
    EXPECT_NEAR(n.dot(T_W_C.translation()), 0.0, 1e-12) << toString(mode);
    EXPECT_TRUE(hook.record().planar);
    EXPECT_NEAR(hook.record().planar_correction_m, 0.01, 1e-3);
    EXPECT_GT(hook.record().planar_correction_rad, 0.004);
  }
  // Soft (b = 0.5): the system gets the constraint, the update is not projected.
  FusionConfig half;
  half.mode = FusionMode::kFixed;
  half.fixed_weight = 0.0;
  half.planar_weight = 0.5;
  OdometryFusionHook hook(half);
  hook.setOdometryMotion(T_R_C_vis, SE3(), SE3());
  hook.setPlanarConstraint(T_W_R, n);
  EXPECT_LT((hook.afterUpdate(it, T_R_C_vis).matrix() - T_R_C_vis.matrix()).norm(), 1e-12);
  EXPECT_TRUE(hook.record().planar);
  EXPECT_NEAR(hook.record().planar_correction_m, 0.01, 1e-3);
  // Off (weight 0), cleared, or in the visual mode: the estimate is untouched.
  FusionConfig off;
  off.mode = FusionMode::kFixed;
  off.fixed_weight = 0.0;
  off.planar_weight = 0.0;
  OdometryFusionHook none(off);
  none.setOdometryMotion(T_R_C_vis, SE3(), SE3());
  none.setPlanarConstraint(T_W_R, n);
  EXPECT_LT((none.afterUpdate(it, T_R_C_vis).matrix() - T_R_C_vis.matrix()).norm(), 1e-12);
  EXPECT_FALSE(none.record().planar);
  hook.clearPlanarConstraint();
  hook.setOdometryMotion(T_R_C_vis, SE3(), SE3());
  EXPECT_LT((hook.afterUpdate(it, T_R_C_vis).matrix() - T_R_C_vis.matrix()).norm(), 1e-12);
  EXPECT_THROW(hook.setPlanarConstraint(T_W_R, Eigen::Vector3d::Zero()), std::invalid_argument);
  FusionConfig visual;
  visual.mode = FusionMode::kVisual;
  visual.planar_weight = 1.0;
  OdometryFusionHook vis(visual);
  vis.setPlanarConstraint(T_W_R, n);
  EXPECT_LT((vis.afterUpdate(it, T_R_C_vis).matrix() - T_R_C_vis.matrix()).norm(), 1e-12);
  Matrix6d H = Matrix6d::Identity();
  Vector6d g = Vector6d::Zero();
  vis.augmentSystem(it, T_R_C_vis, &H, &g);
  EXPECT_EQ(H, Matrix6d::Identity());
  FusionConfig bad;
  bad.planar_weight = 1.5;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(PlanarMotionTest, HardConstraintSolvesTheFreeDirectionsJointly) {
  // A visual system with coupling between the constrained directions (height,
  // tilt) and the free ones: the step with the hard constraint must be the
  // constrained minimum of the quadratic, not the free step projected (which
  // keeps the part of the free directions that compensated the height).
  const Eigen::Vector3d n = Eigen::Vector3d(0.05, -0.92, -0.39).normalized();
  const Eigen::Vector3d in_plane = n.cross(Eigen::Vector3d::UnitX()).normalized();
  const SE3 T_W_R(Eigen::AngleAxisd(-0.4, n).matrix(), 0.8 * in_plane);
  const SE3 T_R_C(Eigen::AngleAxisd(0.004, in_plane).matrix(), 0.01 * in_plane + 0.006 * n);
  Eigen::Matrix<double, 6, 6> A;
  A << 3, 1, 0, 0, 1, 0,  1, 4, 2, 0, 0, 1,  0, 2, 5, 1, 0, 0,
       0, 0, 1, 2, 0.5, 0,  1, 0, 0, 0.5, 3, 1,  0, 1, 0, 0, 1, 2;
  const Matrix6d H0 = 1e4 * (A * A.transpose() + Matrix6d::Identity());
  Vector6d b0;
  b0 << 30, -20, 10, 5, -3, 2;
  FusionConfig c;
  c.mode = FusionMode::kFixed;
  c.fixed_weight = 0.0;
  c.planar_weight = 1.0;
  OdometryFusionHook hook(c);
  hook.setOdometryMotion(T_R_C, SE3(), SE3());
  hook.setPlanarConstraint(T_W_R, n);
  TrackingIteration it;
  Matrix6d H = H0;
  Vector6d b = b0;
  hook.augmentSystem(it, T_R_C, &H, &b);
  const Vector6d xi = H.ldlt().solve(b);

  // The constrained minimum: J xi = -r (height and the two tilt directions
  // normal to R n), in the tracker's twist on T_R_C.
  const SE3 T_W_C = T_W_R * T_R_C;
  const Eigen::Vector3d Rn = T_W_C.rotation() * n;
  const Eigen::Vector3d e1 = Rn.cross(Eigen::Vector3d::UnitX()).normalized(), e2 = Rn.cross(e1);
  Eigen::Matrix<double, 3, 6> J_W = Eigen::Matrix<double, 3, 6>::Zero();
  J_W.block<1, 3>(0, 0) = n.transpose();
  J_W.block<1, 3>(0, 3) = T_W_C.translation().cross(n).transpose();
  J_W.block<1, 3>(1, 3) = -(e1.transpose() * hat(Rn));
  J_W.block<1, 3>(2, 3) = -(e2.transpose() * hat(Rn));
  const Eigen::Vector3d r(n.dot(T_W_C.translation()), e1.dot(Rn - n), e2.dot(Rn - n));
  const Eigen::Matrix<double, 3, 6> J = J_W * T_W_R.adjoint();
  const Eigen::JacobiSVD<Eigen::Matrix<double, 3, 6>> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix<double, 6, 3> N = svd.matrixV().rightCols<3>();
  const Vector6d xi_p = svd.solve(-r);
  const Eigen::Vector3d y = (N.transpose() * H0 * N).ldlt().solve(N.transpose() * (b0 - H0 * xi_p));
  const Vector6d xi_star = xi_p + N * y;
  EXPECT_LT((xi - xi_star).norm(), 1e-5 * xi_star.norm()) << xi.transpose() << "\n" << xi_star.transpose();
  // The free step, projected, is not it.
  const SE3 free = SE3::exp(H0.ldlt().solve(b0)) * T_R_C;
  const SE3 projected = T_W_R.inverse() * projectToPlanarMotion(T_W_R * free, n);
  const SE3 joint = SE3::exp(xi_star) * T_R_C;
  EXPECT_GT((projected.translation() - joint.translation()).norm(), 1e-4);
  // After the update (and the hard constraint's projection) the pose is on the manifold.
  const SE3 T_W_C1 = T_W_R * hook.afterUpdate(it, SE3::exp(xi) * T_R_C);
  EXPECT_NEAR(n.dot(T_W_C1.translation()), 0.0, 1e-12);
  EXPECT_LT((T_W_C1.rotation() * n - n).norm(), 1e-12);
}

}  // namespace
}  // namespace groundfusion
