<?xml version="1.0"?>
<package format="2">
  <name>groundfusion_calibration</name>
  <version>0.1.0</version>
  <description>
    The camera-to-base calibration node: picks checkerboard views while the base
    stands still, solves the extrinsic T_B_C with the core's calibration (the
    paper's known-board method or hand-eye with the floor), writes it to a
    calibration YAML atomically and publishes it as a static transform.
  </description>
  <maintainer email="groundfusion@example.org">groundfusion developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>groundfusion_core</depend>
  <depend>groundfusion_ros_common</depend>
  <depend>roscpp</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>message_filters</depend>
  <depend>tf2_ros</depend>
  <test_depend>rostest</test_depend>
  <test_depend>groundfusion_sim</test_depend>
  <test_depend>rospy</test_depend>
</package>
