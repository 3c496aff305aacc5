#include "groundfusion_core/fusion/source_monitor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "groundfusion_core/config/config_reader.h"
#include "synthetic_drive.h"
#include "synthetic_scene.h"

namespace groundfusion {
namespace {

using test::SyntheticScene;

bool hasEvent(const SourceVerdict& v, const std::string& text) {
  return std::any_of(v.events.begin(), v.events.end(),
                     [&](const std::string& e) { return e.find(text) != std::string::npos; });
}

// The camera moves 7 mm forward between two frames of the synthetic room
// (0.2 m/s at 30 Hz), with Kinect-like depth noise.
class MotionEvidenceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const SyntheticScene room = SyntheticScene::room();
    prev_ = room.render(cam_, SE3(), 0.0, 0.0012, 0.0019, 11).depth;
    cur_ = room.render(cam_, truth_, 1 / 30.0, 0.0012, 0.0019, 12).depth;
  }
  PinholeCamera cam_ = test::halfKinectCamera();
  SE3 truth_ = SE3::fromTranslation(Eigen::Vector3d(0.0, 0.0, 0.007));
  SourceMonitorConfig config_;
  cv::Mat prev_, cur_;
};

TEST_F(MotionEvidenceTest, TheTrueMotionExplainsTheImagesBetter) {
  // Vision right, odometry wrong (a base held in place whose wheels report
  // the motion, and the reverse): the paired test favours the true motion.
  const MotionEvidence held = compareMotions(prev_, cur_, cam_, truth_, SE3(), config_);
  ASSERT_TRUE(held.valid());
  EXPECT_GT(held.pixels, 1000);
  // Two such frames in a row convict the odometry.
  EXPECT_GT(2 * (held.z - config_.evidence_slack), config_.evidence_z) << held.z;
  EXPECT_GT(held.mean_b - held.mean_a, config_.min_effect);
  const MotionEvidence swapped = compareMotions(prev_, cur_, cam_, SE3(), truth_, config_);
  EXPECT_LT(swapped.z, -held.z / 2);
  // Two wrong motions at the same distance on either side: no strong verdict.
  const SE3 over = SE3::fromTranslation(Eigen::Vector3d(0.0, 0.0, 0.014));
  const MotionEvidence tie = compareMotions(prev_, cur_, cam_, SE3(), over, config_);
  EXPECT_LT(std::abs(tie.z), std::abs(held.z));
}

TEST_F(MotionEvidenceTest, APersonInFrontOfTheCameraDoesNotTurnTheVerdict) {
  // A fifth of the current image covered by someone 0.8 m away: those pixels
  // are capped under both motions, the rest still decides.
  cv::Mat occluded = cur_.clone();
  occluded(cv::Rect(0, 0, cam_.width / 5, cam_.height)).setTo(0.8f);
  const MotionEvidence ev = compareMotions(prev_, occluded, cam_, truth_, SE3(), config_);
  EXPECT_GT(2 * (ev.z - config_.evidence_slack), config_.evidence_z) << ev.z;
}

TEST_F(MotionEvidenceTest, ImagesOfOtherSizesOrTypesGiveNoEvidence) {
  const cv::Mat small = cur_(cv::Rect(0, 0, cam_.width / 2, cam_.height / 2)).clone();
  EXPECT_FALSE(compareMotions(prev_, small, cam_, truth_, SE3(), config_).valid());
  cv::Mat raw;
  cur_.convertTo(raw, CV_16UC1, 1000.0);
  EXPECT_FALSE(compareMotions(prev_, raw, cam_, truth_, SE3(), config_).valid());
  EXPECT_FALSE(compareMotions(cv::Mat::zeros(prev_.size(), CV_32FC1), cur_, cam_, truth_, SE3(), config_).valid());
}

// Observations as the SlamSystem builds them, at 30 Hz.
SourceObservation observation(int frame, double vision_m, double odometry_m, double z = 0.0) {
  SourceObservation o;
  o.t_s = frame / 30.0;
  o.has_odometry = true;
  o.odometry_motion = SE3::fromXYYaw(odometry_m, 0.0, 0.0);
  o.vision_ok = true;
  o.tracking = true;
  o.inlier_ratio = 0.9;
  o.has_visual_motion = true;
  o.visual_motion = SE3::fromXYYaw(vision_m, 0.0, 0.0);
  o.valid_fraction = 0.9;
  o.evidence.pixels = 2000;
  o.evidence.z = z;
  o.evidence.mean_a = 0.5;
  o.evidence.mean_b = 0.5 + (z > 0 ? 0.5 : 0.0);
  return o;
}

TEST(SourceMonitorTest, AHeldBaseWhoseWheelsTurnIsStuckUntilTheyAgreeAgain) {
  SourceMonitor m{SourceMonitorConfig()};
  int f = 0;
  for (; f < 30; ++f) EXPECT_EQ(m.update(observation(f, 0.0067, 0.0068)).faults, 0u) << f;
  // Held for 2 s: vision sees no motion, the wheels report 0.2 m/s, the images convict them.
  SourceVerdict v = m.update(observation(f++, 0.0, 0.0067, 40.0));
  EXPECT_EQ(v.faults, static_cast<unsigned>(kFaultStuck));
  EXPECT_TRUE(hasEvent(v, "fault stuck started at 1.000 s")) << v.events.front();
  EXPECT_TRUE(m.odometryDistrusted());
  for (; f < 90; ++f) EXPECT_TRUE(m.update(observation(f, 0.0, 0.0067, 40.0)).faults & kFaultStuck);
  // Free again: after exit_frames agreeing frames the odometry is trusted.
  const int exit = SourceMonitorConfig().exit_frames;
  for (int k = 0; k < exit - 1; ++k) EXPECT_TRUE(m.update(observation(f++, 0.0067, 0.0067)).faults & kFaultStuck);
  v = m.update(observation(f++, 0.0067, 0.0067));
  EXPECT_EQ(v.faults, 0u);
  EXPECT_TRUE(hasEvent(v, "fault stuck ended at")) << v.events.front();
  EXPECT_TRUE(hasEvent(v, "lasted")) << v.events.front();
  EXPECT_FALSE(m.odometryDistrusted());
}

TEST(SourceMonitorTest, WheelsThatTurnFasterThanTheBaseMovesSlip) {
  SourceMonitor m{SourceMonitorConfig()};
  m.update(observation(0, 0.005, 0.005));
  const SourceVerdict v = m.update(observation(1, 0.005, 0.010, 25.0));
  EXPECT_EQ(v.faults, static_cast<unsigned>(kFaultWheelSlip));
  EXPECT_EQ(faultsToString(v.faults), "wheel_slip");
  // Vision's own frame-to-frame noise (1 mm a frame, 0.03 m/s) on a held base is still stuck.
  SourceMonitor held{SourceMonitorConfig()};
  held.update(observation(0, 0.0067, 0.0067));
  EXPECT_EQ(held.update(observation(1, 0.001, 0.0067, 25.0)).faults, static_cast<unsigned>(kFaultStuck));
}

// The false-alarm side: a disagreement alone never convicts the odometry.
TEST(SourceMonitorTest, NoOdometryFaultWithoutEvidenceFromHealthyWellConstrainedVision) {
  SourceMonitor m{SourceMonitorConfig()};
  for (int f = 0; f < 200; ++f) {
    SourceObservation o;
    switch (f % 5) {
      case 0:  // disagreeing, but the images cannot tell (a pedestrian, a blank wall)
        o = observation(f, 0.0, 0.0067, 2.0);
        break;
      case 1:  // the images favour the odometry: vision is the one at fault (the paper's case)
        o = observation(f, 0.0, 0.0067, -30.0);
        break;
      case 2:  // strong evidence, but vision degenerate
        o = observation(f, 0.0, 0.0067, 40.0);
        o.vision_degenerate = true;
        break;
      case 3:  // strong evidence, but few inliers
        o = observation(f, 0.0, 0.0067, 40.0);
        o.inlier_ratio = 0.3;
        break;
      default:  // agreeing within the noise (1 mm, 0.1 deg)
        o = observation(f, 0.0067, 0.0077, 0.0);
        o.visual_motion = SE3::fromXYYaw(0.0067, 0.0, 0.002);
        break;
    }
    const SourceVerdict v = m.update(o);
    EXPECT_EQ(v.faults & (kFaultWheelSlip | kFaultStuck | kFaultLifted), 0u) << "frame " << f;
  }
  // Disabled: not even strong evidence convicts the odometry.
  SourceMonitorConfig off;
  off.enabled = false;
  SourceMonitor paper(off);
  EXPECT_EQ(paper.update(observation(0, 0.0, 0.0067, 40.0)).faults, 0u);
}

TEST(SourceMonitorTest, ACameraBlindWhileTheWheelsStandStillIsALift) {
  SourceMonitor m{SourceMonitorConfig()};
  int f = 0;
  for (; f < 10; ++f) m.update(observation(f, 0.0067, 0.0067));
  // Covered and carried: no depth, the wheels stopped, tracking lost.
  SourceVerdict v;
  for (int k = 0; k < 15; ++k, ++f) {
    SourceObservation o = observation(f, 0.0, 0.0);
    o.valid_fraction = 0.0;
    o.vision_ok = o.tracking = o.has_visual_motion = false;
    v = m.update(o);
    const bool due = (k * (1 / 30.0)) >= SourceMonitorConfig().lift_blind_s - 1e-9;
    EXPECT_EQ((v.faults & kFaultLifted) != 0, due) << k;
    EXPECT_TRUE(v.faults & kFaultVisualLost);
  }
  EXPECT_TRUE(m.poseUncertain());
  EXPECT_FALSE(m.odometryDistrusted());  // the gyro still sees the carry's turn
  // Put down, vision back but not yet re-acquired: still lifted.
  SourceObservation o = observation(f++, 0.0, 0.0);
  o.tracking = false;
  EXPECT_TRUE(m.update(o).faults & kFaultLifted);
  v = m.update(observation(f++, 0.0, 0.0));
  EXPECT_EQ(v.faults, 0u);
  EXPECT_TRUE(hasEvent(v, "fault lifted ended")) << v.events.front();
  EXPECT_TRUE(hasEvent(v, "vision re-acquired the map"));
}

TEST(SourceMonitorTest, ABlindCameraOnAMovingBaseOrWithoutOdometryIsNoLift) {
  SourceMonitor driving{SourceMonitorConfig()};
  SourceMonitor no_odometry{SourceMonitorConfig()};
  for (int f = 0; f < 60; ++f) {
    SourceObservation o = observation(f, 0.0, 0.0067);  // the wheels drive on (a blackout, a dark corridor)
    o.valid_fraction = 0.0;
    o.vision_ok = o.tracking = o.has_visual_motion = false;
    EXPECT_FALSE(driving.update(o).faults & kFaultLifted) << f;
    o.has_odometry = false;
    EXPECT_FALSE(no_odometry.update(o).faults & kFaultLifted) << f;
  }
}

// Live, the odometry sampled at an image stamp a little off the exposure shows
// as a different turn, or less translation than vision, in turns and
// accelerations, with strong image evidence: neither is what slipping or
// spinning wheels do (more translation than the base made), and neither
// convicts the odometry.
TEST(SourceMonitorTest, LessTranslationOrAnotherTurnThanVisionSeesIsNoFaultOfTheWheels) {
  SourceMonitor m{SourceMonitorConfig()};
  for (int f = 0; f < 100; ++f) {
    SourceObservation o = f % 2 ? observation(f, 0.009, 0.0, 30.0)    // vision moves, the wheels report less
                                : observation(f, 0.0067, 0.0067, 30.0);
    if (f % 2 == 0) o.visual_motion = SE3::fromXYYaw(0.0067, 0.0, 0.012);  // a turn the gyro disagrees with
    const SourceVerdict v = m.update(o);
    EXPECT_EQ(v.faults, 0u) << f;
    EXPECT_FALSE(v.disagree) << f;
  }
  EXPECT_FALSE(m.odometryDistrusted());
}

// Vision weak along the camera's x (an aisle seen lengthwise: eigenvalue
// 1/2000 of the largest, above the tracker's degeneracy threshold of 1/1000)
// and the odometry 2 cm ahead of it there, 1 cm in y: only the y part is
// vision's to judge. A disagreement along the observed directions is judged
// whole, and the odometry takes vision's pose when nothing is observed.
TEST(SourceMonitorTest, TheOdometryIsJudgedOnlyAlongTheDirectionsVisionObserves) {
  Vector6d eigenvalues;
  eigenvalues << 0.5, 40.0, 120.0, 300.0, 600.0, 1000.0;  // ascending
  Matrix6d eigenvectors = Matrix6d::Identity();          // column 0: tx
  const SE3 T_vis = SE3::fromXYYaw(0.3, -0.1, 0.2);
  Vector6d delta;
  delta << 0.02, 0.01, 0.0, 0.0, 0.0, 0.003;
  const SE3 T_odo = SE3::exp(delta) * T_vis;
  int removed = -1;
  const SE3 judged = observableOdometryPose(T_vis, T_odo, eigenvalues, eigenvectors, 3e-3, &removed);
  EXPECT_EQ(removed, 1);
  const Vector6d left = (judged * T_vis.inverse()).log();
  EXPECT_NEAR(left(0), 0.0, 1e-12);
  EXPECT_NEAR(left(1), 0.01, 1e-12);
  EXPECT_NEAR(left(5), 0.003, 1e-12);
  // Every direction observed (or the rule off): the odometry's own pose.
  EXPECT_TRUE(observableOdometryPose(T_vis, T_odo, eigenvalues, eigenvectors, 1e-4, &removed).matrix().isApprox(T_odo.matrix(), 1e-12));
  EXPECT_EQ(removed, 0);
  EXPECT_TRUE(observableOdometryPose(T_vis, T_odo, eigenvalues, eigenvectors, 0.0, &removed).matrix().isApprox(T_odo.matrix(), 1e-12));
  EXPECT_EQ(removed, 0);
  // An eigen-basis rotated away from the axes: the part along the weak
  // direction goes, whatever its axes.
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Matrix6d rotated = Matrix6d::Identity();
  rotated.topLeftCorner<3, 3>() = Q;
  const Vector6d weak = rotated.col(0);
  const SE3 judged_rot = observableOdometryPose(T_vis, T_odo, eigenvalues, rotated, 3e-3, &removed);
  EXPECT_EQ(removed, 1);
  const Vector6d left_rot = (judged_rot * T_vis.inverse()).log();
  EXPECT_NEAR(weak.dot(left_rot), 0.0, 1e-12);
  EXPECT_NEAR((left_rot - (delta - weak.dot(delta) * weak)).norm(), 0.0, 1e-12);
  // No information at all: nothing is judged.
  EXPECT_TRUE(observableOdometryPose(T_vis, T_odo, Vector6d::Zero(), eigenvectors, 3e-3, &removed).matrix().isApprox(T_vis.matrix(), 1e-12));
  EXPECT_EQ(removed, 6);
}

// The same on the images: the odometry 7 mm further forward than the camera
// went (slipping wheels). With forward observed the images convict it; with
// forward unobserved, its judged pose is vision's and there is no evidence.
TEST_F(MotionEvidenceTest, AnUnobservedDirectionGivesNoEvidenceAgainstTheOdometry) {
  const SE3 odometry = SE3::fromTranslation(Eigen::Vector3d(0.0, 0.0, 0.014));
  Vector6d eigenvalues;
  eigenvalues << 0.5, 40.0, 120.0, 300.0, 600.0, 1000.0;
  Matrix6d eigenvectors = Matrix6d::Identity();
  eigenvectors.col(0).swap(eigenvectors.col(2));  // the weak one: tz
  const SE3 observed_all =
      observableOdometryPose(truth_, odometry, eigenvalues, Matrix6d::Identity(), config_.observable_eigenvalue_ratio);
  const MotionEvidence judged = compareMotions(prev_, cur_, cam_, truth_, observed_all, config_);
  EXPECT_GT(judged.z, 3.0);
  const SE3 forward_unobserved =
      observableOdometryPose(truth_, odometry, eigenvalues, eigenvectors, config_.observable_eigenvalue_ratio);
  EXPECT_TRUE(forward_unobserved.matrix().isApprox(truth_.matrix(), 1e-12));
  const MotionEvidence none = compareMotions(prev_, cur_, cam_, truth_, forward_unobserved, config_);
  EXPECT_NEAR(none.z, 0.0, 1e-9);
  EXPECT_NEAR(none.mean_b - none.mean_a, 0.0, 1e-12);
}

TEST(SourceMonitorTest, VisualDegenerateAndLostAreNamedWithTheirTimes) {
  SourceMonitor m{SourceMonitorConfig()};
  const int n = SourceMonitorConfig().degenerate_frames;
  SourceVerdict v;
  for (int f = 0; f < n; ++f) {
    SourceObservation o = observation(f, 0.0067, 0.0067);
    o.vision_degenerate = true;
    v = m.update(o);
    EXPECT_EQ((v.faults & kFaultVisualDegenerate) != 0, f == n - 1) << f;
  }
  SourceObservation lost = observation(n, 0.0, 0.0067);
  lost.vision_ok = lost.tracking = false;
  v = m.update(lost);
  EXPECT_EQ(faultsToString(v.faults), "visual_lost");
  EXPECT_TRUE(hasEvent(v, "fault visual_lost started at"));
  EXPECT_TRUE(hasEvent(v, "fault visual_degenerate ended at"));
  EXPECT_EQ(faultsToString(kFaultWheelSlip | kFaultVisualDegenerate), "wheel_slip+visual_degenerate");
}

TEST(SourceMonitorTest, ConfigIsValidatedAndReadWithItsKeysNamed) {
  SourceMonitorConfig c;
  EXPECT_NO_THROW(c.validate());
  c.exit_frames = 0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = SourceMonitorConfig();
  c.observable_eigenvalue_ratio = 1.0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  ConfigReader r = ConfigReader::fromText("evidence_z: 8.0\nexit_frames: 4\n", "sources.yaml");
  SourceMonitorConfig read;
  readSourceMonitorConfig(r, &read);
  r.finish();
  EXPECT_EQ(read.evidence_z, 8.0);
  EXPECT_EQ(read.exit_frames, 4);
  ConfigReader bad = ConfigReader::fromText("truncation: -1\n", "sources.yaml");
  try {
    readSourceMonitorConfig(bad, &read);
    FAIL() << "a negative truncation was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("truncation"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace groundfusion
