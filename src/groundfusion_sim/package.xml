<?xml version="1.0"?>
<package format="2">
  <name>groundfusion_sim</name>
  <version>0.1.0</version>
  <description>
    Simulated TurtleBot2 (Kobuki) with a Kinect v1 for groundfusion: YAML worlds
    (rooms, corridors, furniture, posters, checkerboards, pedestrians) with
    procedural textures, a CPU triangle rasteriser producing registered colour
    and depth with the Kinect noise, quantisation and missing-depth models, a
    differential-drive base with Kobuki-style encoder/gyro odometry and bumper,
    scripted drives, difficult-case scenarios (dropped frames, pedestrians,
    blank walls, out-of-range corridors, fast turns) and a TUM-layout dataset
    writer with ground-truth trajectories, world point cloud and OctoMap.
    The core library groundfusion_sim_core is ROS-free; the ROS node publishes
    the Kobuki and OpenNI2 topics.
  </description>
  <maintainer email="groundfusion@example.org">groundfusion developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>groundfusion_core</depend>
  <depend>libopencv-dev</depend>
  <depend>liboctomap-dev</depend>
  <depend>eigen</depend>
  <depend>groundfusion_msgs</depend>
  <depend>groundfusion_ros_common</depend>
  <depend>roscpp</depend>
  <depend>nav_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>rostest</depend>
  <test_depend>gtest</test_depend>
</package>
