#include "groundfusion_core/system/slam_system.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "groundfusion_core/config/config_reader.h"
#include "groundfusion_core/eval/trajectory_eval.h"
#include "synthetic_drive.h"
#include "tracker_configs.h"
#include "synthetic_scene.h"

namespace groundfusion {
namespace {

using test::SyntheticScene;

// The camera looks straight ahead from 1.0 m above a base that drives forward
// at 0.3 m/s and yaws gently (synthetic_drive.h).
using test::basePose;
using test::extrinsic;
using test::groundTruthCamera;

PinholeCamera smallCamera() { return test::halfKinectCamera(); }

SlamSystemConfig systemConfig(FusionMode mode) {
  SlamSystemConfig c;
  c.front_end.camera = smallCamera();
  c.front_end.min_valid_pixels = 500;
  c.fusion.mode = mode;
  // The photometric term as a fixed-weight sum: these tests' thresholds are
  // set on this small, noise-free synthetic scene's frame-to-frame
  // disagreement (d up to ~2 mm). The shipped refinements (noise-ratio weight,
  // a 4 px depth-edge band on this 160-pixel-wide image, ...) were chosen on
  // real and realistic data (bench/results/tracking_ablation.md) and are
  // tested in dense_tracker_test; here they leave d up to ~3 mm.
  c.front_end.tracker = test::plainPhotometricTracker(c.front_end.tracker);
  return c;
}

// Odometry with a 3 % scale error on the distance driven (a realistic wheel
// error), 50 Hz, up to `t_end`.
OdometrySample odometryAt(double t) {
  const SE3 T = basePose(t);
  OdometrySample s;
  s.t = t;
  s.x = 1.03 * T.translation().x();
  s.y = 1.03 * T.translation().y();
  s.yaw = so3Log(T.rotation()).z();
  return s;
}

// Feeds the exact odometry of a base path (50 Hz) from *next_t up to t_end.
template <class BasePath>
void feedExactOdometry(SlamSystem& s, const BasePath& base, double t_end, double* next_t) {
  while (*next_t <= t_end + 1e-9) {
    const SE3 T = base(*next_t);
    OdometrySample o;
    o.t = *next_t;
    o.x = T.translation().x();
    o.y = T.translation().y();
    o.yaw = so3Log(T.rotation()).z();
    s.addOdometry(o);
    *next_t += 0.02;
  }
}

class SlamSystemTest : public ::testing::Test {
 protected:
  RgbdFrame frameAt(double t) const {
    return room_.render(smallCamera(), groundTruthCamera(t), t, 0.001, 0.0015,
                        static_cast<uint32_t>(1000 * t + 1));
  }
  // Feeds odometry up to t (inclusive), as it would arrive before the image.
  void feedOdometry(SlamSystem& s, double t) {
    while (next_odo_t_ <= t + 1e-9) {
      s.addOdometry(odometryAt(next_odo_t_));
      next_odo_t_ += 0.02;
    }
  }
  double ateOf(const SlamSystem& s) const {
    std::vector<StampedPose> gt;
    for (const StampedPose& p : s.trajectory()) gt.push_back({p.t, groundTruthCamera(p.t)});
    return computeAte(gt, s.trajectory(), AteConfig{AlignmentType::kNone}).translation_m.rmse;
  }
  SyntheticScene room_ = SyntheticScene::room();
  double next_odo_t_ = 0.0;
};

// A 10 m jump in the odometry (a teleport, an odometry reset) whose first
// sample of the new segment falls exactly on an image stamp, the previous
// image being in the old segment: the motion between the two segments is
// never used (fault: the camera went 10 m with it and a second copy of the
// map was built there); tracking goes on visually, then on the new segment.
TEST_F(SlamSystemTest, AnOdometryJumpNeverMovesTheCamera) {
  for (FusionMode mode : {FusionMode::kAdaptive, FusionMode::kOdometry}) {
    SlamSystem s(systemConfig(mode), extrinsic());
    // The new segment starts at the sample of 0.52 s; the image of 0.5333 s
    // lies inside it (0.52-0.54 s), the one of 0.5 s inside the old one.
    const double t_jump = 0.51;
    const double t_first_after = 16 / 30.0;
    auto jumped = [&](double t) {
      OdometrySample o = odometryAt(t);
      if (t >= t_jump - 1e-9) o.x += 10.0;
      return o;
    };
    double next_t = 0.0;
    bool jump_frame_seen = false;
    for (int i = 0; i < 24; ++i) {
      const double t = i / 30.0;
      while (next_t <= t + 0.03 + 1e-9) {
        s.addOdometry(jumped(next_t));
        next_t += 0.02;
      }
      const SlamFrameResult r = s.processFrame(frameAt(t));
      // As ateOf(): the system's world is the ground truth's at the start.
      const double err = (r.T_W_C.translation() - groundTruthCamera(t).translation()).norm();
      EXPECT_LT(err, 0.05) << toString(mode) << " frame " << i << " at " << t << " s is " << err << " m off";
      if (std::abs(t - t_first_after) < 1e-9) {
        jump_frame_seen = true;
        EXPECT_FALSE(r.odometry_used) << toString(mode);
        EXPECT_NE(r.odometry_message.find("segment"), std::string::npos) << r.odometry_message;
      }
    }
    EXPECT_TRUE(jump_frame_seen);
    EXPECT_GE(s.odometry().jumpCount(), 1);
  }
}

TEST_F(SlamSystemTest, AdaptiveFusionKeepsVisualAccuracyWhenOdometryIsGood) {
  // The same frames tracked visually, with adaptive fusion and on odometry.
  auto run = [&](FusionMode mode, double* max_weight, bool paper_weight = false) {
    SlamSystemConfig config = systemConfig(mode);
    if (paper_weight) {  // a = s d alone, with a small s
      config.fusion.weight_min = 0.0;
      config.fusion.balance_scale = 10.0;
    }
    SlamSystem s(config, extrinsic());
    next_odo_t_ = 0.0;
    for (int i = 0; i < 30; ++i) {
      const double t = i / 30.0;
      feedOdometry(s, t + 0.03);  // odometry arrives before the image is processed
      const SlamFrameResult r = s.processFrame(frameAt(t));
      EXPECT_EQ(r.state, TrackingState::kTracking) << i << ": " << r.front_end.message;
      if (i > 0 && mode != FusionMode::kVisual) {
        EXPECT_TRUE(r.odometry_used) << r.odometry_message;
        *max_weight = std::max(*max_weight, r.fusion.weight);
      }
    }
    EXPECT_EQ(s.stats().failures, 0);
    return ateOf(s);
  };
  double w_visual = 0.0, w_adaptive = 0.0, w_paper = 0.0, w_odometry = 0.0;
  const double ate_visual = run(FusionMode::kVisual, &w_visual);
  const double ate_adaptive = run(FusionMode::kAdaptive, &w_adaptive);
  const double ate_paper = run(FusionMode::kAdaptive, &w_paper, true);
  const double ate_odometry = run(FusionMode::kOdometry, &w_odometry);
  std::printf("ATE visual %.2f mm, adaptive %.2f mm (max weight %.3f), adaptive with a = 10 d %.2f mm "
              "(max weight %.3f), odometry %.2f mm\n",
              ate_visual * 1e3, ate_adaptive * 1e3, w_adaptive, ate_paper * 1e3, w_paper, ate_odometry * 1e3);
  // A 3 % odometry error is a fraction of a mm per frame: no clear
  // disagreement is seen (the weight stays small with a = 10 d; with the
  // shipped a_min = 0.1 the ramp acts on this small synthetic scene's
  // frame-to-frame noise, d up to ~2 mm, but never reaches a_max), and the
  // result is not pulled towards the odometry's drift.
  EXPECT_LT(w_paper, 0.2);
  EXPECT_LT(w_adaptive, FusionConfig().weight_max);
  EXPECT_LT(ate_paper, ate_visual * 1.2 + 0.001);
  EXPECT_LT(ate_adaptive, ate_visual * 1.2 + 0.001);
  EXPECT_LT(ate_adaptive, 0.5 * ate_odometry);
}

// A blank wall ahead (beyond the paper): the images fix the distance to the
// wall and the two tilts, nothing else. The base drives straight at it with a
// 3 % scale error in its odometry. With the weak directions alone taken from
// odometry (shipped), the distance stays visual and correct; with the whole
// motion taken from odometry while degenerate, the 3 % error of the distance
// driven goes into the pose.
TEST_F(SlamSystemTest, AdaptiveTakesOnlyTheWeakDirectionsFromOdometryOnABlankWall) {
  const SyntheticScene wall = SyntheticScene::plane(Eigen::Vector3d(0, 0, 1), 1.5, false);
  const auto base = [](double t) { return SE3::fromXYYaw(0.3 * t, 0.0, 0.0); };
  const auto truth = [&](double t) {
    return extrinsic().inverse() * base(0.0).inverse() * base(t) * extrinsic();
  };
  auto run = [&](bool weak_directions_only, int* degenerate_frames) {
    SlamSystemConfig config = systemConfig(FusionMode::kAdaptive);
    config.fusion.weak_directions_only = weak_directions_only;
    SlamSystem s(config, extrinsic());
    double next_t = 0.0;
    *degenerate_frames = 0;
    SlamFrameResult r;
    for (int i = 0; i < 30; ++i) {
      const double t = i / 30.0;
      while (next_t <= t + 0.03 + 1e-9) {
        OdometrySample o;
        o.t = next_t;
        o.x = 1.03 * base(next_t).translation().x();
        s.addOdometry(o);
        next_t += 0.02;
      }
      r = s.processFrame(wall.render(smallCamera(), truth(t), t, 0.001, 0.0015, 7 + i));
      EXPECT_NE(r.state, TrackingState::kLost) << i << ": " << r.front_end.message;
      if (r.fusion.degenerate_iterations > 0) ++(*degenerate_frames);
    }
    // The camera's error along its optical axis (towards the wall) at the end.
    const double t_end = 29 / 30.0;
    return (truth(t_end).inverse() * r.T_W_C).translation().z();
  };
  int degenerate_directions = 0, degenerate_whole = 0;
  const double err_directions = run(true, &degenerate_directions);
  const double err_whole = run(false, &degenerate_whole);
  std::printf("error towards the wall after 0.29 m: weak directions from odometry %.2f mm, the "
              "whole motion %.2f mm (degenerate frames %d, %d)\n",
              err_directions * 1e3, err_whole * 1e3, degenerate_directions, degenerate_whole);
  EXPECT_GE(degenerate_directions, 25);
  EXPECT_GE(degenerate_whole, 25);
  EXPECT_GT(std::abs(err_whole), 0.006);  // ~3 % of 0.29 m from the odometry
  EXPECT_LT(std::abs(err_directions), 0.002);
}

// A base held in place while its wheels keep turning (a chair leg, a carpet
// edge): the odometry reports 0.2 m/s, the camera stands still, the images are
// healthy. The paper's weight follows the disagreement and pushes the camera
// forward with the wheels; the source monitor convicts the odometry from the
// images within a few frames, names the fault and tracks visually until the
// two agree again.
TEST_F(SlamSystemTest, AStuckBaseIsNamedAndItsSpinningWheelsDoNotMoveTheCamera) {
  auto run = [&](bool monitor, std::vector<std::string>* events, int* stuck_frames) {
    SlamSystemConfig config = systemConfig(FusionMode::kAdaptive);
    config.sources.enabled = monitor;
    SlamSystem s(config, extrinsic());
    // The base drives 0.5 s, is held 1.5 s (its wheels spinning), drives on.
    auto truth_x = [](double t) { return 0.2 * (std::min(t, 0.5) + std::max(0.0, t - 2.0)); };
    auto wheels_x = [](double t) { return 0.2 * t; };
    auto camera = [&](double t) {
      return extrinsic().inverse() * SE3::fromXYYaw(truth_x(t), 0.0, 0.0) * extrinsic();
    };
    double next_t = 0.0, worst = 0.0;
    *stuck_frames = 0;
    for (int i = 0; i < 75; ++i) {
      const double t = i / 30.0;
      while (next_t <= t + 0.03 + 1e-9) {
        OdometrySample o;
        o.t = next_t;
        o.x = wheels_x(next_t);
        s.addOdometry(o);
        next_t += 0.02;
      }
      const SlamFrameResult r =
          s.processFrame(room_.render(smallCamera(), camera(t), t, 0.001, 0.0015, 100 + i));
      EXPECT_EQ(r.state, TrackingState::kTracking) << i << ": " << r.front_end.message;
      events->insert(events->end(), r.events.begin(), r.events.end());
      if (r.faults & kFaultStuck) ++(*stuck_frames);
      worst = std::max(worst, (camera(t).inverse() * r.T_W_C).translation().norm());
    }
    return worst;
  };
  std::vector<std::string> events, paper_events;
  int stuck = 0, paper_stuck = 0;
  const double err = run(true, &events, &stuck);
  const double err_paper = run(false, &paper_events, &paper_stuck);
  std::printf("largest camera error while the base is held: monitored %.2f mm (%d frames stuck), the "
              "paper's rule %.2f mm\n", err * 1e3, stuck, err_paper * 1e3);
  EXPECT_GT(err_paper, 0.03);  // the wheels pushed the camera
  // At most the push of the frames before the conviction (a_max of one
  // frame's 6.7 mm of wheel motion each); then vision pulls the pose back.
  EXPECT_LT(err, 0.008);
  EXPECT_GE(stuck, 35);        // of the 45 held frames
  EXPECT_EQ(paper_stuck, 0);
  auto has = [&](const std::string& text) {
    return std::any_of(events.begin(), events.end(), [&](const std::string& e) { return e.find(text) != e.npos; });
  };
  EXPECT_TRUE(has("fault stuck started at 0.5"));
  EXPECT_TRUE(has("fault stuck ended at 2."));
}

// A base lifted and put down elsewhere with the camera covered meanwhile: the
// lift is named, tracking is lost, and nothing is fused at a guessed pose (the
// map's surfels stay as they were) until vision re-acquires the map.
TEST_F(SlamSystemTest, ALiftedBaseIsNamedAndTheMapIsNotExtendedAtAGuess) {
  SlamSystem s(systemConfig(FusionMode::kAdaptive), extrinsic());
  auto camera_at = [&](double x) { return extrinsic().inverse() * SE3::fromXYYaw(x, 0.0, 0.0) * extrinsic(); };
  auto odometry = [&](double t) {
    OdometrySample o;
    o.t = t;
    o.x = std::min(t, 0.5) * 0.2;  // the wheels stop at the lift (0.5 s)
    return o;
  };
  double next_t = 0.0;
  auto feed = [&](double t) {
    for (; next_t <= t + 0.03 + 1e-9; next_t += 0.02) s.addOdometry(odometry(next_t));
  };
  SlamFrameResult r;
  for (int i = 0; i < 15; ++i) {
    feed(i / 30.0);
    r = s.processFrame(room_.render(smallCamera(), camera_at(0.2 * i / 30.0), i / 30.0, 0.001, 0.0015, 200 + i));
  }
  const size_t surfels = s.map().stats().active + s.map().stats().inactive;
  bool named = false;
  for (int i = 15; i < 40; ++i) {  // covered: no depth, the wheels still
    feed(i / 30.0);
    RgbdFrame covered = room_.render(smallCamera(), camera_at(0.1), i / 30.0);
    covered.depth.setTo(0.0f);
    r = s.processFrame(covered);
    named |= (r.faults & kFaultLifted) != 0;
  }
  EXPECT_TRUE(named);
  EXPECT_EQ(r.state, TrackingState::kLost);
  // Put down 0.6 m on: too far for tracking to re-acquire from the last pose.
  for (int i = 40; i < 60; ++i) {
    feed(i / 30.0);
    r = s.processFrame(room_.render(smallCamera(), camera_at(0.7), i / 30.0, 0.001, 0.0015, 300 + i));
    EXPECT_TRUE(r.faults & kFaultLifted) << i;
    EXPECT_FALSE(r.fused) << i;
  }
  EXPECT_EQ(s.map().stats().active + s.map().stats().inactive, surfels);
}

TEST_F(SlamSystemTest, AdaptiveWeightFallsAfterDroppedFrames) {
  // Frames 10-13 are dropped: frame 14's odometry motion spans five camera
  // periods, over which the odometry's error grows while the visual estimate,
  // tracked against the map, does not. Its adaptive weight falls to
  // a_n / (a_n + 5 (1 - a_n)) (interval_power 1); the frames around it keep
  // one period's weight, and tracking carries on through the gap.
  // The floor is pinned at 0.5 (shipped: 0.1), above this synthetic scene's
  // frame-to-frame d (up to ~2 mm, a = 200 d < 0.5), so that agreement gives
  // the floor exactly and the fall after the gap is the interval's alone.
  SlamSystemConfig config = systemConfig(FusionMode::kAdaptive);
  config.fusion.weight_min = 0.5;
  SlamSystem s(config, extrinsic());
  std::vector<double> weight(30, -1.0), periods(30, -1.0);
  for (int i = 0; i < 30; ++i) {
    if (i >= 10 && i <= 13) continue;
    const double t = i / 30.0;
    feedOdometry(s, t + 0.03);
    const SlamFrameResult r = s.processFrame(frameAt(t));
    EXPECT_EQ(r.state, TrackingState::kTracking) << i << ": " << r.front_end.message;
    weight[i] = r.fusion.weight;
    periods[i] = r.fusion.interval_periods;
  }
  std::printf("weight before the gap %.3f (n %.2f), after %.3f (n %.2f), next %.3f (n %.2f)\n", weight[9],
              periods[9], weight[14], periods[14], weight[15], periods[15]);
  EXPECT_NEAR(periods[9], 1.0, 1e-6);
  EXPECT_NEAR(periods[14], 5.0, 1e-6);
  EXPECT_NEAR(periods[15], 1.0, 1e-6);
  const double a_n = weight[9];  // agreement: the floor a_min
  EXPECT_EQ(a_n, config.fusion.weight_min);
  EXPECT_NEAR(weight[14], a_n / (a_n + 5.0 * (1.0 - a_n)), 0.01);
  EXPECT_EQ(weight[15], a_n);
  EXPECT_EQ(s.stats().failures, 0);
  EXPECT_LT(ateOf(s), 0.005);
}

TEST_F(SlamSystemTest, TrackOnlyFramesLeaveTheMapAndReferenceAndStayAccurate) {
  // A caller behind real time tracks every other frame only: those frames are
  // neither fused nor rendered (map untouched), the next frame is tracked
  // against the older reference, and the poses stay as accurate as when every
  // frame updates the map. Adaptive fusion: the odometry motion must be taken
  // from the reference frame's time, not the skipped frame's.
  auto run = [&](bool skip) {
    SlamSystem s(systemConfig(FusionMode::kAdaptive), extrinsic());
    next_odo_t_ = 0.0;
    for (int i = 0; i < 30; ++i) {
      const double t = i / 30.0;
      feedOdometry(s, t + 0.03);
      const bool update = !skip || i % 2 == 0;
      const size_t surfels_before = s.map().active().size();
      const uint64_t generation_before = s.map().generation();
      const SlamFrameResult r = s.processFrame(frameAt(t), update);
      EXPECT_EQ(r.state, TrackingState::kTracking) << i << ": " << r.front_end.message;
      EXPECT_EQ(r.fused, update) << i;
      if (!update) {
        EXPECT_TRUE(r.front_end.tracked) << i;
        EXPECT_EQ(s.map().active().size(), surfels_before) << i;
        EXPECT_EQ(s.map().generation(), generation_before) << i;
      }
    }
    EXPECT_EQ(s.stats().failures, 0);
    EXPECT_EQ(s.stats().frames_track_only, skip ? 15 : 0);
    return ateOf(s);
  };
  const double ate_every = run(false);
  const double ate_skip = run(true);
  std::printf("ATE every frame fused %.2f mm, every other frame track-only %.2f mm\n",
              ate_every * 1e3, ate_skip * 1e3);
  EXPECT_LT(ate_skip, 1.5 * ate_every + 0.001);
}

TEST_F(SlamSystemTest, OdometryModePlacesFramesOnOdometry) {
  SlamSystem s(systemConfig(FusionMode::kOdometry), extrinsic());
  for (int i = 0; i < 10; ++i) {
    const double t = i / 30.0;
    feedOdometry(s, t + 0.03);  // interpolated, not extrapolated: exact
    const SlamFrameResult r = s.processFrame(frameAt(t));
    ASSERT_TRUE(r.fused) << r.front_end.message;
    if (i > 0) {
      // The pose is the odometry camera pose, scale error included.
      EXPECT_LT((r.T_W_C.matrix() - r.T_W_C_odometry.matrix()).norm(), 1e-9) << i;
      EXPECT_FALSE(r.front_end.tracked);
    }
  }
}

TEST_F(SlamSystemTest, LostVisionIsCarriedOnOdometryNotFusedAndRecovered) {
  SlamSystem s(systemConfig(FusionMode::kAdaptive), extrinsic());
  const SyntheticScene wall = SyntheticScene::plane(Eigen::Vector3d(1, 0, -0.3).normalized(), -0.6);
  size_t surfels_before = 0;
  int lost_frames = 0;
  for (int i = 0; i < 30; ++i) {
    const double t = i / 30.0;
    feedOdometry(s, t);
    // Frames 10..13: the view is a single plane far from the map (a
    // pedestrian filling the view): vision cannot track them.
    const bool blocked = i >= 10 && i < 14;
    const RgbdFrame f = blocked ? wall.render(smallCamera(), SE3(), t) : frameAt(t);
    if (i == 10) surfels_before = s.map().active().size() + s.map().inactive().size();
    const SlamFrameResult r = s.processFrame(f);
    if (blocked) {
      EXPECT_NE(r.state, TrackingState::kTracking) << i;
      EXPECT_FALSE(r.fused) << i;
      EXPECT_TRUE(r.odometry_used);
      // Carried on odometry: close to the truth (3 % scale error only).
      EXPECT_LT(translationDistance(r.T_W_C, groundTruthCamera(t)), 0.02) << i;
      ++lost_frames;
    }
    if (i == 13) {
      EXPECT_EQ(s.map().active().size() + s.map().inactive().size(), surfels_before);
    }
  }
  EXPECT_EQ(s.state(), TrackingState::kTracking);
  EXPECT_EQ(s.stats().failures, 1);
  EXPECT_EQ(s.stats().recoveries, 1);
  EXPECT_GE(s.stats().frames_lost, lost_frames);
  EXPECT_LT(ateOf(s), 0.01);
}

// Lost, the robot turns on to a part of the room the map has never seen (the
// frames of the turn did not arrive): at the carried pose the map predicts
// almost nothing, so vision cannot re-acquire on it. Without extending the map
// at the odometry pose the system stays lost for good; with it the frames are
// fused at the carried pose with low confidence, and tracking re-acquires on
// them, close to the truth.
TEST_F(SlamSystemTest, LostBeyondTheMapExtendsItAtTheOdometryPoseAndRecovers) {
  // The base stands for 10 frames, then turns by 2.5 rad in 1 s while no frame
  // arrives, then turns slowly on (0.1 rad/s), 3 % odometry scale error on
  // the distance only (none here: it turns in place).
  auto base = [](double t) {
    const double yaw = t < 0.3 ? 0.0 : t < 1.3 ? 2.5 * (t - 0.3) : 2.5 + 0.1 * (t - 1.3);
    return SE3::fromXYYaw(0.0, 0.0, yaw);
  };
  auto camera = [&](double t) {
    const SE3 T_B_C = extrinsic();
    return T_B_C.inverse() * base(0.0).inverse() * base(t) * T_B_C;
  };
  auto run = [&](double extend_below_coverage, SlamSystemStats* stats, double err[2], int* lost_end) {
    SlamSystemConfig config = systemConfig(FusionMode::kAdaptive);
    config.extend_below_coverage = extend_below_coverage;
    SlamSystem s(config, extrinsic());
    double next_odo = 0.0;
    std::vector<double> stamps;
    for (int i = 0; i < 10; ++i) stamps.push_back(i / 30.0);
    for (int i = 0; i < 40; ++i) stamps.push_back(1.3 + i / 30.0);
    for (const double t : stamps) {
      feedExactOdometry(s, base, t, &next_odo);
      const SlamFrameResult r =
          s.processFrame(room_.render(smallCamera(), camera(t), t, 0.001, 0.0015,
                                      static_cast<uint32_t>(1000 * t + 1)));
      err[0] = translationDistance(r.T_W_C, camera(t));
      err[1] = so3Log(r.T_W_C.rotation().transpose() * camera(t).rotation()).norm();
    }
    *stats = s.stats();
    *lost_end = s.state() != TrackingState::kTracking;
  };
  SlamSystemStats off, on;
  double err_off[2], err_on[2];
  int lost_off = 0, lost_on = 0;
  run(0.0, &off, err_off, &lost_off);
  run(SlamSystemConfig().extend_below_coverage, &on, err_on, &lost_on);
  std::printf("without extending: %d failures, %d recoveries, %d frames lost, lost at the end %d; "
              "with: %d failures, %d recoveries, %d frames lost, %d fused at odometry, final pose "
              "error %.4f m %.4f rad (without: %.4f m %.4f rad)\n",
              off.failures, off.recoveries, off.frames_lost, lost_off, on.failures, on.recoveries,
              on.frames_lost, on.frames_fused_at_odometry, err_on[0], err_on[1], err_off[0], err_off[1]);
  // Without: lost after the turn and never back.
  EXPECT_EQ(off.failures, 1);
  EXPECT_EQ(off.recoveries, 0);
  EXPECT_EQ(lost_off, 1);
  EXPECT_EQ(off.frames_fused_at_odometry, 0);
  // With: a few frames fused at the odometry pose, then tracking again.
  EXPECT_EQ(on.failures, 1);
  EXPECT_EQ(on.recoveries, 1);
  EXPECT_EQ(lost_on, 0);
  EXPECT_GE(on.frames_fused_at_odometry, 1);
  EXPECT_LT(on.frames_lost, 20);
  EXPECT_LT(err_on[0], 0.02);
  EXPECT_LT(err_on[1], 0.02);
}

// While lost with the planar constraint ready, the pose carried on odometry is
// put on the floor plane the camera moves on. Odometry alone goes through the
// nominal extrinsic, here 1 deg off in pitch: over a turn its tilt drifts, and
// a map extended at that pose would be tilted against the constraint that
// tracking applies after re-acquiring (office_loop, a 4.2 s blackout in a
// 1.5 rad turn: map 11.5 mm, ATE 16 mm without the projection; 5.1 / 5.3 with).
TEST_F(SlamSystemTest, LostPoseIsCarriedOnTheFloorPlane) {
  Eigen::Matrix3d R0;  // as in PlanarConstraintPutsTrackedPosesOnTheMeasuredFloor
  R0 << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const SE3 T_B_C(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).matrix() * R0,
                  Eigen::Vector3d(0.1, 0.0, 2.0));
  const SE3 T_scene_B0(R0.transpose(), -(R0.transpose() * T_B_C.translation()));
  const SE3 T_scene_C0 = T_scene_B0 * T_B_C;
  const SE3 T_B_C_nominal =
      T_B_C * SE3(Eigen::AngleAxisd(M_PI / 180.0, Eigen::Vector3d::UnitX()).matrix(),
                  Eigen::Vector3d::Zero());
  // Forward at 0.3 m/s; from t = 0.5 s (when the view is blocked) also turning at 1 rad/s.
  auto base = [](double t) { return SE3::fromXYYaw(0.3 * t, 0.0, t < 0.5 ? 0.0 : t - 0.5); };
  auto truth = [&](double t) { return T_B_C.inverse() * base(0.0).inverse() * base(t) * T_B_C; };
  const Eigen::Vector3d n_true = T_B_C.rotation().transpose() * Eigen::Vector3d::UnitZ();
  const SyntheticScene wall = SyntheticScene::plane(Eigen::Vector3d(1, 0, -0.3).normalized(), -0.6);
  auto run = [&](double planar_weight, double* worst_tilt, int* lost) {
    SlamSystemConfig config = systemConfig(FusionMode::kAdaptive);
    config.fusion.planar_weight = planar_weight;
    SlamSystem s(config, T_B_C_nominal);
    double next_odo = 0.0;
    *worst_tilt = 0.0;
    *lost = 0;
    for (int i = 0; i < 30; ++i) {
      const double t = i / 30.0;
      feedExactOdometry(s, base, t + 0.03, &next_odo);
      const bool blocked = i >= 15;
      const RgbdFrame f = blocked ? wall.render(smallCamera(), SE3(), t)
                                  : room_.render(smallCamera(), T_scene_C0 * truth(t), t, 0.001,
                                                 0.0015, static_cast<uint32_t>(1000 * t + 1));
      const SlamFrameResult r = s.processFrame(f);
      if (!blocked || r.state == TrackingState::kTracking) continue;
      ++*lost;
      // Tilt: how far the pose turns the (true) floor normal.
      const Eigen::Vector3d Rn = r.T_W_C.rotation() * n_true;
      *worst_tilt = std::max(*worst_tilt, std::atan2(Rn.cross(n_true).norm(), Rn.dot(n_true)));
      if (planar_weight > 0.0 && i > 15) {  // frame 15 is the failure itself, at the raw guess
        const Eigen::Vector3d n = s.floorNormal().normal();
        EXPECT_NEAR(n.dot(r.T_W_C.translation()), 0.0, 1e-9) << i;
        EXPECT_LT((r.T_W_C.rotation() * n - n).norm(), 1e-9) << i;
      }
    }
  };
  double tilt_planar = 0.0, tilt_off = 0.0;
  int lost_planar = 0, lost_off = 0;
  run(SlamSystemConfig().fusion.planar_weight, &tilt_planar, &lost_planar);
  run(0.0, &tilt_off, &lost_off);
  std::printf("carried on odometry with a 1 deg extrinsic error over a 0.5 rad turn: worst tilt %.5f rad "
              "on the floor plane (%d frames lost), %.5f rad without the constraint (%d)\n",
              tilt_planar, lost_planar, tilt_off, lost_off);
  EXPECT_EQ(lost_planar, 15);
  EXPECT_EQ(lost_off, 15);
  EXPECT_LT(tilt_planar, 0.001);
  EXPECT_GT(tilt_off, 3.0 * tilt_planar);
}

TEST_F(SlamSystemTest, OdometryStoppingFallsBackToVisualAndSaysSo) {
  SlamSystem s(systemConfig(FusionMode::kAdaptive), extrinsic());
  bool reported = false;
  for (int i = 0; i < 20; ++i) {
    const double t = i / 30.0;
    if (i < 8) feedOdometry(s, t);  // then the odometry stops arriving
    const SlamFrameResult r = s.processFrame(frameAt(t));
    ASSERT_EQ(r.state, TrackingState::kTracking) << i << ": " << r.front_end.message;
    if (i >= 10) {
      EXPECT_FALSE(r.odometry_used);
      EXPECT_NE(r.odometry_message.find("stale"), std::string::npos) << r.odometry_message;
      EXPECT_NE(r.odometry_message.find("tracking visually"), std::string::npos);
      reported = true;
    }
  }
  EXPECT_TRUE(reported);
  EXPECT_GT(s.stats().odometry_unavailable, 0);
  EXPECT_LT(ateOf(s), 0.015);  // visual tracking of this path: ~1 cm (see above)
}

TEST_F(SlamSystemTest, OdometryTeleportAndTimeJumpAreReported) {
  SlamSystem s(systemConfig(FusionMode::kAdaptive), extrinsic());
  bool across_jump = false;
  for (int i = 0; i < 16; ++i) {
    const double t = i / 30.0;
    feedOdometry(s, t);
    if (i == 7) {
      // The odometry resets to a far-away pose (a teleport).
      OdometrySample jump = odometryAt(next_odo_t_);
      jump.x += 5.0;
      EXPECT_EQ(s.addOdometry(jump).event, OdometryEvent::kPoseJump);
      next_odo_t_ += 0.02;
    }
    const SlamFrameResult r = s.processFrame(frameAt(t));
    ASSERT_EQ(r.state, TrackingState::kTracking) << i << ": " << r.front_end.message;
    across_jump |= r.odometry_message.find("across_jump") != std::string::npos;
  }
  EXPECT_TRUE(across_jump);
  EXPECT_LT(ateOf(s), 0.01);  // the jump did not reach the pose
  OdometrySample back = odometryAt(0.0);
  back.t = -5.0;  // a rosbag looping
  EXPECT_EQ(s.addOdometry(back).event, OdometryEvent::kTimeJumpBack);
  EXPECT_GE(s.stats().odometry_events, 2);
}

TEST_F(SlamSystemTest, PlanarConstraintPutsTrackedPosesOnTheMeasuredFloor) {
  // A camera 2 m above the base, pitched down by 0.3 rad, so that the room's
  // floor (y = 2, y down) is in view. The scene frame is level: the base
  // starts on the floor below the camera, which starts at the scene origin.
  Eigen::Matrix3d R0;  // optical axes in the base frame, looking along base x
  R0 << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const SE3 T_B_C(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).matrix() * R0,
                  Eigen::Vector3d(0.1, 0.0, 2.0));
  const SE3 T_scene_B0(R0.transpose(), -(R0.transpose() * T_B_C.translation()));
  const SE3 T_scene_C0 = T_scene_B0 * T_B_C;
  auto truth = [&](double t) { return T_B_C.inverse() * basePose(0.0).inverse() * basePose(t) * T_B_C; };
  const Eigen::Vector3d n_true = T_B_C.rotation().transpose() * Eigen::Vector3d::UnitZ();

  auto run = [&](FusionMode mode, double planar_weight, SlamSystemStats* stats,
                 Eigen::Vector3d* normal) {
    SlamSystemConfig config = systemConfig(mode);
    config.fusion.planar_weight = planar_weight;
    SlamSystem s(config, T_B_C);
    next_odo_t_ = 0.0;
    std::vector<StampedPose> gt;
    for (int i = 0; i < 30; ++i) {
      const double t = i / 30.0;
      feedOdometry(s, t + 0.03);
      const RgbdFrame f = room_.render(smallCamera(), T_scene_C0 * truth(t), t, 0.001, 0.0015,
                                       static_cast<uint32_t>(1000 * t + 1));
      const SlamFrameResult r = s.processFrame(f);
      EXPECT_EQ(r.state, TrackingState::kTracking) << i << ": " << r.front_end.message;
      gt.push_back({t, truth(t)});
      // The constraint applies once planar_min_frames floors were fitted
      // (from the second frame: the first defines the world).
      const bool expect_planar = planar_weight > 0.0 && mode != FusionMode::kVisual &&
                                 i >= config.fusion.planar_min_frames - 1 && i > 0;
      EXPECT_EQ(r.fusion.planar, expect_planar) << i;
      if (expect_planar) {
        const Eigen::Vector3d n = s.floorNormal().normal();
        EXPECT_NEAR(n.dot(r.T_W_C.translation()), 0.0, 1e-9) << i;
        EXPECT_LT((r.T_W_C.rotation() * n - n).norm(), 1e-9) << i;
      }
    }
    *stats = s.stats();
    *normal = s.floorNormal().normal();
    return computeAte(gt, s.trajectory(), AteConfig{AlignmentType::kNone}).translation_m.rmse;
  };
  SlamSystemStats st_planar, st_fixed, st_visual;
  Eigen::Vector3d n_planar, n_fixed, n_visual;
  const double ate_planar = run(FusionMode::kFixed, 1.0, &st_planar, &n_planar);
  const double ate_fixed = run(FusionMode::kFixed, 0.0, &st_fixed, &n_fixed);
  const double ate_visual = run(FusionMode::kVisual, 1.0, &st_visual, &n_visual);
  const double normal_error_deg =
      std::atan2(n_planar.cross(n_true).norm(), n_planar.dot(n_true)) * 180.0 / M_PI;
  std::printf("planar: %d floor fits in 30 frames, normal %.4f deg from the truth; ATE fixed %.3f mm, "
              "fixed + planar %.3f mm, visual %.3f mm\n",
              st_planar.floor_fits, normal_error_deg, ate_fixed * 1e3, ate_planar * 1e3,
              ate_visual * 1e3);
  // Fitted in the first planar_min_frames (5) frames, then in every 10th: 14, 24.
  EXPECT_EQ(st_planar.floor_fits, 7);
  EXPECT_EQ(st_planar.floor_refused, 0);
  EXPECT_LT(normal_error_deg, 0.05);
  EXPECT_LT(ate_planar, ate_fixed * 1.2 + 0.0005);
  // Off, and in the visual mode, no floor is fitted at all.
  EXPECT_EQ(st_fixed.floor_fits, 0);
  EXPECT_EQ(st_visual.floor_fits, 0);
  EXPECT_EQ(n_visual.norm(), 0.0);
}

TEST_F(SlamSystemTest, ShippedFusionConfigLoadsAndBadKeysAreNamed) {
  SlamSystemConfig c;
  loadFusionConfig(GF_CONFIG_DIR "/fusion.yaml", &c);
  EXPECT_NO_THROW(c.validate());
  // The weights are also FusionConfig's defaults (the tests of the shipped
  // weight read the struct; the study and run_dataset read this file).
  EXPECT_EQ(c.fusion.mode, FusionConfig().mode);
  EXPECT_EQ(c.fusion.balance_scale, FusionConfig().balance_scale);
  EXPECT_EQ(c.fusion.fixed_weight, FusionConfig().fixed_weight);
  EXPECT_EQ(c.fusion.weight_min, FusionConfig().weight_min);
  EXPECT_EQ(c.fusion.weight_max, FusionConfig().weight_max);
  EXPECT_EQ(c.fusion.weak_weight, FusionConfig().weak_weight);
  EXPECT_EQ(c.fusion.weak_eigenvalue_ratio, FusionConfig().weak_eigenvalue_ratio);
  EXPECT_EQ(c.fusion.weak_directions_only, FusionConfig().weak_directions_only);
  EXPECT_EQ(c.fusion.planar_weight, FusionConfig().planar_weight);
  EXPECT_NEAR(c.fusion.interval_period_s, FusionConfig().interval_period_s, 1e-6);  // 0.0333333
  EXPECT_EQ(c.fusion.interval_power, FusionConfig().interval_power);
  EXPECT_EQ(c.fusion.planar_fit_every_frames, FusionConfig().planar_fit_every_frames);
  EXPECT_EQ(c.fusion.floor.band_sigmas, FusionConfig().floor.band_sigmas);
  EXPECT_EQ(c.extend_below_coverage, SlamSystemConfig().extend_below_coverage);
  EXPECT_EQ(c.extend_confidence, SlamSystemConfig().extend_confidence);
  {
    // Every value of the file is the struct's default, but the period, which
    // the file writes rounded (0.0333333 for 1 / 30).
    ConfigReader r = ConfigReader::fromFile(GF_CONFIG_DIR "/fusion.yaml");
    SlamSystemConfig d;
    readSlamSystemConfig(r, &d);
    r.finish();
    EXPECT_EQ(r.changed(), std::vector<std::string>{"fusion.interval_period_s"});
  }
  const std::string path = "/tmp/gf_fusion_config_test_" + std::to_string(getpid()) + ".yaml";
  // Loads `text` from the file; the error it throws ("" and a test failure if none).
  auto loadError = [&](const std::string& text) -> std::string {
    std::ofstream(path) << text;
    try {
      loadFusionConfig(path, &c);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    ADD_FAILURE() << "accepted: " << text;
    return "";
  };
  auto names = [](const std::string& error, const std::string& what) {
    return error.find(what) != std::string::npos;
  };
  std::string e = loadError("fusion:\n  mode: adaptive\n  balanse_scale: 3\n");
  EXPECT_TRUE(names(e, "fusion.balanse_scale")) << e;
  EXPECT_TRUE(names(e, path + ":3")) << e;
  loadError("fusion:\n  weight_min: 0.9\n  weight_max: 0.1\n");
  loadError("fusion:\n  mode: sideways\n");
  loadError("fusion:\n  planar_weight: 2\n");
  e = loadError("fusion:\n  interval_power: 9\n");
  EXPECT_TRUE(names(e, "interval_power")) << e;
  loadError("fusion:\n  floor_min_points: many\n");
  e = loadError("recovery:\n  extend_confidence: 0\n");
  EXPECT_TRUE(names(e, "recovery.extend_confidence")) << e;
  loadError("recovery:\n  extend_below_coverage: 1.5\n");
  e = loadError("fusion:\n  weak_weight: 1.5\n");
  EXPECT_TRUE(names(e, "weak_weight")) << e;
  // A failed load leaves the config as it was.
  EXPECT_EQ(c.fusion.weak_weight, FusionConfig().weak_weight);
  EXPECT_NO_THROW(c.validate());
  e = loadError("fusion:\n  weak_directions_only: maybe\n");
  EXPECT_TRUE(names(e, "fusion.weak_directions_only")) << e;
  std::ofstream(path) << "fusion:\n  weak_directions_only: false\n";
  loadFusionConfig(path, &c);
  EXPECT_FALSE(c.fusion.weak_directions_only);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace groundfusion
