#include "groundfusion_core/fusion/odometry_fusion.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <tuple>

namespace groundfusion {
namespace {

SE3 motion(double x, double yaw) { return SE3::fromXYYaw(x, 0.0, yaw); }

TEST(OdometryFusionTest, FrobeniusDistance) {
  EXPECT_EQ(frobeniusDistance(SE3(), SE3()), 0.0);
  EXPECT_NEAR(frobeniusDistance(SE3(), SE3::fromTranslation(Eigen::Vector3d(0.03, 0.04, 0))), 0.05, 1e-15);
  // A rotation by theta: ||R - I||_F = 2 sqrt(2) sin(theta / 2).
  const double th = 0.3;
  EXPECT_NEAR(frobeniusDistance(SE3(), motion(0, th)), 2.0 * std::sqrt(2.0) * std::sin(th / 2), 1e-14);
}

TEST(OdometryFusionTest, ModeWeightsAtTheirEnds) {
  FusionConfig c;
  for (double d : {0.0, 0.01, 0.5, 3.0}) {
    c.mode = FusionMode::kVisual;
    EXPECT_EQ(fusionWeight(c, d), 0.0);
    c.mode = FusionMode::kOdometry;
    EXPECT_EQ(fusionWeight(c, d), 1.0);
    c.mode = FusionMode::kFixed;
    c.fixed_weight = 0.3;
    EXPECT_EQ(fusionWeight(c, d), 0.3);
  }
}

TEST(OdometryFusionTest, AdaptiveWeightGrowsWithDisagreement) {
  FusionConfig c;
  c.mode = FusionMode::kAdaptive;
  c.balance_scale = 10.0;
  c.weight_min = 0.0;  // the paper's weight alone (the shipped bounds are tested below)
  c.weight_max = 1.0;
  // Agreement within a few mm / mrad: small weight (visual accuracy is kept).
  const SE3 T_odo = motion(0.007, 0.013);
  const double d_agree = frobeniusDistance(motion(0.0068, 0.0128), T_odo);
  EXPECT_LT(fusionWeight(c, d_agree), 0.01);
  // Disagreement of 10 cm: the visual pose is unreliable, the weight saturates.
  const double d_disagree = frobeniusDistance(motion(0.157, 0.013), T_odo);
  EXPECT_EQ(fusionWeight(c, d_disagree), 1.0);
  // Monotone in d, clamped to [a_min, a_max].
  c.weight_min = 0.05;
  c.weight_max = 0.8;
  double prev = -1.0;
  for (double d = 0.0; d < 0.3; d += 0.005) {
    const double a = fusionWeight(c, d);
    EXPECT_GE(a, prev);
    EXPECT_GE(a, 0.05);
    EXPECT_LE(a, 0.8);
    prev = a;
  }
  c.weight_function = WeightFunction::kExponential;
  EXPECT_NEAR(fusionWeight(c, 0.05), 1.0 - std::exp(-0.5), 1e-15);
}

// The shipped parameters (FusionConfig's defaults = config/fusion.yaml): when
// the two motions agree well within the frame-to-frame noise (d ~ 0.25 mm) the
// weight is the floor a_min = 0.1, a small part of odometry (the paper's
// form; bench/results/fusion_weight_retune.md chose it on tuning seeds); the
// ramp s d starts at d = 0.5 mm, a disagreement beyond the noise takes more
// from odometry, and a clear one (a few mm in one frame: a pedestrian, a
// dropped frame) a_max = 0.8, never all of it: d also measures the drift from
// the map, which only the visual part corrects. A degenerate visual system
// takes weak_weight = 1.
TEST(OdometryFusionTest, ShippedAdaptiveWeightIsSmallAtAgreementAndTakesOdometryOnDisagreement) {
  FusionConfig c;
  c.mode = FusionMode::kAdaptive;
  EXPECT_EQ(c.weight_min, 0.1);
  const SE3 T_odo = motion(0.007, 0.013);
  const double d_noise = frobeniusDistance(motion(0.00725, 0.013), T_odo);  // 0.25 mm
  EXPECT_EQ(fusionWeight(c, d_noise), 0.1);
  const double d_ramp = frobeniusDistance(motion(0.007 + 0.3 / c.balance_scale, 0.013), T_odo);
  EXPECT_NEAR(fusionWeight(c, d_ramp), 0.3, 1e-9);
  const double d_beyond = frobeniusDistance(motion(0.007 + 0.75 / c.balance_scale, 0.013), T_odo);
  EXPECT_NEAR(fusionWeight(c, d_beyond), 0.75, 1e-9);
  const double d_clear = frobeniusDistance(motion(0.007 + 2.0 / c.balance_scale, 0.013), T_odo);
  EXPECT_EQ(fusionWeight(c, d_clear), 0.8);
  EXPECT_LT(fusionWeight(c, d_noise), fusionWeight(c, d_beyond));
  EXPECT_EQ(fusionWeight(c, d_noise, true), 1.0);  // weak_weight is not capped by a_max
  EXPECT_EQ(fusionWeight(c, d_clear, true), 1.0);
}

// Beyond the paper: a degenerate visual system (a blank wall) makes vision
// slide slowly, so d alone stays small; the adaptive weight then takes at
// least weak_weight from odometry. Other modes ignore the test.
TEST(OdometryFusionTest, AdaptiveWeightTakesOdometryWhileTheVisualSystemIsDegenerate) {
  Matrix6d well = Matrix6d::Identity();
  well(0, 0) = 50.0;
  Matrix6d weak = Matrix6d::Identity();
  weak(1, 1) = 1e-5;  // ty unconstrained: a wall parallel to the motion
  EXPECT_FALSE(isDegenerateSystem(well, 1e-3));
  EXPECT_TRUE(isDegenerateSystem(weak, 1e-3));
  EXPECT_TRUE(isDegenerateSystem(Matrix6d::Zero(), 1e-3));
  EXPECT_FALSE(isDegenerateSystem(weak, 1e-6));

  FusionConfig c;
  c.mode = FusionMode::kAdaptive;
  c.balance_scale = 10.0;
  c.weight_min = 0.0;  // the paper's weight: small at agreement
  c.weight_max = 1.0;
  const SE3 T_odo = motion(0.007, 0.013);
  const double d_agree = frobeniusDistance(motion(0.0068, 0.0128), T_odo);
  EXPECT_LT(fusionWeight(c, d_agree, false), 0.01);
  EXPECT_EQ(fusionWeight(c, d_agree, true), 1.0);
  c.weak_weight = 0.6;
  EXPECT_EQ(fusionWeight(c, d_agree, true), 0.6);
  EXPECT_EQ(fusionWeight(c, 0.5, true), 1.0);  // disagreement still saturates
  c.weak_weight = 0.0;                          // the paper's weight alone
  EXPECT_EQ(fusionWeight(c, d_agree, true), fusionWeight(c, d_agree, false));
  c.mode = FusionMode::kFixed;
  EXPECT_EQ(fusionWeight(c, d_agree, true), c.fixed_weight);
  c.mode = FusionMode::kVisual;
  EXPECT_EQ(fusionWeight(c, d_agree, true), 0.0);

  // The hook tests the system of each iteration.
  FusionConfig h;
  h.mode = FusionMode::kAdaptive;
  OdometryFusionHook hook(h);
  hook.setOdometryMotion(T_odo, SE3(), SE3());
  TrackingIteration it;
  const SE3 T_vis = motion(0.0068, 0.0128);
  it.H = well;
  const SE3 kept = hook.afterUpdate(it, T_vis);
  EXPECT_LT((kept.inverse() * T_vis).log().norm(), 1e-3);
  EXPECT_EQ(hook.record().degenerate_iterations, 0);
  it.H = weak;
  const SE3 taken = hook.afterUpdate(it, T_vis);
  EXPECT_EQ(hook.record().degenerate_iterations, 1);
  // Per direction (shipped): the weak ty takes the odometry, the well-observed
  // directions the adaptive a. Here vision and odometry differ in x and yaw
  // only, so the motion is blended as usual (to second order: the twist of
  // that difference has a ty part of x times yaw).
  EXPECT_LT((taken.inverse() * fusePoses(T_vis, T_odo, hook.record().weight)).log().norm(), 1e-5);
  EXPECT_EQ(hook.record().max_weight, 1.0);
  // Vision slid along the weak ty as well: that part is undone entirely.
  const SE3 T_slid = SE3::fromXYYaw(0.0068, 0.003, 0.0128);
  hook.setOdometryMotion(T_odo, SE3(), SE3());
  const SE3 fused = hook.afterUpdate(it, T_slid);
  const double a = hook.record().weight;
  EXPECT_GT(a, 0.0);
  EXPECT_LT(a, 1.0);
  EXPECT_NEAR(fused.translation().y(), T_odo.translation().y(), 1e-6);
  EXPECT_NEAR(fused.translation().x(), 0.0068 + a * (0.007 - 0.0068), 1e-6);
  EXPECT_NEAR(fused.log()(5), 0.0128 + a * (0.013 - 0.0128), 1e-6);

  // weak_directions_only false: the whole motion takes weak_weight.
  h.weak_directions_only = false;
  OdometryFusionHook whole(h);
  whole.setOdometryMotion(T_odo, SE3(), SE3());
  const SE3 all = whole.afterUpdate(it, T_slid);
  EXPECT_LT((all.inverse() * T_odo).log().norm(), 1e-12);
  EXPECT_EQ(whole.record().weight, 1.0);
  // All six weak (nothing observed): the whole motion either way.
  it.H = Matrix6d::Zero();
  hook.setOdometryMotion(T_odo, SE3(), SE3());
  EXPECT_LT((hook.afterUpdate(it, T_slid).inverse() * T_odo).log().norm(), 1e-12);
  EXPECT_EQ(hook.record().weight, 1.0);
}

// The per-direction blend: A = a I + (a_weak - a) P on the left twist from the
// visual pose to the odometry's, P the projector on the weak directions.
TEST(OdometryFusionTest, PerDirectionFusionBlendsEachDirectionByItsWeight) {
  const SE3 T_vis = SE3::fromXYYaw(0.01, -0.02, 0.05);
  const SE3 T_odo = SE3::fromXYYaw(0.012, -0.015, 0.04);
  Matrix6d V = Matrix6d::Identity();
  // No weak direction, or a_weak = a: the geodesic interpolation.
  for (double a : {0.0, 0.3, 1.0}) {
    EXPECT_LT((fusePosesPerDirection(T_vis, T_odo, a, 0.9, V, 0).inverse() *
               fusePoses(T_vis, T_odo, a)).log().norm(), 1e-12);
    EXPECT_LT((fusePosesPerDirection(T_vis, T_odo, a, a, V, 2).inverse() *
               fusePoses(T_vis, T_odo, a)).log().norm(), 1e-12);
  }
  // Every direction weak: a_weak everywhere.
  EXPECT_LT((fusePosesPerDirection(T_vis, T_odo, 0.2, 0.7, V, 6).inverse() *
             fusePoses(T_vis, T_odo, 0.7)).log().norm(), 1e-12);
  // One weak direction (ty, first column): its component of the step has
  // weight a_weak, the others a.
  V.col(0).swap(V.col(1));
  const Vector6d delta = (T_odo * T_vis.inverse()).log();
  const SE3 T = fusePosesPerDirection(T_vis, T_odo, 0.25, 1.0, V, 1);
  const Vector6d step = (T * T_vis.inverse()).log();
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(step(i), (i == 1 ? 1.0 : 0.25) * delta(i), 1e-12) << i;
  }
}

// Beyond the paper: the adaptive weight counts the interval the odometry
// motion spans in camera periods n (a dropped frame: n = 2). The odometry's
// error over it has n^p times the variance of one period's (p = 1 shipped:
// independent errors per period), the visual estimate's (tracked against the
// map) does not grow, so the weight of agreeing motions falls as
// a_n / (a_n + n^p (1 - a_n)), and d is read against the odometry's larger
// error (s d / n^(p/2)).
TEST(OdometryFusionTest, AdaptiveWeightCountsTheOdometryInterval) {
  FusionConfig c;
  c.mode = FusionMode::kAdaptive;
  c.weight_min = 0.5;  // the floor the numbers below are worked out with (shipped: 0.1)
  EXPECT_NEAR(c.interval_period_s, 1.0 / 30.0, 1e-15);
  EXPECT_EQ(c.interval_power, 1.0);
  EXPECT_EQ(intervalPeriods(c, 0.0), 1.0);        // unknown interval: one period
  EXPECT_EQ(intervalPeriods(c, 0.02), 1.0);       // shorter than a period: one
  EXPECT_EQ(intervalPeriods(c, 0.1), 3.0);
  EXPECT_EQ(intervalPeriods(c, 0.045), 1.0);      // stamp jitter: still the next frame
  EXPECT_EQ(intervalPeriods(c, 0.055), 2.0);      // one frame dropped
  EXPECT_EQ(intervalPeriods(c, std::nan("")), 1.0);

  const SE3 T_odo = motion(0.007, 0.013);
  const double d_noise = frobeniusDistance(motion(0.0075, 0.013), T_odo);  // 0.5 mm
  EXPECT_EQ(fusionWeight(c, d_noise, false, 1.0), 0.5);  // n = 1: the weight of one period
  EXPECT_EQ(fusionWeight(c, d_noise, false, 0.5), 0.5);  // below 1 counts as 1
  EXPECT_NEAR(fusionWeight(c, d_noise, false, 2.0), 0.5 / (0.5 + 2.0 * 0.5), 1e-12);  // 1/3
  EXPECT_NEAR(fusionWeight(c, d_noise, false, 3.0), 0.25, 1e-12);
  double last = 1.0;
  for (double n : {1.0, 2.0, 4.0, 15.0, 60.0}) {  // a run of dropped frames: ever less odometry
    const double a = fusionWeight(c, d_noise, false, n);
    EXPECT_LT(a, last) << n;
    EXPECT_GT(a, 0.0) << n;
    last = a;
  }
  // With p = 2 (a systematic odometry error) a disagreement that takes a_max
  // over one period is, over two, what the odometry's own error could explain
  // half of: s d / 2 = 1 -> a_n = 0.8, then 0.8 / (0.8 + 4 x 0.2) = 0.5.
  const double d_clear = frobeniusDistance(motion(0.007 + 2.0 / c.balance_scale, 0.013), T_odo);
  EXPECT_EQ(fusionWeight(c, d_clear, false, 1.0), 0.8);
  FusionConfig sys = c;
  sys.interval_power = 2.0;
  EXPECT_NEAR(fusionWeight(sys, d_clear, false, 2.0), 0.5, 1e-9);
  EXPECT_NEAR(fusionWeight(sys, d_noise, false, 2.0), 0.2, 1e-12);
  // p = 1: s d / sqrt(2) = 1.41 -> 0.8, then 0.8 / (0.8 + 2 x 0.2).
  EXPECT_NEAR(fusionWeight(c, d_clear, false, 2.0), 0.8 / 1.2, 1e-9);
  // A degenerate visual system takes weak_weight whatever the interval.
  EXPECT_EQ(fusionWeight(c, d_noise, true, 10.0), 1.0);
  // p = 0 or interval_period_s = 0: the paper's weight, the interval ignored.
  FusionConfig flat = c;
  flat.interval_power = 0.0;
  EXPECT_EQ(fusionWeight(flat, d_noise, false, 3.0), 0.5);
  EXPECT_EQ(fusionWeight(flat, d_clear, false, 3.0), 0.8);
  flat = c;
  flat.interval_period_s = 0.0;
  EXPECT_EQ(intervalPeriods(flat, 0.5), 1.0);
  // The other modes ignore it.
  FusionConfig other = c;
  other.mode = FusionMode::kFixed;
  EXPECT_EQ(fusionWeight(other, d_noise, false, 5.0), other.fixed_weight);
  other.mode = FusionMode::kOdometry;
  EXPECT_EQ(fusionWeight(other, d_noise, false, 5.0), 1.0);
  other.mode = FusionMode::kVisual;
  EXPECT_EQ(fusionWeight(other, d_noise, false, 5.0), 0.0);

  // The hook takes the interval with the motion and records it.
  OdometryFusionHook hook(c);
  hook.setOdometryMotion(T_odo, SE3(), SE3(), 2.0 / 30.0);
  EXPECT_NEAR(hook.record().interval_periods, 2.0, 1e-12);
  TrackingIteration it;
  it.H = Matrix6d::Identity();
  const SE3 T_vis = motion(0.0075, 0.013);
  const SE3 fused = hook.afterUpdate(it, T_vis);
  EXPECT_NEAR(hook.record().weight, 1.0 / 3.0, 1e-9);
  EXPECT_LT((fused.inverse() * fusePoses(T_vis, T_odo, 1.0 / 3.0)).log().norm(), 1e-12);
  hook.setOdometryMotion(T_odo, SE3(), SE3());  // no interval given: one period
  EXPECT_EQ(hook.record().interval_periods, 1.0);
  hook.afterUpdate(it, T_vis);
  EXPECT_EQ(hook.record().weight, 0.5);

  // Bad values are refused with their name.
  for (auto [period, power, name] : {std::tuple<double, double, const char*>{-0.01, 1.0, "interval_period_s"},
                                     {std::nan(""), 1.0, "interval_period_s"},
                                     {1.0 / 30.0, -1.0, "interval_power"},
                                     {1.0 / 30.0, 5.0, "interval_power"}}) {
    FusionConfig bad = c;
    bad.interval_period_s = period;
    bad.interval_power = power;
    try {
      bad.validate();
      ADD_FAILURE() << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

TEST(OdometryFusionTest, FusionIsGeodesicOnSE3) {
  const SE3 T_vis = motion(0.10, 0.0);
  const SE3 T_odo = motion(0.00, 0.2);
  EXPECT_LT((fusePoses(T_vis, T_odo, 0.0).matrix() - T_vis.matrix()).norm(), 1e-15);
  EXPECT_LT((fusePoses(T_vis, T_odo, 1.0).matrix() - T_odo.matrix()).norm(), 1e-15);
  const SE3 half = fusePoses(T_vis, T_odo, 0.5);
  // Halfway: equal geodesic distance to both ends, and a proper rotation.
  EXPECT_NEAR((T_vis.inverse() * half).log().norm(), (half.inverse() * T_odo).log().norm(), 1e-12);
  EXPECT_NEAR(half.rotation().determinant(), 1.0, 1e-12);
  EXPECT_NEAR(half.angle(), 0.1, 1e-12);
}

TEST(OdometryFusionTest, ConfigRefusesContradictions) {
  FusionConfig c;
  c.weight_min = 0.9;
  c.weight_max = 0.1;
  try {
    c.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("weight_min"), std::string::npos);
  }
  EXPECT_THROW(fusionModeFromString("magic"), std::invalid_argument);
  EXPECT_EQ(fusionModeFromString("tight"), FusionMode::kTight);
  EXPECT_THROW(OdometryFusionHook{c}, std::invalid_argument);
}

TEST(OdometryFusionTest, HookAppliesWeightAfterEachUpdate) {
  FusionConfig c;
  c.mode = FusionMode::kFixed;
  c.fixed_weight = 0.25;
  OdometryFusionHook hook(c);
  TrackingIteration it;
  const SE3 T_vis = motion(0.04, 0.0), T_odo = motion(0.0, 0.0);
  // Without odometry the hook is inert (visual fallback).
  EXPECT_LT((hook.afterUpdate(it, T_vis).matrix() - T_vis.matrix()).norm(), 1e-15);
  hook.setOdometryMotion(T_odo, T_odo, SE3());
  const SE3 fused = hook.afterUpdate(it, T_vis);
  EXPECT_NEAR(fused.translation().x(), 0.03, 1e-12);
  EXPECT_EQ(hook.record().weight, 0.25);
  EXPECT_NEAR(hook.record().distance, 0.04, 1e-12);
  EXPECT_EQ(hook.record().iterations, 1);
}

TEST(OdometryFusionTest, TightPriorFillsOnlyWeakDirections) {
  // A visual system that constrains everything but the camera's x translation
  // (e.g. a blank wall ahead): the prior must supply that direction from
  // odometry and leave the well-observed ones to vision.
  FusionConfig c;
  c.mode = FusionMode::kTight;
  OdometryFusionHook hook(c);
  const SE3 T_B_C = SE3(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                            Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                        Eigen::Vector3d(0, 0, 1.6));
  const SE3 T_odo_base = SE3::fromXYYaw(0.0, 0.0, 0.0);
  const SE3 T_odo = T_B_C.inverse() * T_odo_base * T_B_C;
  hook.setOdometryMotion(T_odo, T_odo_base, T_B_C);

  Matrix6d H = Matrix6d::Identity() * 1e4;
  H(0, 0) = 0.0;  // camera x (the robot's lateral direction) unobserved
  const SE3 T_R_C = SE3::fromTranslation(Eigen::Vector3d(0.05, 0.01, 0.0));  // drifted in x and y
  // The visual gradient says "y is right where it is" (b = 0): solving
  // (H + H_p) xi = b + b_p must move x back towards the odometry (0) and barely
  // touch the well-observed y.
  Vector6d b = Vector6d::Zero();
  TrackingIteration it;
  hook.augmentSystem(it, T_R_C, &H, &b);
  const Vector6d xi = H.ldlt().solve(b);
  EXPECT_NEAR(xi(0), -0.05, 2e-3);       // x fully corrected from odometry
  EXPECT_LT(std::abs(xi(1)), 0.1 * 0.01);  // y stays visual
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(H);
  EXPECT_GT(es.eigenvalues()(0), 0.0);  // the augmented system is well posed
}

TEST(OdometryFusionTest, TightPriorEncodesPlanarConstraint) {
  // The base cannot change height: the prior's information on the camera's
  // motion along the base z axis is that of planar_sigma_z_m.
  FusionConfig c;
  c.mode = FusionMode::kTight;
  const SE3 T_B_C = SE3(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                        Eigen::Vector3d(0, 0, 1.6));
  const Matrix6d info = tightPriorInformation(c, T_B_C, SE3());
  // Direction in camera coordinates of a pure base z translation.
  Vector6d xi_B = Vector6d::Zero();
  xi_B(2) = 1.0;
  const Vector6d xi_C = T_B_C.inverse().adjoint() * xi_B;
  const double info_z = xi_C.dot(info * xi_C);
  EXPECT_NEAR(info_z, c.visual_sigma_m * c.visual_sigma_m / (c.planar_sigma_z_m * c.planar_sigma_z_m),
              1e-6 * info_z);
}

}  // namespace
}  // namespace groundfusion
