// Scripted drive: the scenario's segments (forward, turn, arc, wait, goto)
// followed closed-loop by the core's DriveFollower (motion/drive_follower.h,
// which has the control laws), in the odom frame for feedback = odometry
// (where the start pose is the origin; goto goals are given in the world and
// mapped into odom through the nominal start pose) or the world frame for
// ground_truth.
//
// Threading: not thread-safe; single owner.
#pragma once

#include <utility>
#include <vector>

#include "groundfusion_core/motion/drive_follower.h"
#include "groundfusion_sim/scenario.h"

namespace groundfusion {
namespace sim {

class DriveScript {
 public:
  using Pose2 = DriveFollower::Pose2;

  /// `start_world`: the robot's start pose in the world.
  DriveScript(const DriveConfig& drive, const RobotConfig& robot, const Pose2& start_world);

  /// The command for time t_s and the feedback pose (in the feedback frame).
  std::pair<double, double> command(double t_s, const Pose2& pose) { return follower_.command(t_s, pose); }
  bool finished() const { return follower_.finished(); }
  int segmentIndex() const { return follower_.segmentIndex(); }
  int segmentCount() const { return follower_.segmentCount(); }
  bool feedbackIsOdometry() const { return odometry_; }

  /// The planned (nominal) end pose of each segment, in the feedback frame.
  std::vector<Pose2> plannedPoses() const { return follower_.plannedPoses(); }

 private:
  bool odometry_;
  DriveFollower follower_;
};

}  // namespace sim
}  // namespace groundfusion
