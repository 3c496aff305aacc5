#include "groundfusion_core/pipeline/visual_front_end.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "groundfusion_core/eval/trajectory_eval.h"
#include "groundfusion_core/io/tum_dataset.h"
#include "synthetic_scene.h"
#include "test_data.h"

namespace groundfusion {
namespace {

using test::poseFrom;
using test::SyntheticScene;

VisualFrontEndConfig syntheticConfig() {
  VisualFrontEndConfig c;
  c.camera = PinholeCamera();
  return c;
}

SE3 syntheticPose(int i) {
  const double s = i / 30.0;
  return poseFrom({0.3 * s, -0.05 * std::sin(2 * s), 0.2 * s}, {0.02 * s, 0.25 * s, 0.03 * s});
}

TEST(VisualFrontEndTest, TracksASyntheticSequence) {
  VisualFrontEnd p(syntheticConfig());
  const SyntheticScene room = SyntheticScene::room();
  const int frames = 30;
  std::vector<StampedPose> gt, est;
  for (int i = 0; i < frames; ++i) {
    const SE3 T = syntheticPose(i);
    // Depth noise sigma(z) = 1 mm + 0.5 mm * z^2 (8 mm at the 3.8 m back wall).
    const RgbdFrame f = room.render(p.config().camera, T, i / 30.0, 0.001, 0.0005, 50 + i);
    // The pipeline's world is the first camera.
    const VisualFrameResult r = p.process(f);
    ASSERT_TRUE(r.ok()) << "frame " << i << ": " << r.message;
    EXPECT_EQ(r.frame_index, i);
    EXPECT_EQ(r.tracked, i > 0);
    gt.push_back({f.timestamp_s, syntheticPose(0).inverse() * T});
    est.push_back({f.timestamp_s, r.T_W_C});
    EXPECT_GT(r.times.total_ms, 0.0);
    if (i > 0) {
      EXPECT_GT(r.tracking.health.icp_inlier_ratio, 0.5);
      EXPECT_GT(r.tracking.health.total_iterations, 0);
    }
  }
  const AteResult ate = computeAte(gt, est, AteConfig{AlignmentType::kNone});
  std::printf("synthetic sequence: ATE rmse %.3f mm, max %.3f mm\n",
              ate.translation_m.rmse * 1e3, ate.translation_m.max * 1e3);
  EXPECT_LT(ate.translation_m.max, 0.003);
  EXPECT_LT(ate.rotation_deg.max, 0.2);
  EXPECT_EQ(p.trajectory().size(), static_cast<size_t>(frames));
}

TEST(VisualFrontEndTest, BadFramesAreReportedAndSkippedWithTheMapUnchanged) {
  VisualFrontEnd p(syntheticConfig());
  const PinholeCamera& cam = p.config().camera;
  const SyntheticScene room = SyntheticScene::room();
  RgbdFrame good = room.render(cam, SE3(), 1.0);
  ASSERT_TRUE(p.process(good).ok());
  const uint64_t gen = p.map().generation();
  const size_t surfels = p.map().active().size();
  auto unchanged = [&]() {
    EXPECT_EQ(p.map().generation(), gen);
    EXPECT_EQ(p.map().active().size(), surfels);
    EXPECT_EQ(p.trajectory().size(), 1u);
  };

  RgbdFrame zeros = room.render(cam, SE3(), 2.0);
  zeros.depth.setTo(0.0f);
  VisualFrameResult r = p.process(zeros);
  EXPECT_EQ(r.status, FrameStatus::kInvalidDepth);
  EXPECT_NE(r.message.find("valid depth"), std::string::npos) << r.message;
  EXPECT_TRUE(r.rejected());
  unchanged();

  RgbdFrame nans = room.render(cam, SE3(), 2.0);
  nans.depth.setTo(std::numeric_limits<float>::quiet_NaN());
  r = p.process(nans);
  EXPECT_EQ(r.status, FrameStatus::kInvalidDepth);
  unchanged();

  RgbdFrame small = room.render(cam, SE3(), 2.0);
  cv::resize(good.rgb, small.rgb, cv::Size(320, 240));
  r = p.process(small);
  EXPECT_EQ(r.status, FrameStatus::kSizeMismatch);
  EXPECT_NE(r.message.find("320x240"), std::string::npos) << r.message;
  unchanged();

  RgbdFrame grey = room.render(cam, SE3(), 2.0);
  grey.rgb = cv::Mat(480, 640, CV_8UC1, cv::Scalar(3));
  r = p.process(grey);
  EXPECT_EQ(r.status, FrameStatus::kInvalidColour);
  unchanged();

  RgbdFrame old = room.render(cam, SE3(), 0.5);
  r = p.process(old);
  EXPECT_EQ(r.status, FrameStatus::kTimestampOutOfOrder);
  EXPECT_NE(r.message.find("not after"), std::string::npos) << r.message;
  unchanged();
  RgbdFrame same = room.render(cam, SE3(), 1.0);
  EXPECT_EQ(p.process(same).status, FrameStatus::kTimestampOutOfOrder);
  unchanged();

  // A good frame after all that is processed normally.
  r = p.process(room.render(cam, poseFrom({0.01, 0, 0}, {0, 0, 0}), 3.0));
  EXPECT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.frame_index, 1);
  EXPECT_NEAR(r.T_W_C.translation().x(), 0.01, 1e-3);
}

TEST(VisualFrontEndTest, TrackingFailureIsReportedAndNotFused) {
  // An inlier-ratio requirement no real frame meets makes every tracking
  // fail deterministically; the pipeline must then keep the map and pose.
  VisualFrontEndConfig c = syntheticConfig();
  c.tracker.min_inlier_ratio = 0.999;
  VisualFrontEnd p(c);
  const PinholeCamera& cam = p.config().camera;
  const SyntheticScene room = SyntheticScene::room();
  ASSERT_TRUE(p.process(room.render(cam, SE3(), 0.0)).ok());
  const uint64_t gen = p.map().generation();
  const SE3 guess = SE3::fromTranslation({0.01, 0.0, 0.0});
  const VisualFrameResult r = p.process(room.render(cam, guess, 0.1), &guess);
  EXPECT_EQ(r.status, FrameStatus::kTrackingFailed);
  EXPECT_EQ(r.tracking.status, TrackingStatus::kTooFewInliers);
  EXPECT_NE(r.message.find("too_few_inliers"), std::string::npos) << r.message;
  EXPECT_FALSE(r.rejected());
  EXPECT_EQ(p.map().generation(), gen);
  EXPECT_FALSE(p.trajectory().back().tracked_ok);
  EXPECT_LT(translationDistance(r.T_W_C, guess), 1e-12);  // pose = the initial guess
  EXPECT_GT(r.tracking.health.icp_inlier_ratio, 0.5);     // health still reported
}

TEST(VisualFrontEndTest, ProcessOptionsSkipTrackingOrFusion) {
  VisualFrontEnd p(syntheticConfig());
  const PinholeCamera& cam = p.config().camera;
  const SyntheticScene room = SyntheticScene::room();
  ASSERT_TRUE(p.process(room.render(cam, SE3(), 0.0)).ok());
  // Not fused: the map stays as it is, but the frame is tracked.
  VisualFrontEnd::ProcessOptions no_fuse;
  no_fuse.fuse = false;
  const uint64_t gen = p.map().generation();
  const SE3 T1 = SE3::fromTranslation({0.01, 0.0, 0.0});
  VisualFrameResult r = p.process(room.render(cam, T1, 0.1), nullptr, nullptr, no_fuse);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_TRUE(r.tracked);
  EXPECT_EQ(p.map().generation(), gen);
  EXPECT_LT(translationDistance(r.T_W_C, T1), 1e-3);
  EXPECT_LT(translationDistance(p.lastPrediction().T_W_C, r.T_W_C), 1e-12);
  // Not tracked: the frame is placed at the guess and fused there.
  VisualFrontEnd::ProcessOptions no_track;
  no_track.track = false;
  const SE3 guess = SE3::fromTranslation({0.05, 0.0, 0.0});
  r = p.process(room.render(cam, guess, 0.2), &guess, nullptr, no_track);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_FALSE(r.tracked);
  EXPECT_LT(translationDistance(r.T_W_C, guess), 1e-12);
  EXPECT_NE(p.map().generation(), gen);
}

TEST(VisualFrontEndTest, TumFr1XyzAteWithinHalfACentimetre) {
  std::string dir;
  GF_REQUIRE_SHARED_DATA("tum_fr1_xyz_first37", dir);
  const TumDataset ds = TumDataset::load(dir);
  VisualFrontEndConfig c;
  c.camera = ds.camera();
  VisualFrontEnd p(c);
  std::vector<StampedPose> est;
  for (size_t i = 0; i < ds.size(); ++i) {
    const VisualFrameResult r = p.process(ds.loadFrame(i));
    ASSERT_TRUE(r.ok()) << "frame " << i << ": " << r.message;
    est.push_back({r.timestamp_s, r.T_W_C});
  }
  const AssociatedTrajectories a = associateTrajectories(ds.groundTruthAtPairs(), est);
  ASSERT_GE(a.size(), 30u);
  const AteResult ate = computeAte(a);
  std::printf("TUM fr1/xyz first 37: ATE rmse %.3f cm over %zu poses\n",
              ate.translation_m.rmse * 100, a.size());
  EXPECT_LE(ate.translation_m.rmse, 0.005);
}

}  // namespace
}  // namespace groundfusion
