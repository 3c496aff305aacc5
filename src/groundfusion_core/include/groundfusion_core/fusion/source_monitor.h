// Which source is wrong: evidence for the odometry and for the visual estimate
// of each frame, and the fault states they lead to (DESIGN.md 2.4, beyond the
// paper). The paper's weight trusts odometry more the more the two disagree,
// which assumes that vision is the one at fault; a base whose wheels slip or
// spin while it is held (a carpet edge, a chair leg), or that is lifted and
// carried, makes the odometry the one at fault.
//
// The arbiter is the map's prediction the frame was tracked against (its depth
// rendered at the reference pose): the pose that vision estimated and the one
// the odometry motion gives are both applied to it (a grid of its pixels,
// back-projected, moved, projected into the current depth image), and the
// normalised depth residuals
//     r = (z_observed - z_predicted) / (sqrt(2) sigma(z)),  sigma(z) = a + b z^2
// (truncated at `truncation`, so that people, occlusions and edges weigh no more
// than a bad fit) are compared pixel by pixel: the paired z-score of
// r_odometry^2 - r_vision^2 says how much better vision's motion explains the
// images than the odometry's. It is robust to the minority of pixels that a
// pedestrian covers (they are capped under both), and says nothing where the
// images cannot tell the motions apart (a blank wall: both fit, no evidence).
// The z-scores of successive disagreeing frames are summed (CUSUM: S = max(0,
// S + z - evidence_slack), reset by an agreeing frame), so that a sustained
// fault too small for one frame (slip) is convicted within a few.
//
// Fault states (a bit set, each logged with its start and end):
//   wheel_slip  vision, healthy and well-conditioned, explains the images much
//               better than the odometry (S reaches evidence_z) while the base
//               moves;
//   stuck       the same while vision sees the base stand still and the
//               odometry reports motion (wheels spinning against an obstacle);
//   lifted      the camera blind (almost no valid depth) for lift_blind_s or
//               more while the wheels report no translation; until vision
//               re-acquires the map the pose is uncertain: tracking is lost,
//               nothing is fused, the map is not extended at a guessed pose,
//               and a frame counts towards re-acquisition only with
//               reacquire_inlier_ratio of its pixels in agreement;
//   visual_degenerate  the visual system weakly constrained (the tracker's weak
//               directions) for degenerate_frames frames in a row;
//   visual_lost tracking lost.
// While wheel_slip or stuck is active the odometry is not fused (the frame is
// tracked visually); it is trusted again after exit_frames frames in which the
// odometry reports no more translation than vision. Only that direction of
// disagreement counts: the gyro's yaw is trusted, and an odometry that reports
// less motion than vision (or a base carried in view) is not detected.
// Units: metres, radians, seconds. Threading: not thread-safe; one caller.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {

enum SourceFault : unsigned {
  kFaultWheelSlip = 1u << 0,
  kFaultStuck = 1u << 1,
  kFaultLifted = 1u << 2,
  kFaultVisualDegenerate = 1u << 3,
  kFaultVisualLost = 1u << 4,
};
/// The names of the faults in `mask` joined by '+' ("" for none), e.g.
/// "wheel_slip+visual_degenerate".
std::string faultsToString(unsigned mask);
/// The name of one fault bit ("wheel_slip", "stuck", "lifted",
/// "visual_degenerate", "visual_lost").
const char* faultName(unsigned bit);

struct SourceMonitorConfig {
  bool enabled = true;  // false: no odometry fault is ever declared (the paper's rule alone)
  // The comparison of the two motions on the pair of depth images.
  int pixel_stride = 4;            // every n-th pixel of the reference prediction, in both directions
  double depth_noise_a_m = 0.0012;  // sigma(z) = a + b z^2 (the tracker's Kinect model)
  double depth_noise_b_per_m = 0.0019;
  double truncation = 3.0;         // |r| is capped here
  int min_pixels = 200;            // fewer valid pairs: no evidence
  // The motions disagree when the odometry's translation exceeds vision's by
  // this much (base frame, per frame: what spinning or slipping wheels do);
  // otherwise there is no evidence against the odometry.
  double min_disagreement_m = 0.002;
  // Vision judges the odometry only along the directions its images observe:
  // the disagreement's components along the eigenvectors of the tracker's
  // normal equations whose eigenvalue is below this times the largest (a
  // band above the tracker's weak_eigenvalue_ratio, where vision is weak but
  // not yet flagged degenerate) are taken as vision's, and so are no evidence.
  // 0: every direction is judged.
  double observable_eigenvalue_ratio = 3e-3;
  // Vision convicts the odometry when the sum S of the paired z-scores of
  // successive disagreeing frames (each less evidence_slack) reaches
  // evidence_z; a frame counts when its residual improves by min_effect
  // (normalised units, r^2) or more.
  double evidence_z = 8.0;
  double evidence_slack = 1.5;
  double min_effect = 0.01;
  double min_inlier_ratio = 0.5;   // vision votes only when this healthy
  int exit_frames = 10;            // agreeing frames in a row to trust the odometry again
  double stuck_speed_mps = 0.05;   // vision's speed below which the base stands still
  // lifted: the camera blind (valid depth below blind_valid_fraction) this long
  // while the wheels translate less than frozen_m.
  double blind_valid_fraction = 0.05;
  double lift_blind_s = 0.3;
  double frozen_m = 0.01;
  int degenerate_frames = 5;       // visual_degenerate after this many degenerate frames in a row
  // After a lift a tracked frame counts towards re-acquiring the map only with
  // this ICP inlier ratio or more (a tracker started far from the truth can
  // converge on a wrong pose with a third of its pixels in agreement).
  double reacquire_inlier_ratio = 0.7;

  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

class ConfigReader;
/// Reads the `sources:` block of config/fusion.yaml onto *config (absent keys
/// keep its values) and validates it.
void readSourceMonitorConfig(ConfigReader& reader, SourceMonitorConfig* config);

/// The paired comparison of two camera motions a and b (T_prev_cur: the current
/// camera in the previous one) on two depth images (CV_32FC1 metres, 0 invalid,
/// of `camera`).
struct MotionEvidence {
  int pixels = 0;        // pixels valid under both motions
  double mean_a = 0.0;   // mean truncated squared residual under a
  double mean_b = 0.0;   // under b
  double z = 0.0;        // paired z-score of (r_b^2 - r_a^2): > 0 favours a
  bool valid() const { return pixels > 0; }
};
MotionEvidence compareMotions(const cv::Mat& depth_prev, const cv::Mat& depth_cur, const PinholeCamera& camera,
                              const SE3& T_prev_cur_a, const SE3& T_prev_cur_b, const SourceMonitorConfig& config);

/// The odometry's pose of the current camera (T_R_C, as the tracker's) with
/// the part of its disagreement with vision's pose that vision cannot observe
/// removed: the left twist delta (T_odo = exp(delta) T_vis, the tracker's
/// coordinates) loses its components along the eigenvectors (columns,
/// eigenvalues ascending) of the tracker's H whose eigenvalue is below
/// `ratio` x the largest. T_odo itself when nothing is removed; T_vis when
/// every direction is (H not positive). *removed counts the directions.
SE3 observableOdometryPose(const SE3& T_vis, const SE3& T_odo, const Vector6d& eigenvalues,
                           const Matrix6d& eigenvectors, double ratio, int* removed = nullptr);

/// Fraction of valid (finite, > 0) pixels of a depth image, on the monitor's grid.
double validDepthFraction(const cv::Mat& depth_m, int stride);

/// What the SlamSystem knows of one frame.
struct SourceObservation {
  double t_s = 0.0;
  bool has_odometry = false;     // the odometry's base motion since the previous frame is known
  SE3 odometry_motion;           // T_Bprev_Bcur from the odometry (with vision's in the directions it cannot observe)
  double interval_s = 1.0 / 30.0;  // the time the motions span
  bool vision_ok = false;        // the frame was tracked (not lost)
  bool tracking = false;         // the system is tracking (re-acquired) after this frame
  bool vision_degenerate = false;  // the tracker found weak directions
  double inlier_ratio = 0.0;
  bool has_visual_motion = false;
  SE3 visual_motion;             // T_Bprev_Bcur from vision's own estimate
  double valid_fraction = 1.0;   // of the current depth image
  /// Vision's and the odometry's motions of the frame against the map's
  /// reference (a = vision, b = odometry), when both are known and disagree.
  MotionEvidence evidence;
  int unobserved_directions = 0;  // of the disagreement, left out (observable_eigenvalue_ratio)
};

struct SourceVerdict {
  unsigned faults = 0;           // active after this frame
  bool vote_odometry_wrong = false;  // this frame's evidence counts against the odometry
  double evidence_sum = 0.0;     // S after this frame
  bool disagree = false;         // the motions differ beyond the noise
  std::vector<std::string> events;  // starts and ends, with their times
};

class SourceMonitor {
 public:
  explicit SourceMonitor(const SourceMonitorConfig& config);

  /// True while the odometry is not to be fused (wheel_slip, stuck).
  bool odometryDistrusted() const;
  /// True while lifted: the pose is uncertain until vision re-acquires it.
  bool poseUncertain() const { return (faults_ & kFaultLifted) != 0; }
  unsigned faults() const { return faults_; }
  /// The time the fault `bit` started (valid while active).
  double since(unsigned bit) const;

  /// True when the odometry's base motion (T_Bprev_Bcur) has min_disagreement_m
  /// more translation than vision's: only then is the evidence worth computing.
  bool disagree(const SE3& visual_motion, const SE3& odometry_motion) const;
  SourceVerdict update(const SourceObservation& obs);
  void reset();
  const SourceMonitorConfig& config() const { return config_; }
  void setConfig(const SourceMonitorConfig& config);

 private:
  void set(unsigned bit, bool on, double t, const std::string& why, SourceVerdict* out);
  void updateLift(const SourceObservation& obs, SourceVerdict* out);
  void updateOdometry(const SourceObservation& obs, SourceVerdict* out);

  SourceMonitorConfig config_;
  unsigned faults_ = 0;
  double started_[5] = {0, 0, 0, 0, 0};
  double evidence_sum_ = 0.0;
  int good_frames_ = 0;
  int degenerate_frames_ = 0;
  int clear_frames_ = 0;
  bool has_last_t_ = false;
  double last_t_ = 0.0;
  double blind_s_ = 0.0;
  double blind_odometry_m_ = 0.0;
  bool was_blind_ = false;  // the previous frame was blind
};

}  // namespace groundfusion
