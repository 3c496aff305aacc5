#include "groundfusion_ros_common/tf_lookup.h"

#include <algorithm>

#include "groundfusion_ros_common/conversions.h"

namespace groundfusion_ros {

bool lookupTransform(const tf2_ros::Buffer& buffer, const std::string& target, const std::string& source,
                     const ros::Time& stamp, double wait_s, groundfusion::SE3* T, std::string* error) {
  const ros::Time ros_deadline = ros::Time::now() + ros::Duration(std::max(0.0, wait_s));
  const ros::WallTime wall_deadline = ros::WallTime::now() + ros::WallDuration(std::max(1.0, 10.0 * wait_s));
  std::string why;
  while (!buffer.canTransform(target, source, stamp, &why)) {
    if (wait_s <= 0.0 || ros::Time::now() >= ros_deadline || ros::WallTime::now() >= wall_deadline || !ros::ok()) {
      *error = "TF " + target + " -> " + source + " at " + std::to_string(stamp.toSec()) + ": " + why;
      return false;
    }
    ros::WallDuration(0.002).sleep();
    why.clear();
  }
  try {
    *T = toSE3(buffer.lookupTransform(target, source, stamp).transform);
    return true;
  } catch (const tf2::TransformException& e) {
    *error = "TF " + target + " -> " + source + ": " + e.what();
    return false;
  }
}

}  // namespace groundfusion_ros
