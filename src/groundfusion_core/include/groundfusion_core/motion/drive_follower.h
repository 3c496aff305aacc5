// A closed-loop follower of a list of drive segments (forward, turn, arc,
// wait, goto) for a differential-drive base, producing the velocity command
// (v, w). Shared by the simulator's scripted drive and the movement-pattern
// executor (groundfusion_patterns), so that the robot drives a pattern the
// way the simulator drives a scenario.
//
// The plan is fixed at construction: each segment's start and goal pose are
// chained NOMINALLY from the origin pose (segment i starts where segment i-1
// was planned to end), in the feedback frame (the frame of the poses given to
// command(), e.g. odom). goto goals are given in a goal frame and mapped into
// the feedback frame through goal_to_feedback. command() is then a pure
// function of (time, the feedback pose, the follower state = current segment
// index and the time it became active): deviations are corrected towards the
// plan, they do not accumulate from segment to segment.
//
// Control laws (speeds are the segment's or the defaults; ramps keep within
// half the acceleration limits so the base stops on the goal):
//  - forward d: v = min(speed, sqrt(a |rem|)) along the segment's line, heading
//    held on the line with a cross-track correction; done when rem < tol.
//  - turn a: w = min(speed, sqrt(alpha |err|)) towards start_yaw + a; done
//    when |err| < angle tol (or overshot).
//  - arc (r, a): v = speed, w = v / r + radial and heading corrections; done
//    when the heading has swept a.
//  - wait s: (0, 0) for s seconds.
//  - goto p: turn towards p when the bearing error > 30 deg, else drive with a
//    heading correction; done within position tol (or when passed).
// Units: metres, radians, seconds. Threading: not thread-safe; single owner.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

namespace groundfusion {

struct DriveSegment {
  enum class Type { kForward, kTurn, kArc, kWait, kGoto };
  Type type = Type::kForward;
  double distance_m = 0.0;   // kForward (negative: backwards)
  double angle_rad = 0.0;    // kTurn, kArc (positive: counter-clockwise)
  double radius_m = 0.0;     // kArc
  double duration_s = 0.0;   // kWait
  Eigen::Vector2d goal_m{0.0, 0.0};  // kGoto, in the goal frame
  double speed = 0.0;        // m/s (forward, arc, goto) or rad/s (turn); 0: default
};

struct DriveFollowerConfig {
  double linear_speed_mps = 0.2;  // the paper's speeds
  double angular_speed_radps = 0.4;
  int repeat = 1;                 // run the segment list this many times
  double position_tolerance_m = 0.02;
  double angle_tolerance_rad = 0.5 * M_PI / 180.0;
  // The base's limits.
  double max_accel_mps2 = 1.0;
  double max_alpha_radps2 = 3.0;
  double max_w_radps = 3.14;
};

/// A planar pose (metres, radians; yaw unwrapped).
struct DrivePose2 {
  double x = 0.0, y = 0.0, yaw = 0.0;
};

class DriveFollower {
 public:
  using Pose2 = DrivePose2;

  /// `origin`: where the plan starts, in the feedback frame; `feedback_in_goal`:
  /// the feedback frame's pose in the goal frame (odom feedback, world goals:
  /// the start pose in the world), whose inverse maps the goto goals.
  DriveFollower(const std::vector<DriveSegment>& segments, const DriveFollowerConfig& config,
                const Pose2& origin, const Pose2& feedback_in_goal = DrivePose2{});

  /// The command for time t_s and the feedback pose.
  std::pair<double, double> command(double t_s, const Pose2& pose);
  bool finished() const { return index_ >= static_cast<int>(plan_.size()); }
  int segmentIndex() const { return index_; }
  int segmentCount() const { return static_cast<int>(plan_.size()); }
  /// The planned (nominal) end pose of each segment, in the feedback frame.
  std::vector<Pose2> plannedPoses() const;

 private:
  struct Planned {
    DriveSegment seg;
    Pose2 start, goal;
  };
  /// Returns true and sets cmd if the segment is still active.
  bool control(const Planned& p, double t_s, const Pose2& pose, std::pair<double, double>* cmd);

  DriveFollowerConfig config_;
  std::vector<Planned> plan_;
  int index_ = 0;
  double active_since_s_ = -1.0;
};

}  // namespace groundfusion
