// The paper's movement patterns (DESIGN.md 2.7) as drive segments, the
// obstacle check on the depth image, and the executor that drives a pattern
// closed-loop on odometry within speed and acceleration limits, stopping on
// the bumper, a cliff, an obstacle or a command.
//
//  - Pattern 1: at each of `spots` locations a full circle in place, then
//    `spacing_m` forward to the next (every spot is seen all around, so the
//    map closes a loop at each spot).
//  - Pattern 2: `loops` closed rectangles from the same corner and heading,
//    each `growth_m` longer and wider than the one before: every loop drives
//    the start of the previous one again and closes where they overlap.
// Units: metres, radians, seconds. Pure functions; PatternExecutor and
// ObstacleMonitor are not thread-safe (one owner).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/motion/drive_follower.h"

namespace groundfusion {

struct Pattern1Config {
  int spots = 3;
  double spacing_m = 1.0;
  double circle_rad = 2.0 * M_PI;  // the turn at each spot (positive: counter-clockwise)
  double settle_s = 1.0;           // standing still after each circle
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

struct Pattern2Config {
  int loops = 3;
  double length_m = 1.5;  // the first loop's sides: along the start heading,
  double width_m = 1.0;   // and to its left (right with clockwise)
  double growth_m = 0.5;  // each further loop this much longer and wider
  bool clockwise = false;
  double settle_s = 1.0;  // standing still after each loop
  void validate() const;
};

std::vector<DriveSegment> pattern1Segments(const Pattern1Config& config);
std::vector<DriveSegment> pattern2Segments(const Pattern2Config& config);

/// Obstacles in the base's path from the depth image: points in a box ahead
/// of the base (x from 0 to stop_distance_m, |y| < half_width_m, height
/// min_height_m .. max_height_m above the floor), through the camera-to-base
/// extrinsic. A camera 1.6 m up and pitched 25 deg down (the paper's mount)
/// sees nothing below the ray to its image's lower edge: at 0.6 m ahead only
/// what stands above ~0.9 m (walls, people, furniture tops); the bumper covers
/// the rest.
struct ObstacleConfig {
  double stop_distance_m = 0.6;   // from the base's centre
  double half_width_m = 0.25;     // Kobuki radius 0.18 m plus a margin
  double min_height_m = 0.05;
  double max_height_m = 1.8;
  int min_points = 30;            // fewer: noise, not an obstacle
  int stride_px = 4;
  void validate() const;
};

struct ObstacleCheck {
  bool ok = false;          // false: the image could not be checked (message)
  bool blocked = false;
  int points = 0;           // depth points in the box
  double nearest_m = 0.0;   // their smallest x (valid when points > 0)
  std::string message;
};

/// depth_m: CV_32FC1 metres, 0 / NaN invalid, of `camera`'s size.
ObstacleCheck checkObstacles(const cv::Mat& depth_m, const PinholeCamera& camera, const SE3& T_B_C,
                             const ObstacleConfig& config);

struct PatternExecutorConfig {
  DriveFollowerConfig follower;  // speeds, tolerances, the base's limits
  /// Command limits applied after the follower (the Kobuki's are higher):
  /// |v| <= max_v, |w| <= max_w, and their change per second.
  double max_v_mps = 0.3;
  double max_w_radps = 1.0;
  double max_accel_mps2 = 0.5;
  double max_alpha_radps2 = 1.5;
  /// Slowing down (a pause for an obstacle or a hold, a preemption, the end
  /// of a segment) ramps within these: harder than speeding up, as a
  /// velocity smoother's decel limits (the Kobuki brakes at 1 m/s^2), so
  /// that a stop from 0.2 m/s takes 0.2 s, not 0.4 s.
  double max_decel_mps2 = 1.0;
  double max_decel_alpha_radps2 = 3.0;
  double obstacle_clear_s = 1.0;  // a paused pattern resumes after this long without an obstacle
  void validate() const;
};

enum class PatternState {
  kIdle,       // not started
  kRunning,
  kPaused,     // an obstacle ahead: stands until it is clear
  kStopped,    // bumper, cliff or command: stands until resume()
  kDone,
};
const char* toString(PatternState state);

/// Drives a list of segments from the odometry pose at start().
class PatternExecutor {
 public:
  PatternExecutor(const std::vector<DriveSegment>& segments, const PatternExecutorConfig& config);

  /// Starts (or restarts from the first segment) at this odometry pose.
  void start(double t_s, const DrivePose2& odometry);
  /// Stops at once, the command zero without a ramp (bumper, cliff, command:
  /// the reason is kept), until resume().
  void stop(const std::string& reason);
  /// Continues a stopped pattern with the segment it was on.
  void resume();

  /// The velocity command (v, w) for time t_s, the odometry pose, and
  /// whether an obstacle is ahead now. Limited in speed and acceleration,
  /// also when braking for an obstacle (a pause: the base decelerates at
  /// max_accel_mps2 and resumes obstacle_clear_s after the way is clear).
  /// Time spent paused or stopped does not count towards the waits.
  /// `hold` (non-empty: its reason) pauses like an obstacle, also in turns
  /// (e.g. the odometry or the depth stopped arriving).
  std::pair<double, double> update(double t_s, const DrivePose2& odometry, bool obstacle_ahead,
                                   const std::string& hold = "");

  PatternState state() const { return state_; }
  const std::string& reason() const { return reason_; }  // of the last stop or pause
  int segmentIndex() const;
  int segmentCount() const;
  /// "segment 3 of 12 (forward 1.00 m), running" and the like.
  std::string progress() const;

 private:
  std::vector<DriveSegment> segments_;
  PatternExecutorConfig config_;
  std::unique_ptr<DriveFollower> follower_;
  PatternState state_ = PatternState::kIdle;
  std::string reason_;
  double last_t_ = -1.0, clear_since_ = -1.0;
  double v_ = 0.0, w_ = 0.0;  // the last command
  double time_offset_ = 0.0;  // time spent paused or stopped (waits do not count it)
  double held_since_ = -1.0;
};

}  // namespace groundfusion
