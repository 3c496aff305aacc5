<?xml version="1.0"?>
<package format="2">
  <name>groundfusion_patterns</name>
  <version>0.1.0</version>
  <description>
    The movement-pattern executor: drives the TurtleBot2 base through the paper's
    Movement Pattern 1 (a full circle at each spot) or Pattern 2 (growing closed
    loops that overlap), closed-loop on odometry within speed and acceleration
    limits, stopping on the bumper, a cliff, an obstacle seen in the depth image,
    or a command, and reporting its progress; as the parameters' pattern through
    services, or as an actionlib action (a fixed pattern or one planned over an
    area) with feedback, preemption and a result. Also a velocity multiplexer in the
    yocs_cmd_vel_mux format (cmd_vel_mux), which puts the executor below a safety
    controller, teleop and navigation on the real Kobuki base.
  </description>
  <maintainer email="groundfusion@example.org">groundfusion developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>groundfusion_core</depend>
  <depend>groundfusion_msgs</depend>
  <depend>groundfusion_ros_common</depend>
  <depend>roscpp</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>actionlib</depend>
  <depend>actionlib_msgs</depend>
  <depend>tf2_ros</depend>
  <test_depend>rostest</test_depend>
  <test_depend>roslib</test_depend>
  <test_depend>groundfusion_sim</test_depend>
  <test_depend>rospy</test_depend>
  <test_depend>rosunit</test_depend>
</package>
