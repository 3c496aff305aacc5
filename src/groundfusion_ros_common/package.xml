<?xml version="1.0"?>
<package format="2">
  <name>groundfusion_ros_common</name>
  <version>0.1.0</version>
  <description>
    What the groundfusion ROS nodes share: the strict reading of ROS parameters onto
    the core's config structs (with the names in effect and the unknown ones), and the
    conversions between sensor / geometry messages and the core's types (images through
    cv_bridge, camera_info with its lens distortion).
  </description>
  <maintainer email="groundfusion@example.org">groundfusion developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>groundfusion_core</depend>
  <depend>roscpp</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>cv_bridge</depend>
  <test_depend>rosunit</test_depend>
</package>
