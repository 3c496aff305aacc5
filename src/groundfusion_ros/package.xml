<?xml version="1.0"?>
<package format="2">
  <name>groundfusion_ros</name>
  <version>0.1.0</version>
  <description>
    The ROS layer of groundfusion: the SLAM nodelet that turns ROS parameters into
    the core's config structs, synchronised RGB-D messages into core frames, and the
    core's results into poses, TF (map -> odom), maps and diagnostics.
  </description>
  <maintainer email="groundfusion@example.org">groundfusion developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>groundfusion_core</depend>
  <depend>groundfusion_msgs</depend>
  <depend>groundfusion_ros_common</depend>
  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>std_srvs</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>liboctomap-dev</depend>
  <depend>message_filters</depend>
  <depend>image_transport</depend>
  <depend>tf2_ros</depend>
  <test_depend>rostest</test_depend>
  <test_depend>groundfusion_sim</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>topic_tools</test_depend>
  <exec_depend>rospy</exec_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
