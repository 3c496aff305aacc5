<?xml version="1.0"?>
<package format="2">
  <name>groundfusion_camera</name>
  <version>0.1.0</version>
  <description>
    The RGB-D camera driver of groundfusion: a nodelet publishing the openni2_launch /
    freenect_launch topics (colour rgb8, registered depth 16UC1 in millimetres, both
    camera_info, the camera TF frames) from one of three frame sources: OpenNI2 (Asus
    Xtion / PrimeSense, or an .oni recording), libfreenect (Kinect v1, registered
    depth, Bayer colour debayered with OpenCV) or a synthetic pattern. The sources,
    the device-to-host clock mapping, the camera_info reading and the retry logic are
    a ROS-free library with their own gtests.
  </description>
  <maintainer email="groundfusion@example.org">groundfusion developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>groundfusion_core</depend>
  <depend>groundfusion_ros_common</depend>
  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>image_transport</depend>
  <depend>tf2_ros</depend>
  <depend>libopencv-dev</depend>
  <depend>libopenni2-dev</depend>
  <depend>libfreenect-dev</depend>
  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>gtest</test_depend>
  <exec_depend>rospy</exec_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
