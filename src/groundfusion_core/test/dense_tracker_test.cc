#include "groundfusion_core/tracking/dense_tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "groundfusion_core/mapping/surfel_map.h"
#include "synthetic_scene.h"
#include "tracker_configs.h"

namespace groundfusion {
namespace {

using test::poseFrom;
using test::SyntheticScene;

constexpr double kDeg = M_PI / 180.0;

using test::exactPrediction;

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

// The photometric term as a fixed-weight sum with none of the refinements
// (noise ratio, affine brightness, gradient weights, edge band, consistency
// check, weak-direction weight): what the straightforward reference below
// accumulates, and the base the refinements' tests switch on one by one.
DenseTrackerConfig plainPhotometric() { return test::plainPhotometricTracker(); }

// The room seen from a reference pose, and the exact prediction's pyramid
// there: the reference of the tests that track known motions.
struct ExactRoom {
  PinholeCamera cam;
  SyntheticScene scene = SyntheticScene::room();
  SE3 T_W_R = poseFrom({0.1, -0.1, 0.2}, {0.02, -0.05, 0.01});
  std::vector<PredictionLevel> pyr =
      buildPredictionPyramid(exactPrediction(scene.render(cam, T_W_R, 0.0), cam, T_W_R), 3);
};

TEST(DenseTrackerTest, RecoversKnownMotionAgainstExactPrediction) {
  const ExactRoom room;
  const PinholeCamera& cam = room.cam;
  const SyntheticScene& scene = room.scene;
  const SE3& T_W_R = room.T_W_R;
  const std::vector<PredictionLevel>& pyr = room.pyr;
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

// convergence_level_scale: the coarse levels stop at their own scale's
// thresholds (fewer iterations there), and the finest level still lands on
// the motion.
TEST(DenseTrackerTest, CoarseLevelsConvergeAtTheirOwnScale) {
  const ExactRoom room;
  DenseTrackerConfig fine, scaled;
  fine.iterations_per_level = scaled.iterations_per_level = {10, 10, 20};
  fine.convergence_level_scale = 1.0;
  scaled.convergence_level_scale = 4.0;
  int coarse_fine = 0, coarse_scaled = 0;
  for (const Motion& m : testMotions()) {
    const SE3 T_W_C = room.T_W_R * poseFrom(m.t, m.w);
    const TrackingFrame cur = trackingFrame(room.scene.render(room.cam, T_W_C, 1.0), room.cam, 3);
    const TrackingResult a = DenseTracker(fine).track(cur, room.pyr, room.T_W_R, room.T_W_R);
    const TrackingResult b = DenseTracker(scaled).track(cur, room.pyr, room.T_W_R, room.T_W_R);
    ASSERT_TRUE(a.ok() && b.ok()) << a.message << " / " << b.message;
    expectPoseNear(b.T_W_C, T_W_C, 1e-3, 0.1);
    coarse_fine += a.health.iterations[1] + a.health.iterations[2];
    coarse_scaled += b.health.iterations[1] + b.health.iterations[2];
  }
  EXPECT_LT(coarse_scaled, coarse_fine);
  DenseTrackerConfig bad;
  bad.convergence_level_scale = 0.5;
  EXPECT_THROW(DenseTracker{bad}, std::invalid_argument);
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

TEST(DenseTrackerTest, ExcessiveMotionIsTheStepFromTheGuess) {
  // 35 cm and 10 degrees from the reference, beyond the 0.3 m bound: a correct
  // estimate from a close guess (the odometry after dropped frames) is fine,
  // while a step of 1 cm from the guess fails a 5 mm bound.
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  const SE3 T_W_R;
  const RgbdFrame ref = scene.render(cam, T_W_R, 0.0);
  const auto pyr = buildPredictionPyramid(exactPrediction(ref, cam, T_W_R), 3);
  const SE3 T_W_C = poseFrom({0.30, 0.0, 0.18}, {0.0, 10.0 * kDeg, 0.0});
  const TrackingFrame cur = trackingFrame(scene.render(cam, T_W_C, 1.0), cam, 3);
  const SE3 guess = poseFrom({0.29, 0.0, 0.18}, {0.0, 9.7 * kDeg, 0.0});
  ASSERT_GT(T_W_C.translation().norm(), DenseTrackerConfig().max_motion_translation_m);
  const TrackingResult r = DenseTracker{DenseTrackerConfig()}.track(cur, pyr, T_W_R, guess);
  ASSERT_TRUE(r.ok()) << r.message;
  expectPoseNear(r.T_W_C, T_W_C, 1e-3, 0.1);

  DenseTrackerConfig strict;
  strict.max_motion_translation_m = 0.005;
  const TrackingResult s = DenseTracker{strict}.track(cur, pyr, T_W_R, guess);
  EXPECT_EQ(s.status, TrackingStatus::kExcessiveMotion) << s.message;
  EXPECT_NE(s.message.find("from the initial guess"), std::string::npos) << s.message;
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

// A reference rendered at half resolution (prediction_level 1): the finest
// level of the frame is aligned against the 320x240 level, and the motions
// are recovered as against the full-resolution reference. A reference level
// whose size is no power-of-two fraction of the frame's is refused.
TEST(DenseTrackerTest, FinestLevelTracksAgainstAHalfResolutionReference) {
  const ExactRoom room;
  const PinholeCamera half_cam = room.cam.level(1);
  ModelPrediction half =
      exactPrediction(room.scene.render(half_cam, room.T_W_R, 0.0), half_cam, room.T_W_R);
  half.camera = room.cam;
  half.render_level = 1;
  const std::vector<PredictionLevel> pyr = buildPredictionPyramid(half, 3);
  ASSERT_EQ(pyr[0].vertices.cols, half_cam.width);
  DenseTracker tracker{DenseTrackerConfig()};
  for (const Motion& m : testMotions()) {
    const SE3 T_W_C = room.T_W_R * poseFrom(m.t, m.w);
    const TrackingFrame cur = trackingFrame(room.scene.render(room.cam, T_W_C, 1.0), room.cam, 3);
    const TrackingResult r = tracker.track(cur, pyr, room.T_W_R, room.T_W_R);
    ASSERT_TRUE(r.ok()) << r.message;
    expectPoseNear(r.T_W_C, T_W_C, 1e-3, 0.1);
    EXPECT_GT(r.health.icp_inlier_ratio, 0.5);
  }
  std::vector<PredictionLevel> odd = room.pyr;
  cv::Mat cropped = odd[0].vertices(cv::Rect(0, 0, 600, 480));
  odd[0].vertices = cropped;
  const TrackingFrame cur = trackingFrame(room.scene.render(room.cam, room.T_W_R, 1.0), room.cam, 3);
  const TrackingResult r = tracker.track(cur, odd, room.T_W_R, room.T_W_R);
  EXPECT_EQ(r.status, TrackingStatus::kNoPrediction);
  EXPECT_NE(r.message.find("reference level 0 is 600x480"), std::string::npos) << r.message;
}

// Straightforward reference of the tracker's normal equations at T_R_C: the
// same per-pixel terms (float), accumulated one by one in double.
struct ReferenceSystem {
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  // The same sums over the absolute values of the terms: the scale against
  // which a summation error is measured (b and off-diagonals cancel).
  Matrix6d H_abs = Matrix6d::Zero();
  Vector6d b_abs = Vector6d::Zero();
  int n_icp = 0, n_rgb = 0;
};

ReferenceSystem referenceSystem(const TrackingFrame& frame, const PredictionLevel& ref, int level,
                                const SE3& T_R_C, const DenseTrackerConfig& c, int stride) {
  const cv::Mat& cur_v = frame.vertices[level];
  const cv::Mat& cur_n = frame.normals[level];
  const cv::Mat& cur_i = frame.intensity[level];
  const PinholeCamera& cam = ref.camera;
  const int rw = ref.vertices.cols, rh = ref.vertices.rows;
  const Eigen::Matrix3f R = T_R_C.rotation().cast<float>();
  const Eigen::Vector3f t = T_R_C.translation().cast<float>();
  const float fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;
  const float max_d2 = c.max_icp_distance_m * c.max_icp_distance_m;
  const float cos_max = std::cos(c.max_normal_angle_deg * M_PI / 180.0);
  const float noise_a = c.depth_noise_a_m, noise_b = c.depth_noise_b_per_m;
  const float sigma_1m = noise_a + noise_b * 0.36f;
  const bool huber = c.robust_kernel == RobustKernel::kHuber;
  const float d_icp = c.huber_icp_m, d_rgb = c.huber_rgb, rgb_dz = c.rgb_max_depth_diff_m;
  const float max_rgb = c.max_rgb_residual;
  const float min_g2 = c.min_rgb_gradient * c.min_rgb_gradient;
  auto huberWeight = [](float delta, float r) {
    return std::fabs(r) <= delta ? 1.0 : double(delta) / std::fabs(r);
  };
  Matrix6d H_icp = Matrix6d::Zero(), H_rgb = Matrix6d::Zero();
  Vector6d b_icp = Vector6d::Zero(), b_rgb = Vector6d::Zero();
  Matrix6d Ha_icp = Matrix6d::Zero(), Ha_rgb = Matrix6d::Zero();
  Vector6d ba_icp = Vector6d::Zero(), ba_rgb = Vector6d::Zero();
  double k2_sum = 0.0;
  ReferenceSystem out;
  auto valid = [](const cv::Vec3f& v) { return !std::isnan(v[2]); };
  for (int y = 0; y < cur_v.rows; y += stride) {
    for (int x = 0; x < cur_v.cols; x += stride) {
      const cv::Vec3f vc = cur_v.at<cv::Vec3f>(y, x);
      if (!valid(vc)) continue;
      const Eigen::Vector3f p = R * Eigen::Vector3f(vc[0], vc[1], vc[2]) + t;
      if (p.z() <= 1e-3f) continue;
      const float iz = 1.0f / p.z();
      const float u = fx * p.x() * iz + cx, v = fy * p.y() * iz + cy;
      if (!(u > -0.5f && v > -0.5f && u < rw - 0.5f && v < rh - 0.5f)) continue;
      const int ui = static_cast<int>(u + 0.5f), vi = static_cast<int>(v + 0.5f);
      const cv::Vec3f rv = ref.vertices.at<cv::Vec3f>(vi, ui);
      if (!valid(rv)) continue;
      const cv::Vec3f nc = cur_n.at<cv::Vec3f>(y, x);
      const cv::Vec3f rn = ref.normals.at<cv::Vec3f>(vi, ui);
      if (valid(nc) && valid(rn)) {
        const Eigen::Vector3f n(rn[0], rn[1], rn[2]);
        const Eigen::Vector3f d = p - Eigen::Vector3f(rv[0], rv[1], rv[2]);
        if (d.squaredNorm() <= max_d2 && n.dot(R * Eigen::Vector3f(nc[0], nc[1], nc[2])) >= cos_max) {
          const float dz = vc[2] - 0.4f;
          const float k = c.icp_noise_weighting ? sigma_1m / (noise_a + noise_b * dz * dz) : 1.0f;
          const float r = k * n.dot(d);
          Vector6d J;
          J << k * n.cast<double>(), k * p.cast<double>().cross(n.cast<double>());
          const double w = huber ? huberWeight(d_icp, r) : 1.0;
          H_icp += w * J * J.transpose();
          b_icp -= w * J * double(r);
          Ha_icp += w * (J * J.transpose()).cwiseAbs();
          ba_icp += w * (J * double(r)).cwiseAbs();
          k2_sum += double(k) * k;
          ++out.n_icp;
        }
      }
      if (c.w_rgb <= 0.0 || std::fabs(p.z() - rv[2]) > rgb_dz) continue;
      if (!(u >= 0.0f && v >= 0.0f)) continue;
      const int x0 = static_cast<int>(u), y0 = static_cast<int>(v);
      if (x0 + 1 >= rw || y0 + 1 >= rh) continue;
      if (!valid(ref.vertices.at<cv::Vec3f>(y0, x0)) || !valid(ref.vertices.at<cv::Vec3f>(y0, x0 + 1)) ||
          !valid(ref.vertices.at<cv::Vec3f>(y0 + 1, x0)) ||
          !valid(ref.vertices.at<cv::Vec3f>(y0 + 1, x0 + 1))) {
        continue;
      }
      const float ax = u - x0, ay = v - y0;
      const float w00 = (1 - ax) * (1 - ay), w10 = ax * (1 - ay), w01 = (1 - ax) * ay, w11 = ax * ay;
      auto bil = [&](const cv::Mat& m) {
        return w00 * m.at<float>(y0, x0) + w10 * m.at<float>(y0, x0 + 1) +
               w01 * m.at<float>(y0 + 1, x0) + w11 * m.at<float>(y0 + 1, x0 + 1);
      };
      const float gx = bil(ref.grad_x), gy = bil(ref.grad_y);
      if (gx * gx + gy * gy < min_g2) continue;
      const float r = bil(ref.intensity) - cur_i.at<float>(y, x);
      if (std::fabs(r) > max_rgb) continue;
      const Eigen::Vector3d pd = p.cast<double>();
      const double jx = gx * fx / pd.z(), jy = gy * fy / pd.z();
      const Eigen::Vector3d JT(jx, jy, -(jx * pd.x() + jy * pd.y()) / pd.z());
      const Eigen::Vector3d Jw = pd.cross(JT);
      Vector6d J;  // (not a comma initialiser: GCC 12 -Warray-bounds false positive with AVX)
      J << JT.x(), JT.y(), JT.z(), Jw.x(), Jw.y(), Jw.z();
      const double w = huber ? huberWeight(d_rgb, r) : 1.0;
      H_rgb += w * J * J.transpose();
      b_rgb -= w * J * double(r);
      Ha_rgb += w * (J * J.transpose()).cwiseAbs();
      ba_rgb += w * (J * double(r)).cwiseAbs();
      ++out.n_rgb;
    }
  }
  const double area = static_cast<double>(stride) * stride;
  const double icp_scale = k2_sum > 0.0 ? out.n_icp / k2_sum : 1.0;
  out.H = area * (icp_scale * H_icp + c.w_rgb * H_rgb);
  out.b = area * (icp_scale * b_icp + c.w_rgb * b_rgb);
  out.H_abs = area * (icp_scale * Ha_icp + c.w_rgb * Ha_rgb);
  out.b_abs = area * (icp_scale * ba_icp + c.w_rgb * ba_rgb);
  return out;
}

// Records the system and linearisation point of every iteration.
class SystemRecorder : public TrackingHook {
 public:
  struct Entry {
    int level, stride, icp_inliers, rgb_inliers;
    SE3 T_R_C;
    Matrix6d H;
    Vector6d b;
  };
  void augmentSystem(const TrackingIteration& it, const SE3& T_R_C, Matrix6d*, Vector6d*) override {
    entries.push_back({it.level, it.stride, it.icp_inliers, it.rgb_inliers, T_R_C, it.H, it.b});
  }
  std::vector<Entry> entries;
};

void expectSystemsMatchReference(const DenseTrackerConfig& c) {
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  const SE3 T_W_R = poseFrom({0.05, -0.02, 0.1}, {0.01, -0.02, 0.015});
  // Noisy depth (fixed seeds): the terms are random-looking, far from exact.
  const RgbdFrame ref = scene.render(cam, T_W_R, 0.0, 0.0005, 0.001, 7);
  const auto pyr = buildPredictionPyramid(exactPrediction(ref, cam, T_W_R), 3);
  const SE3 T_W_C = T_W_R * poseFrom({0.02, 0.01, -0.015}, {0.02, -0.01, 0.03});
  const TrackingFrame cur = trackingFrame(scene.render(cam, T_W_C, 1.0, 0.0005, 0.001, 11), cam, 3);
  SystemRecorder rec;
  const TrackingResult r = DenseTracker(c).track(cur, pyr, T_W_R, T_W_R, &rec);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_GE(rec.entries.size(), 3u);
  int levels_seen = 0, strides_seen = 0;
  for (const SystemRecorder::Entry& e : rec.entries) {
    levels_seen |= 1 << e.level;
    strides_seen |= 1 << e.stride;
    EXPECT_TRUE(e.stride == 1 || (e.level == 0 && e.stride == c.level0_stride) ||
                (e.level == 1 && e.stride == c.level1_stride));
    const ReferenceSystem s = referenceSystem(cur, pyr[e.level], e.level, e.T_R_C, c, e.stride);
    EXPECT_EQ(e.icp_inliers, s.n_icp) << "level " << e.level;
    EXPECT_EQ(e.rgb_inliers, s.n_rgb) << "level " << e.level;
    ASSERT_GT(s.n_icp, 1000);
    const double h_err = ((e.H - s.H).cwiseAbs().array() / s.H_abs.array()).maxCoeff();
    const double b_err = ((e.b - s.b).cwiseAbs().array() / s.b_abs.array()).maxCoeff();
    EXPECT_LT(h_err, 1e-6) << "level " << e.level;
    EXPECT_LT(b_err, 1e-6) << "level " << e.level;
  }
  EXPECT_EQ(levels_seen, 7);
  // Level 2 is always evaluated at every pixel (stride 1).
  EXPECT_EQ(strides_seen, (1 << 1) | (1 << c.level1_stride) | (1 << c.level0_stride));
}

TEST(DenseTrackerTest, NormalEquationsMatchAStraightforwardAccumulation) {
  DenseTrackerConfig c = plainPhotometric();
  c.level0_stride = 1;
  expectSystemsMatchReference(c);
  c.robust_kernel = RobustKernel::kNone;
  c.icp_noise_weighting = false;
  expectSystemsMatchReference(c);
  c = plainPhotometric();
  c.level0_stride = 2;  // strided level-0 iterations, then a full-resolution one
  expectSystemsMatchReference(c);
  c.level0_stride = 3;
  c.level0_final_full = false;
  expectSystemsMatchReference(c);
  c.level1_stride = 1;  // the second level at full resolution
  expectSystemsMatchReference(c);
  c.level1_stride = 3;
  expectSystemsMatchReference(c);
}

TEST(DenseTrackerTest, Level0StrideTwoStillRecoversKnownMotion) {
  const ExactRoom room;
  const PinholeCamera& cam = room.cam;
  const SyntheticScene& scene = room.scene;
  const SE3& T_W_R = room.T_W_R;
  const std::vector<PredictionLevel>& pyr = room.pyr;
  DenseTrackerConfig c;
  c.level0_stride = 2;
  c.level0_final_full = false;  // every level-0 iteration strided
  DenseTracker tracker(c);
  for (const Motion& m : testMotions()) {
    const SE3 T_W_C = T_W_R * poseFrom(m.t, m.w);
    const RgbdFrame cur = scene.render(cam, T_W_C, 1.0);
    const TrackingResult r = tracker.track(trackingFrame(cur, cam, 3), pyr, T_W_R, T_W_R);
    ASSERT_TRUE(r.ok()) << r.message;
    expectPoseNear(r.T_W_C, T_W_C, 1e-3, 0.1);
    // Inliers and their ratio refer to the evaluated quarter of the pixels.
    EXPECT_GT(r.health.icp_inlier_ratio, 0.5);
    EXPECT_LT(r.health.icp_inliers, cam.width * cam.height / 4 + 1);
    EXPECT_EQ(r.health.weak_axes_mask, 0) << r.health.weakAxesString();
    // With the final full-resolution iteration (the default) the health is
    // full resolution again.
    c.level0_final_full = true;
    const TrackingResult f =
        DenseTracker(c).track(trackingFrame(cur, cam, 3), pyr, T_W_R, T_W_R);
    ASSERT_TRUE(f.ok()) << f.message;
    expectPoseNear(f.T_W_C, T_W_C, 1e-3, 0.1);
    EXPECT_GT(f.health.icp_inliers, cam.width * cam.height / 4);
    c.level0_final_full = false;
  }
}

// The packed photometric records match the separate images, and levels
// built by hand without them (the tracker derives them) track identically.
TEST(DenseTrackerTest, PhotometricRecordsMatchTheImagesAndAreDerivedWhenMissing) {
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  const SE3 T_W_R = poseFrom({0.05, -0.02, 0.1}, {0.01, -0.02, 0.015});
  const RgbdFrame ref = scene.render(cam, T_W_R, 0.0, 0.0005, 0.001, 7);
  const auto pyr = buildPredictionPyramid(exactPrediction(ref, cam, T_W_R), 3);
  int footprints = 0, holes = 0;
  for (const PredictionLevel& lv : pyr) {
    ASSERT_EQ(lv.photometric.type(), CV_32FC4);
    ASSERT_EQ(lv.photometric.size(), lv.vertices.size());
    const cv::Mat derived = packPhotometric(lv);
    EXPECT_EQ(cv::norm(derived, lv.photometric, cv::NORM_INF), 0.0);
    const int w = lv.vertices.cols, h = lv.vertices.rows;
    auto valid = [&](int y, int x) { return !std::isnan(lv.vertices.at<cv::Vec3f>(y, x)[2]); };
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const cv::Vec4f p = lv.photometric.at<cv::Vec4f>(y, x);
        ASSERT_EQ(p[0], lv.intensity.at<float>(y, x));
        ASSERT_EQ(p[1], lv.grad_x.at<float>(y, x));
        ASSERT_EQ(p[2], lv.grad_y.at<float>(y, x));
        const bool q = x + 1 < w && y + 1 < h && valid(y, x) && valid(y, x + 1) &&
                       valid(y + 1, x) && valid(y + 1, x + 1);
        ASSERT_EQ(p[3], q ? 1.0f : 0.0f) << x << "," << y;
        footprints += q;
        holes += !q;
      }
    }
  }
  EXPECT_GT(footprints, 100000);
  EXPECT_GT(holes, 1000);  // borders and the occlusion edges of the room

  const SE3 T_W_C = T_W_R * poseFrom({0.02, 0.01, -0.015}, {0.02, -0.01, 0.03});
  const TrackingFrame cur = trackingFrame(scene.render(cam, T_W_C, 1.0, 0.0005, 0.001, 11), cam, 3);
  std::vector<PredictionLevel> bare = pyr;
  for (PredictionLevel& lv : bare) lv.photometric = cv::Mat();
  DenseTracker tracker{DenseTrackerConfig()};
  const TrackingResult a = tracker.track(cur, pyr, T_W_R, T_W_R);
  const TrackingResult b = tracker.track(cur, bare, T_W_R, T_W_R);
  ASSERT_TRUE(a.ok()) << a.message;
  ASSERT_TRUE(b.ok()) << b.message;
  EXPECT_EQ((a.T_W_C.matrix() - b.T_W_C.matrix()).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(a.health.rgb_inliers, b.health.rgb_inliers);
  EXPECT_GT(a.health.rgb_inliers, 1000);
  // A hand-made level without gradients: reported, not thrown.
  bare[1].grad_x = cv::Mat();
  const TrackingResult c = tracker.track(cur, bare, T_W_R, T_W_R);
  EXPECT_EQ(c.status, TrackingStatus::kNoPrediction);
  EXPECT_NE(c.message.find("grad_x"), std::string::npos) << c.message;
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

TEST(DenseTrackerTest, NewPhotometricKeysAreValidated) {
  auto expectRefused = [](DenseTrackerConfig c, const std::string& key) {
    try {
      DenseTracker t(c);
      ADD_FAILURE() << "expected an exception for " << key;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  DenseTrackerConfig c;
  c.rgb_affine_max_gain = 0.5;
  expectRefused(c, "rgb_affine_max_gain");
  c = DenseTrackerConfig();
  c.rgb_gradient_scale = -1.0;
  expectRefused(c, "rgb_gradient_scale");
  c = DenseTrackerConfig();
  c.rgb_edge_band_px = 40;
  expectRefused(c, "rgb_edge_band_px");
  c = DenseTrackerConfig();
  c.rgb_consistency_chi2 = std::numeric_limits<double>::infinity();
  expectRefused(c, "rgb_consistency_chi2");
}

// The current frame of the room, T_W_C from T_W_R, its intensity remapped by
// `edit` (misregistration, exposure), tracked against an exact prediction.
struct PhotometricCase {
  PinholeCamera cam;
  SE3 T_W_R = poseFrom({0.05, -0.02, 0.1}, {0.01, -0.02, 0.015});
  SE3 T_W_C = T_W_R * poseFrom({0.02, 0.01, -0.015}, {0.02, -0.01, 0.03});
  std::vector<PredictionLevel> pyr;
  TrackingFrame cur;
  template <typename Edit>
  explicit PhotometricCase(Edit edit) {
    const SyntheticScene scene = SyntheticScene::room();
    const RgbdFrame ref = scene.render(cam, T_W_R, 0.0, 0.0005, 0.001, 7);
    pyr = buildPredictionPyramid(exactPrediction(ref, cam, T_W_R), 3);
    RgbdFrame c = scene.render(cam, T_W_C, 1.0, 0.0005, 0.001, 11);
    edit(&c.intensity);
    cur = trackingFrame(c, cam, 3);
  }
  TrackingResult track(const DenseTrackerConfig& c) const {
    return DenseTracker(c).track(cur, pyr, T_W_R, T_W_R);
  }
  double error_m(const TrackingResult& r) const { return translationDistance(r.T_W_C, T_W_C); }
};

TEST(DenseTrackerTest, AffineBrightnessAbsorbsAnExposureChange) {
  // The current frame exposed darker and offset: I' = 0.7 I + 0.1.
  const PhotometricCase k([](cv::Mat* i) { *i = *i * 0.7 + 0.1; });
  DenseTrackerConfig c = plainPhotometric();
  c.rgb_affine = true;
  const TrackingResult on = k.track(c);
  ASSERT_TRUE(on.ok()) << on.message;
  // Towards the model's exposure (gain 1 / 0.7, bias -0.1 / 0.7; a least-
  // squares fit against the smoother, interpolated prediction comes out
  // lower, as any joint fit of the same error would).
  EXPECT_GT(on.health.rgb_gain, 1.25);
  EXPECT_LT(on.health.rgb_gain, 1.5);
  EXPECT_LT(on.health.rgb_bias, -0.06);
  EXPECT_GT(on.health.rgb_bias, -0.2);
  c.rgb_affine = false;
  const TrackingResult off = k.track(c);
  EXPECT_DOUBLE_EQ(off.health.rgb_gain, 1.0);
  // Without the model most photometric residuals are the exposure change,
  // and they pull the pose.
  EXPECT_GT(off.health.rgb_rmse, 3.0 * on.health.rgb_rmse);
  EXPECT_LT(k.error_m(on), 1.5e-3);
  EXPECT_LT(k.error_m(on), 0.5 * k.error_m(off))
      << "with the model " << k.error_m(on) * 1e3 << " mm, without " << k.error_m(off) * 1e3 << " mm";
}

TEST(DenseTrackerTest, NoiseWeightingFollowsTheMeasuredIntensityNoise) {
  DenseTrackerConfig c = plainPhotometric();
  c.rgb_weighting = RgbWeighting::kNoise;
  c.w_rgb = 0.1;
  const PhotometricCase clean([](cv::Mat*) {});
  const TrackingResult a = clean.track(c);
  ASSERT_TRUE(a.ok()) << a.message;
  DenseTrackerConfig icp_only = c;
  icp_only.w_rgb = 0.0;
  // The noisy depth of the case leaves ICP alone a few mm off; the
  // photometric term, weighted by the measured noise, corrects most of it.
  EXPECT_LT(clean.error_m(a), 0.5 * clean.error_m(clean.track(icp_only)));
  // Intensity noise of 0.04 (fixed seed): the photometric term counts less.
  const PhotometricCase noisy([](cv::Mat* i) {
    cv::Mat n(i->size(), CV_32FC1);
    cv::RNG rng(3);
    rng.fill(n, cv::RNG::NORMAL, 0.0, 0.04);
    *i += n;
  });
  const TrackingResult b = noisy.track(c);
  ASSERT_TRUE(b.ok()) << b.message;
  EXPECT_GT(a.health.rgb_weight, 0.0);
  EXPECT_LT(b.health.rgb_weight, 0.5 * a.health.rgb_weight)
      << "clean " << a.health.rgb_weight << ", noisy " << b.health.rgb_weight;
  // Fixed weighting reports w_rgb itself.
  c.rgb_weighting = RgbWeighting::kFixed;
  EXPECT_DOUBLE_EQ(clean.track(c).health.rgb_weight, 0.1);
}

TEST(DenseTrackerTest, ConsistencyCheckLowersAMisregisteredColour) {
  // Colour shifted 3 px to the right of the depth (a misregistration).
  const PhotometricCase k([](cv::Mat* i) {
    cv::Mat shifted;
    const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 3, 0, 1, 0);
    cv::warpAffine(*i, shifted, M, i->size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    *i = shifted;
  });
  DenseTrackerConfig c = plainPhotometric();
  c.w_rgb = 0.1;
  const TrackingResult off = k.track(c);
  ASSERT_TRUE(off.ok()) << off.message;
  EXPECT_DOUBLE_EQ(off.health.rgb_consistency_factor, 1.0);
  c.rgb_consistency_chi2 = 10.0;
  const TrackingResult on = k.track(c);
  ASSERT_TRUE(on.ok()) << on.message;
  EXPECT_GT(on.health.rgb_consistency_chi2, 0.0);
  EXPECT_LT(on.health.rgb_consistency_factor, 0.5);
  EXPECT_LT(k.error_m(on), 0.5 * k.error_m(off))
      << "with the check " << k.error_m(on) * 1e3 << " mm, without " << k.error_m(off) * 1e3 << " mm";
  // Registered colour passes the check untouched.
  const PhotometricCase aligned([](cv::Mat*) {});
  EXPECT_GT(aligned.track(c).health.rgb_consistency_factor, 0.9);
}

TEST(DenseTrackerTest, TheColourCarriesTheDirectionsAPlaneLeavesFree) {
  // A textured wall, the camera moved 2 cm sideways and up: ICP sees tz, rx,
  // ry only; along tx, ty, rz the photometric system gets
  // rgb_weak_direction_weight instead of w_rgb.
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::plane({0, 0, -1}, -2.0);
  const SE3 T_W_R;
  const auto pyr = buildPredictionPyramid(exactPrediction(scene.render(cam, T_W_R, 0.0), cam, T_W_R), 3);
  const SE3 T_W_C = SE3::fromTranslation({0.02, -0.015, 0.01});
  const TrackingFrame cur = trackingFrame(scene.render(cam, T_W_C, 1.0, 0.0005, 0.001, 5), cam, 3);
  auto firstSystem = [&](const DenseTrackerConfig& c, TrackingResult* r) {
    SystemRecorder rec;
    *r = DenseTracker(c).track(cur, pyr, T_W_R, T_W_R, &rec);
    EXPECT_FALSE(rec.entries.empty());
    return rec.entries.empty() ? Matrix6d(Matrix6d::Zero()) : rec.entries.front().H;
  };
  DenseTrackerConfig c = plainPhotometric();
  c.w_rgb = 0.0;
  TrackingResult r_icp, r_low, r_weak;
  const Matrix6d H_icp = firstSystem(c, &r_icp);
  c.w_rgb = 0.001;
  const Matrix6d H_low = firstSystem(c, &r_low);
  c.rgb_weak_direction_weight = 0.1;
  const Matrix6d H_weak = firstSystem(c, &r_weak);
  // The same linearisation point: H_low = H_icp + w H_rgb, and the weak
  // weight adds (0.1 - w) P H_rgb P, P the projector onto ICP's weak directions.
  const EigenAnalysis ea = analyseSystem(H_icp, c.weak_eigenvalue_ratio);
  ASSERT_EQ(ea.weak_count, 3);
  Matrix6d P = Matrix6d::Zero();
  for (int i = 0; i < 3; ++i) P += ea.eigenvectors.col(i) * ea.eigenvectors.col(i).transpose();
  const Matrix6d H_rgb = (H_low - H_icp) / 0.001;
  const Matrix6d expected = H_low + (0.1 - 0.001) * (P * H_rgb * P);
  EXPECT_LT((H_weak - expected).norm(), 1e-6 * expected.norm());
  // ... which raises the photometric information along the weak block 100-fold.
  EXPECT_NEAR((P * (H_weak - H_icp) * P).trace() / (P * (H_low - H_icp) * P).trace(), 100.0, 1e-3);
  ASSERT_TRUE(r_weak.ok()) << r_weak.message;
  EXPECT_LT(translationDistance(r_weak.T_W_C, T_W_C), 2e-3);
  EXPECT_NEAR(r_weak.T_W_C.translation().z(), 0.01, 1e-3);
}

TEST(DenseTrackerTest, EdgeMaskLeavesOutABandAroundDepthSteps) {
  // A step from 1 m to 2 m at x = 100 and a hole at (300, 50).
  cv::Mat d(120, 400, CV_32FC1, cv::Scalar(1.0f));
  d.colRange(100, 400).setTo(2.0f);
  d.at<float>(50, 300) = 0.0f;
  const cv::Mat m = photometricEdgeMask(d, 3, 0.03);
  ASSERT_EQ(m.type(), CV_8UC1);
  EXPECT_EQ(m.at<uint8_t>(60, 95), 255);
  EXPECT_EQ(m.at<uint8_t>(60, 96), 0);   // within 3 px of the edge pixel 99
  EXPECT_EQ(m.at<uint8_t>(60, 102), 0);
  EXPECT_EQ(m.at<uint8_t>(60, 103), 255);
  EXPECT_EQ(m.at<uint8_t>(50, 302), 0);  // beside the hole
  EXPECT_EQ(m.at<uint8_t>(50, 304), 255);
  // A slanted plane (1 % per pixel) is no edge at 3 %.
  cv::Mat slope(50, 50, CV_32FC1);
  for (int x = 0; x < 50; ++x) slope.col(x).setTo(1.0f + 0.01f * x);
  EXPECT_EQ(cv::countNonZero(photometricEdgeMask(slope, 3, 0.03)(cv::Rect(0, 0, 46, 46))), 46 * 46);
  // The tracker then uses fewer photometric pixels, and still converges.
  const PhotometricCase k([](cv::Mat*) {});
  DenseTrackerConfig c = plainPhotometric();
  const TrackingResult all = k.track(c);
  c.rgb_edge_band_px = 4;
  const TrackingResult masked = k.track(c);
  ASSERT_TRUE(masked.ok()) << masked.message;
  EXPECT_LT(masked.health.rgb_inliers, all.health.rgb_inliers);
  EXPECT_GT(masked.health.rgb_inliers, all.health.rgb_inliers / 3);
  EXPECT_LT(k.error_m(masked), 1e-3);
}

}  // namespace
}  // namespace groundfusion
