// Scripted drive: a closed-loop follower of a list of segments (forward,
// turn, arc, wait, goto) producing the velocity command (v, w).
//
// The plan is fixed at construction: each segment's start and goal pose are
// chained NOMINALLY from the start pose (segment i starts where segment i-1
// was planned to end), in the feedback frame (the odom frame for
// feedback = odometry, where the start pose is the origin; the world frame for
// ground_truth; goto goals are given in the world and mapped into odom through
// the nominal start pose). command() is then a pure function of (time, the
// feedback pose, the follower state = current segment index and the time it
// became active): deviations are corrected towards the plan, they do not
// accumulate from segment to segment.
//
// Control laws (speeds are the segment's or the defaults, the paper's 0.2 m/s
// and 0.4 rad/s; ramps keep within the deceleration limit so the robot stops
// on the goal):
//  - forward d: v = min(speed, sqrt(a |rem|)) along the segment's line, heading
//    held on the line with a cross-track correction; done when rem < tol.
//  - turn a: w = min(speed, sqrt(alpha |err|)) towards start_yaw + a; done
//    when |err| < angle tol (or overshot).
//  - arc (r, a): v = speed, w = v / r + radial and heading corrections; done
//    when the heading has swept a.
//  - wait s: (0, 0) for s seconds.
//  - goto p: turn towards p when the bearing error > 30 deg, else drive with a
//    heading correction; done within position tol (or when passed).
//
// Threading: not thread-safe; single owner.
#pragma once

#include <utility>
#include <vector>

#include "groundfusion_sim/scenario.h"

namespace groundfusion {
namespace sim {

class DriveScript {
 public:
  struct Pose2 {
    double x = 0.0, y = 0.0, yaw = 0.0;  // yaw unwrapped
  };

  /// `start_world`: the robot's start pose in the world.
  DriveScript(const DriveConfig& drive, const RobotConfig& robot, const Pose2& start_world);

  /// The command for time t_s and the feedback pose (in the feedback frame).
  std::pair<double, double> command(double t_s, const Pose2& pose);
  bool finished() const { return index_ >= static_cast<int>(plan_.size()); }
  int segmentIndex() const { return index_; }
  int segmentCount() const { return static_cast<int>(plan_.size()); }
  bool feedbackIsOdometry() const { return odometry_; }

  /// The planned (nominal) end pose of each segment, in the feedback frame.
  std::vector<Pose2> plannedPoses() const;

 private:
  struct Planned {
    DriveSegment seg;
    Pose2 start, goal;
  };
  /// Returns true and sets cmd if the segment is still active.
  bool control(const Planned& p, double t_s, const Pose2& pose, std::pair<double, double>* cmd);

  DriveConfig drive_;
  RobotConfig robot_;
  bool odometry_;
  std::vector<Planned> plan_;
  int index_ = 0;
  double active_since_s_ = -1.0;
};

}  // namespace sim
}  // namespace groundfusion
