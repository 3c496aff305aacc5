// A TF lookup that waits for the transform, with a wall-clock bound.
#pragma once

#include <tf2_ros/buffer.h>

#include <string>

#include "groundfusion_core/geometry/se3.h"

namespace groundfusion_ros {

/// T (target <- source) at `stamp`, waiting up to `wait_s` of ROS time for
/// it, but never more than max(1 s, 10 wait_s) of wall time: with
/// /use_sim_time a clock that stops (a player that ended) must not block the
/// caller for ever. False with *error naming both frames, the stamp and TF's
/// reason when it is not there.
bool lookupTransform(const tf2_ros::Buffer& buffer, const std::string& target, const std::string& source,
                     const ros::Time& stamp, double wait_s, groundfusion::SE3* T, std::string* error);

}  // namespace groundfusion_ros
