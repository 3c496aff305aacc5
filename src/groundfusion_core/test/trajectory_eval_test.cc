#include "groundfusion_core/eval/trajectory_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace groundfusion {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// A camera on a helix that also yaws and nods, n poses at `rate_hz`.
std::vector<StampedPose> helix(int n, double rate_hz = 30.0, double t0 = 100.0) {
  std::vector<StampedPose> poses;
  for (int i = 0; i < n; ++i) {
    const double t = t0 + i / rate_hz;
    const double a = 0.05 * i;
    const Eigen::Vector3d p(1.5 * std::cos(a), 1.5 * std::sin(a), 0.02 * i);
    const Eigen::Matrix3d R = so3Exp(Eigen::Vector3d(0.1 * std::sin(0.1 * i), 0.2, a));
    poses.push_back({t, SE3(R, p)});
  }
  return poses;
}

std::vector<StampedPose> transformed(const SE3& G, const std::vector<StampedPose>& poses) {
  std::vector<StampedPose> out;
  for (const auto& p : poses) out.push_back({p.t, G * p.T});
  return out;
}

TEST(TrajectoryEvalTest, StatisticsOfKnownValues) {
  const ErrorStatistics s = computeStatistics({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.stddev, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(computeStatistics({5.0, 1.0, 3.0}).median, 3.0);
  EXPECT_THROW(computeStatistics({}), std::invalid_argument);
}

TEST(TrajectoryEvalTest, TrajectoryAgainstItselfHasZeroError) {
  const std::vector<StampedPose> gt = helix(100);
  for (AlignmentType type : {AlignmentType::kNone, AlignmentType::kSE3, AlignmentType::kSim3}) {
    AteConfig config;
    config.alignment = type;
    const AteResult ate = computeAte(gt, gt, config);
    EXPECT_EQ(ate.translation_m.count, 100u);
    EXPECT_LT(ate.translation_m.max, 1e-12) << toString(type);
    EXPECT_LT(ate.rotation_deg.max, 1e-6) << toString(type);
    EXPECT_NEAR(ate.alignment.scale, 1.0, 1e-12);
  }
  const RpeResult rpe = computeRpe(gt, gt);
  EXPECT_EQ(rpe.pairs.size(), 99u);
  EXPECT_LT(rpe.translation_m.max, 1e-12);
}

TEST(TrajectoryEvalTest, RigidlyMovedCopyAlignsToZeroAndNotWithoutAlignment) {
  const std::vector<StampedPose> gt = helix(120);
  const SE3 G = SE3::exp((Vector6d() << 0.7, -1.1, 0.4, 0.2, -0.5, 1.3).finished());
  const std::vector<StampedPose> est = transformed(G, gt);

  const AteResult aligned = computeAte(gt, est);
  EXPECT_LT(aligned.translation_m.rmse, 1e-9);
  EXPECT_LT(aligned.rotation_deg.max, 1e-6);
  // The alignment maps the estimate back: G^-1.
  EXPECT_LT(rotationDistance(aligned.alignment.rigid(), G.inverse()), 1e-9);
  EXPECT_LT(translationDistance(aligned.alignment.rigid(), G.inverse()), 1e-9);

  AteConfig none;
  none.alignment = AlignmentType::kNone;
  const AteResult raw = computeAte(gt, est, none);
  std::vector<double> expected;
  for (const auto& p : gt) expected.push_back((G * p.T.translation() - p.T.translation()).norm());
  const ErrorStatistics e = computeStatistics(expected);
  EXPECT_NEAR(raw.translation_m.rmse, e.rmse, 1e-12);
  EXPECT_NEAR(raw.translation_m.max, e.max, 1e-12);
  EXPECT_NEAR(raw.translation_m.median, e.median, 1e-12);
  EXPECT_GT(raw.translation_m.rmse, 0.5);
  // Every pose is rotated by G: the rotation error is G's angle (Q^-1 G Q is conjugate to G).
  EXPECT_NEAR(raw.rotation_deg.min, G.angle() * kRadToDeg, 1e-9);
  EXPECT_NEAR(raw.rotation_deg.max, G.angle() * kRadToDeg, 1e-9);
  // The RPE does not see a global rigid transform.
  EXPECT_LT(computeRpe(gt, est).translation_m.max, 1e-9);
}

TEST(TrajectoryEvalTest, PureTranslationGivesExactlyItsLength) {
  const std::vector<StampedPose> gt = helix(60);
  const Eigen::Vector3d t(0.03, -0.04, 0.12);  // |t| = 0.13
  const std::vector<StampedPose> est = transformed(SE3::fromTranslation(t), gt);
  AteConfig none;
  none.alignment = AlignmentType::kNone;
  const AteResult raw = computeAte(gt, est, none);
  EXPECT_NEAR(raw.translation_m.rmse, 0.13, 1e-14);
  EXPECT_NEAR(raw.translation_m.mean, 0.13, 1e-14);
  EXPECT_NEAR(raw.translation_m.min, 0.13, 1e-14);
  EXPECT_NEAR(raw.translation_m.max, 0.13, 1e-14);
  EXPECT_NEAR(raw.translation_m.stddev, 0.0, 1e-14);
  EXPECT_LT(computeAte(gt, est).translation_m.rmse, 1e-12);
}

TEST(TrajectoryEvalTest, Sim3RecoversKnownScale) {
  const std::vector<StampedPose> gt = helix(150);
  const double s = 0.6;  // e.g. a monocular estimate at the wrong scale
  Sim3Transform S;
  S.R = so3Exp(Eigen::Vector3d(0.3, -0.2, 0.9));
  S.t = Eigen::Vector3d(-2.0, 0.5, 1.0);
  S.scale = s;
  const std::vector<StampedPose> est = applyTransform(S, gt);
  AteConfig sim3;
  sim3.alignment = AlignmentType::kSim3;
  const AteResult a = computeAte(gt, est, sim3);
  EXPECT_NEAR(a.alignment.scale, 1.0 / s, 1e-12);
  EXPECT_LT(a.translation_m.rmse, 1e-9);
  const AteResult rigid = computeAte(gt, est);
  EXPECT_GT(rigid.translation_m.rmse, 0.1);
  EXPECT_DOUBLE_EQ(rigid.alignment.scale, 1.0);
}

TEST(TrajectoryEvalTest, RpeOfConstantPerStepErrorEqualsThatError) {
  const std::vector<StampedPose> gt = helix(80);
  // Each estimated step is the true step followed by the same small error D:
  // P_i^-1 P_{i+1} = (Q_i^-1 Q_{i+1}) D, so E = D for every consecutive pair.
  const SE3 D = SE3::exp((Vector6d() << 0.006, -0.008, 0.0, 0.0, 0.0087266, 0.0).finished());
  std::vector<StampedPose> est = {gt[0]};
  for (size_t i = 1; i < gt.size(); ++i) {
    est.push_back({gt[i].t, est.back().T * (gt[i - 1].T.inverse() * gt[i].T) * D});
  }
  for (bool all_pairs : {false, true}) {
    RpeConfig config;
    config.all_pairs = all_pairs;
    const RpeResult r = computeRpe(gt, est, config);
    EXPECT_EQ(r.pairs.size(), 79u);
    EXPECT_NEAR(r.translation_m.rmse, D.translation().norm(), 1e-12);
    EXPECT_NEAR(r.translation_m.min, D.translation().norm(), 1e-12);
    EXPECT_NEAR(r.translation_m.max, D.translation().norm(), 1e-12);
    EXPECT_NEAR(r.rotation_deg.rmse, D.angle() * kRadToDeg, 1e-9);
    EXPECT_NEAR(r.rotation_deg.max, D.angle() * kRadToDeg, 1e-9);
  }
  // The ATE of such a drifting estimate grows: it is not zero even after alignment.
  EXPECT_GT(computeAte(gt, est).translation_m.rmse, 0.01);
}

TEST(TrajectoryEvalTest, DriftIsTranslationErrorPerMetre) {
  // Straight line, 5 cm per frame; the estimate moves 5.1 cm per frame.
  std::vector<StampedPose> gt, est;
  for (int i = 0; i < 40; ++i) {
    gt.push_back({i / 30.0, SE3::fromTranslation(Eigen::Vector3d(0.05 * i, 0.0, 0.0))});
    est.push_back({i / 30.0, SE3::fromTranslation(Eigen::Vector3d(0.051 * i, 0.0, 0.0))});
  }
  RpeConfig config;
  config.delta = 10;
  const RpeResult r = computeRpe(gt, est, config);
  ASSERT_EQ(r.pairs.size(), 3u);
  EXPECT_NEAR(r.translation_m.rmse, 0.01, 1e-12);
  EXPECT_NEAR(r.path_lengths_m[0], 0.5, 1e-12);
  EXPECT_NEAR(r.drift_percent.mean, 2.0, 1e-9);
  EXPECT_NEAR(r.drift_percent.max, 2.0, 1e-9);
  // A reference that does not move has no drift figure.
  const std::vector<StampedPose> still(5, StampedPose{});
  std::vector<StampedPose> still_t = still;
  for (int i = 0; i < 5; ++i) still_t[i].t = i;
  EXPECT_EQ(computeRpe(still_t, still_t).drift_percent.count, 0u);
}

TEST(TrajectoryEvalTest, RpePairsInFramesSecondsAndMetres) {
  std::vector<StampedPose> line;
  for (int i = 0; i < 10; ++i) {
    line.push_back({10.0 + 0.1 * i, SE3::fromTranslation(Eigen::Vector3d(0.2 * i, 0.0, 0.0))});
  }
  RpeConfig c;
  c.delta = 2;
  using Pairs = std::vector<std::pair<size_t, size_t>>;
  EXPECT_EQ(rpePairs(line, c), (Pairs{{0, 2}, {2, 4}, {4, 6}, {6, 8}}));
  c.all_pairs = true;
  EXPECT_EQ(rpePairs(line, c).size(), 8u);
  EXPECT_EQ(rpePairs(line, c).back(), std::make_pair(size_t{7}, size_t{9}));

  c = RpeConfig();
  c.delta_unit = RpeDeltaUnit::kMeters;
  c.delta = 0.59;  // 3 steps of 0.2 m
  EXPECT_EQ(rpePairs(line, c), (Pairs{{0, 3}, {3, 6}, {6, 9}}));
  c.all_pairs = true;
  c.delta = 0.6;
  const Pairs all_m = rpePairs(line, c);
  EXPECT_EQ(all_m.size(), 7u);
  EXPECT_EQ(all_m[0], std::make_pair(size_t{0}, size_t{3}));

  c = RpeConfig();
  c.delta_unit = RpeDeltaUnit::kSeconds;
  c.delta = 0.3;
  EXPECT_EQ(rpePairs(line, c), (Pairs{{0, 3}, {3, 6}, {6, 9}}));
  c.all_pairs = true;
  EXPECT_EQ(rpePairs(line, c).size(), 7u);
  // A 0.5 s gap: no pose near t + 0.3 s, so the chain resumes after the gap.
  std::vector<StampedPose> gappy = {line[0], line[1], line[2]};
  for (int i = 0; i < 4; ++i) gappy.push_back({10.8 + 0.1 * i, line[3].T});
  c.all_pairs = false;
  EXPECT_EQ(rpePairs(gappy, c), (Pairs{{3, 6}}));

  c = RpeConfig();
  c.delta = 1.5;
  EXPECT_THROW(rpePairs(line, c), std::invalid_argument);
  c.delta = 0.0;
  EXPECT_THROW(rpePairs(line, c), std::invalid_argument);
  c.delta = 20;
  EXPECT_TRUE(rpePairs(line, c).empty());
  EXPECT_THROW(computeRpe(line, line, c), std::invalid_argument);
}

TEST(TrajectoryEvalTest, AssociationWithDroppedAndShiftedStamps) {
  const std::vector<StampedPose> gt = helix(90);
  std::vector<StampedPose> est;
  for (size_t i = 0; i < gt.size(); ++i) {
    if (i % 3 == 1) continue;                                      // dropped
    est.push_back({gt[i].t + (i % 2 ? 0.004 : -0.003), gt[i].T});  // jittered
  }
  const AssociatedTrajectories a = associateTrajectories(gt, est);
  ASSERT_EQ(a.size(), est.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a.estimate_index[k], k);
    EXPECT_EQ(a.reference_index[k] % 3 == 1, false);
    EXPECT_LT(translationDistance(a.reference[k].T, a.estimate[k].T), 1e-15);
  }
  EXPECT_LT(computeAte(a).translation_m.max, 1e-12);

  AssociationConfig tight;
  tight.max_dt_s = 0.0035;  // drops the +4 ms ones
  EXPECT_LT(associateTrajectories(gt, est, tight).size(), est.size());

  // A constant clock offset of 15.5 frames: nothing matches until it is given.
  const double shift = 15.5 / 30.0;
  std::vector<StampedPose> late = est;
  for (auto& p : late) p.t += shift;
  EXPECT_EQ(associateTrajectories(gt, late).size(), 0u);
  AssociationConfig offset;
  offset.offset_s = -shift;
  EXPECT_EQ(associateTrajectories(gt, late, offset).size(), est.size());

  AssociationConfig bad;
  bad.max_dt_s = -1.0;
  EXPECT_THROW(associateTrajectories(gt, est, bad), std::invalid_argument);
}

TEST(TrajectoryEvalTest, EvoStyleAssociationMayReusePoses) {
  // Two estimate stamps 2 ms either side of one reference stamp.
  const std::vector<StampedPose> ref = {
      {1.0, SE3()}, {1.1, SE3()}, {1.2, SE3()}, {1.3, SE3()}, {1.4, SE3()}};
  const std::vector<StampedPose> est = {{0.998, SE3()}, {1.002, SE3()}, {1.3, SE3()}};
  // One-to-one: reference 1.0 goes to one of them only.
  const AssociatedTrajectories one = associateTrajectories(ref, est);
  ASSERT_EQ(one.size(), 2u);
  EXPECT_EQ(one.reference_index[0], 0u);
  EXPECT_EQ(one.reference_index[1], 3u);
  // evo: each pose of the shorter list (the estimate) takes its nearest
  // reference pose, so reference 1.0 is used twice.
  AssociationConfig evo;
  evo.one_to_one = false;
  const AssociatedTrajectories a = associateTrajectories(ref, est, evo);
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a.reference_index, (std::vector<size_t>{0, 0, 3}));
  EXPECT_EQ(a.estimate_index, (std::vector<size_t>{0, 1, 2}));
  // With the reference shorter, evo starts from it: nearest estimate, upper
  // neighbour when it is strictly closer.
  const std::vector<StampedPose> est2 = {{0.997, SE3()}, {1.002, SE3()}, {1.1, SE3()},
                                         {1.2, SE3()},   {1.3, SE3()},   {1.4, SE3()}};
  const AssociatedTrajectories b = associateTrajectories(ref, est2, evo);
  ASSERT_EQ(b.size(), 5u);
  EXPECT_EQ(b.estimate_index[0], 1u);
  EXPECT_EQ(b.estimate_index[4], 5u);
}

TEST(TrajectoryEvalTest, RejectsMismatchedOrTooSmallInput) {
  const std::vector<StampedPose> gt = helix(10);
  const std::vector<StampedPose> shorter(gt.begin(), gt.begin() + 5);
  EXPECT_THROW(computeAte(gt, shorter), std::invalid_argument);
  EXPECT_THROW(computeRpe(gt, shorter), std::invalid_argument);
  const std::vector<StampedPose> none_poses;
  EXPECT_THROW(computeAte(none_poses, none_poses), std::invalid_argument);
  const std::vector<StampedPose> two(gt.begin(), gt.begin() + 2);
  EXPECT_THROW(computeAte(two, two), std::invalid_argument);  // cannot align 2 poses
  AteConfig none;
  none.alignment = AlignmentType::kNone;
  EXPECT_NO_THROW(computeAte(two, two, none));
  EXPECT_EQ(parseRpeDeltaUnit("m"), RpeDeltaUnit::kMeters);
  EXPECT_THROW(parseRpeDeltaUnit("miles"), std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion
