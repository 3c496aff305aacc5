#include "groundfusion_sim/drive_script.h"

namespace groundfusion {
namespace sim {
namespace {

DriveFollowerConfig followerConfig(const DriveConfig& d, const RobotConfig& r) {
  DriveFollowerConfig c;
  c.linear_speed_mps = d.linear_speed_mps;
  c.angular_speed_radps = d.angular_speed_radps;
  c.repeat = d.repeat;
  c.position_tolerance_m = d.position_tolerance_m;
  c.angle_tolerance_rad = d.angle_tolerance_rad;
  c.max_accel_mps2 = r.max_accel_mps2;
  c.max_alpha_radps2 = r.max_alpha_radps2;
  c.max_w_radps = r.max_w_radps;
  return c;
}

}  // namespace

DriveScript::DriveScript(const DriveConfig& drive, const RobotConfig& robot, const Pose2& start_world)
    : odometry_(drive.feedback == "odometry"),
      // The plan's frame: odom (origin at the start, world goals mapped through
      // the start pose) or the world.
      follower_(drive.segments, followerConfig(drive, robot), odometry_ ? Pose2() : start_world,
                odometry_ ? start_world : Pose2()) {}

}  // namespace sim
}  // namespace groundfusion
