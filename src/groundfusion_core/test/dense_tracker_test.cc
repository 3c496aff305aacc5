#include "groundfusion_core/tracking/dense_tracker.h"

#include <gtest/gtest.h>

#include <cmath>

#include "groundfusion_core/mapping/surfel_map.h"
#include "synthetic_scene.h"

namespace groundfusion {
namespace {

using test::poseFrom;
using test::SyntheticScene;

constexpr double kDeg = M_PI / 180.0;

// A prediction taken straight from an exact rendering (no map involved).
ModelPrediction exactPrediction(const RgbdFrame& f, const PinholeCamera& cam, const SE3& T_W_C) {
  ModelPrediction p;
  p.camera = cam;
  p.T_W_C = T_W_C;
  p.depth = f.depth.clone();
  p.vertices = depthToVertexMap(f.depth, cam);
  p.normals = vertexToNormalMap(p.vertices, 0.05f);
  p.intensity = f.intensity.clone();
  p.index = cv::Mat(f.depth.size(), CV_32SC1, cv::Scalar(-1));
  p.valid_pixels = cv::countNonZero(f.depth > 0.0f);
  return p;
}

TrackingFrame trackingFrame(const RgbdFrame& f, const PinholeCamera& cam, int levels) {
  return buildTrackingFrame(f.depth, f.intensity, cam, levels);
}

struct Motion {
  Eigen::Vector3d t;
  Eigen::Vector3d w;
};

// Translations up to 5 cm, rotations up to 5 degrees, about mixed axes.
std::vector<Motion> testMotions() {
  return {
      {{0.05, 0.0, 0.0}, {0.0, 0.0, 0.0}},
      {{0.0, 0.0, 0.0}, {0.0, 5.0 * kDeg, 0.0}},
      {{0.02, -0.03, 0.035}, Eigen::Vector3d(1, 2, -1).normalized() * 5.0 * kDeg},
      {{-0.035, 0.02, -0.035}, Eigen::Vector3d(-2, 1, 3).normalized() * 4.0 * kDeg},
      {{0.0, 0.05, 0.0}, {5.0 * kDeg, 0.0, 0.0}},
  };
}

void expectPoseNear(const SE3& est, const SE3& truth, double max_t_m, double max_r_deg) {
  EXPECT_LT(translationDistance(est, truth), max_t_m)
      << "translation error " << translationDistance(est, truth) * 1000 << " mm";
  EXPECT_LT(rotationDistance(est, truth) / kDeg, max_r_deg)
      << "rotation error " << rotationDistance(est, truth) / kDeg << " deg";
}

TEST(DenseTrackerTest, RecoversKnownMotionAgainstExactPrediction) {
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  const SE3 T_W_R = poseFrom({0.1, -0.1, 0.2}, {0.02, -0.05, 0.01});
  const RgbdFrame ref = scene.render(cam, T_W_R, 0.0);
  const auto pyr = buildPredictionPyramid(exactPrediction(ref, cam, T_W_R), 3);
  DenseTracker tracker{DenseTrackerConfig()};
  for (const Motion& m : testMotions()) {
    const SE3 T_W_C = T_W_R * poseFrom(m.t, m.w);
    const RgbdFrame cur = scene.render(cam, T_W_C, 1.0);
    const TrackingResult r = tracker.track(trackingFrame(cur, cam, 3), pyr, T_W_R, T_W_R);
    ASSERT_TRUE(r.ok()) << r.message;
    expectPoseNear(r.T_W_C, T_W_C, 1e-3, 0.1);
    EXPECT_GT(r.health.icp_inlier_ratio, 0.5);
    EXPECT_GT(r.health.min_eigenvalue, 0.0);
    EXPECT_EQ(r.health.weak_axes_mask, 0) << r.health.weakAxesString();
  }
}

TEST(DenseTrackerTest, RecoversKnownMotionFrameToModel) {
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  const SE3 T_W_R;
  const RgbdFrame ref = scene.render(cam, T_W_R, 0.0);
  const TrackingFrame ref_tf = trackingFrame(ref, cam, 3);
  DenseTracker tracker{DenseTrackerConfig()};
  for (const Motion& m : testMotions()) {
    SurfelMap map{SurfelMapConfig()};
    map.fuse(ref_tf.vertices[0], ref_tf.normals[0], ref.rgb, cam, T_W_R, 0.0, 0, nullptr);
    const ModelPrediction pred = map.predict(cam, T_W_R);
    ASSERT_GT(pred.valid_pixels, cam.width * cam.height * 9 / 10);
    const auto pyr = buildPredictionPyramid(pred, 3);
    const SE3 T_W_C = T_W_R * poseFrom(m.t, m.w);
    const RgbdFrame cur = scene.render(cam, T_W_C, 1.0);
    const TrackingResult r = tracker.track(trackingFrame(cur, cam, 3), pyr, T_W_R, T_W_R);
    ASSERT_TRUE(r.ok()) << r.message;
    expectPoseNear(r.T_W_C, T_W_C, 1e-3, 0.1);
  }
}

TEST(DenseTrackerTest, IcpOnlyAndNoRobustKernelAlsoConverge) {
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  const SE3 T_W_R;
  const RgbdFrame ref = scene.render(cam, T_W_R, 0.0);
  const auto pyr = buildPredictionPyramid(exactPrediction(ref, cam, T_W_R), 3);
  const SE3 T_W_C = poseFrom({0.03, 0.01, -0.02}, {0.0, 0.03, 0.02});
  const RgbdFrame cur = scene.render(cam, T_W_C, 1.0);
  DenseTrackerConfig c;
  c.w_rgb = 0.0;
  c.robust_kernel = RobustKernel::kNone;
  const TrackingResult r = DenseTracker(c).track(trackingFrame(cur, cam, 3), pyr, T_W_R, T_W_R);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.health.rgb_inliers, 0);
  expectPoseNear(r.T_W_C, T_W_C, 1e-3, 0.1);
}

TEST(DenseTrackerTest, ReportsWeakDirectionsOfAPlane) {
  // A single fronto-parallel wall constrains only tz, rx, ry with ICP alone.
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::plane({0, 0, -1}, -2.0);
  const SE3 T_W_R;
  const RgbdFrame ref = scene.render(cam, T_W_R, 0.0);
  const auto pyr = buildPredictionPyramid(exactPrediction(ref, cam, T_W_R), 3);
  DenseTrackerConfig c;
  c.w_rgb = 0.0;
  const SE3 T_W_C = SE3::fromTranslation({0, 0, 0.02});
  const RgbdFrame cur = scene.render(cam, T_W_C, 1.0);
  const TrackingResult r = DenseTracker(c).track(trackingFrame(cur, cam, 3), pyr, T_W_R, T_W_R);
  const int kTx = 1, kTy = 2, kRz = 32;
  EXPECT_EQ(r.health.weak_directions.size(), 3u);
  EXPECT_TRUE(r.health.weak_axes_mask & kTx) << r.health.weakAxesString();
  EXPECT_TRUE(r.health.weak_axes_mask & kTy) << r.health.weakAxesString();
  EXPECT_TRUE(r.health.weak_axes_mask & kRz) << r.health.weakAxesString();
  EXPECT_FALSE(r.health.weak_axes_mask & 4) << "tz is observed: " << r.health.weakAxesString();
  EXPECT_GT(r.health.condition_number, 1e3);
  // The observed direction is still right.
  EXPECT_NEAR(r.T_W_C.translation().z(), 0.02, 1e-3);
}

// Records calls and, optionally, pulls the estimate to a fixed pose with a prior.
class RecordingHook : public TrackingHook {
 public:
  explicit RecordingHook(double prior_weight) : prior_weight_(prior_weight) {}
  void augmentSystem(const TrackingIteration& it, const SE3& T_R_C, Matrix6d* H,
                     Vector6d* b) override {
    ++augment_calls;
    levels_seen |= 1 << it.level;
    if (prior_weight_ > 0.0) {
      // Prior residual r = log(T_R_C * target^-1) ~ xi_now; J = I (left twist).
      const Vector6d r = (T_R_C * target.inverse()).log();
      *H += prior_weight_ * Matrix6d::Identity();
      *b -= prior_weight_ * r;
    }
  }
  SE3 afterUpdate(const TrackingIteration& it, const SE3& T_R_C_vis) override {
    ++update_calls;
    last_xi = it.xi;
    return T_R_C_vis;
  }
  int augment_calls = 0, update_calls = 0, levels_seen = 0;
  Vector6d last_xi = Vector6d::Zero();
  SE3 target = SE3::fromTranslation({0.1, 0.0, 0.0});

 private:
  double prior_weight_;
};

TEST(DenseTrackerTest, HookIsCalledEveryIterationAndItsPriorActs) {
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  const SE3 T_W_R;
  const RgbdFrame ref = scene.render(cam, T_W_R, 0.0);
  const auto pyr = buildPredictionPyramid(exactPrediction(ref, cam, T_W_R), 3);
  const SE3 T_W_C = SE3::fromTranslation({0.02, 0.0, 0.0});
  const TrackingFrame cur = trackingFrame(scene.render(cam, T_W_C, 1.0), cam, 3);
  DenseTracker tracker{DenseTrackerConfig()};

  RecordingHook passive(0.0);
  const TrackingResult r1 = tracker.track(cur, pyr, T_W_R, T_W_R, &passive);
  ASSERT_TRUE(r1.ok()) << r1.message;
  EXPECT_EQ(passive.augment_calls, r1.health.total_iterations);
  EXPECT_EQ(passive.update_calls, r1.health.total_iterations);
  EXPECT_EQ(passive.levels_seen, 7);
  expectPoseNear(r1.T_W_C, T_W_C, 1e-3, 0.1);

  // An overwhelming prior at 10 cm wins over the visual evidence at 2 cm.
  RecordingHook strong(1e12);
  const TrackingResult r2 = tracker.track(cur, pyr, T_W_R, T_W_R, &strong);
  EXPECT_NEAR(r2.T_R_C.translation().x(), 0.1, 1e-3);

  // afterUpdate can replace the estimate: pin it to the initial guess.
  class PinHook : public TrackingHook {
   public:
    SE3 afterUpdate(const TrackingIteration& it, const SE3&) override { return it.T_R_C_initial; }
  } pin;
  const SE3 guess = SE3::fromTranslation({0.0, 0.01, 0.0});
  const TrackingResult r3 = tracker.track(cur, pyr, T_W_R, guess, &pin);
  expectPoseNear(r3.T_W_C, guess, 1e-9, 1e-6);
}

TEST(DenseTrackerTest, StartsFromTheInitialGuess) {
  // 12 cm of motion: too far to converge from identity on a 3-level pyramid
  // with few iterations, fine from a guess 1 cm off.
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  const SE3 T_W_R;
  const RgbdFrame ref = scene.render(cam, T_W_R, 0.0);
  const auto pyr = buildPredictionPyramid(exactPrediction(ref, cam, T_W_R), 3);
  const SE3 T_W_C = poseFrom({0.12, 0.0, 0.05}, {0.0, 0.08, 0.0});
  const TrackingFrame cur = trackingFrame(scene.render(cam, T_W_C, 1.0), cam, 3);
  DenseTracker tracker{DenseTrackerConfig()};
  const SE3 guess = poseFrom({0.11, 0.0, 0.05}, {0.0, 0.075, 0.0});
  const TrackingResult r = tracker.track(cur, pyr, T_W_R, guess);
  ASSERT_TRUE(r.ok()) << r.message;
  expectPoseNear(r.T_W_C, T_W_C, 1e-3, 0.1);
}

TEST(DenseTrackerTest, EmptyOrMismatchedReferenceIsReportedNotThrown) {
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  const TrackingFrame cur = trackingFrame(scene.render(cam, SE3(), 1.0), cam, 3);
  DenseTracker tracker{DenseTrackerConfig()};
  TrackingResult r = tracker.track(cur, {}, SE3(), SE3());
  EXPECT_EQ(r.status, TrackingStatus::kNoPrediction);
  EXPECT_FALSE(r.message.empty());
  // A reference with no surface at all: too few inliers.
  ModelPrediction empty = exactPrediction(scene.render(cam, SE3(), 0.0), cam, SE3());
  empty.depth.setTo(0.0f);
  empty.vertices.setTo(cv::Scalar::all(std::numeric_limits<float>::quiet_NaN()));
  empty.normals.setTo(cv::Scalar::all(std::numeric_limits<float>::quiet_NaN()));
  r = tracker.track(cur, buildPredictionPyramid(empty, 3), SE3(), SE3());
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(r.status == TrackingStatus::kDegenerate ||
              r.status == TrackingStatus::kTooFewInliers)
      << toString(r.status);
}

TEST(DenseTrackerTest, ConfigValidationNamesTheField) {
  DenseTrackerConfig c;
  c.iterations_per_level = {1, 2};
  try {
    DenseTracker t(c);
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("iterations_per_level"), std::string::npos);
  }
}

}  // namespace
}  // namespace groundfusion
