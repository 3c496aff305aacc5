<?xml version="1.0"?>
<package format="2">
  <name>groundfusion_core</name>
  <version>0.1.0</version>
  <description>
    ROS-free algorithms of groundfusion: SE(3) geometry, the pinhole camera and
    image pyramids, RGB-D frames, TUM dataset I/O, trajectory evaluation (ATE/RPE),
    dense frame-to-model tracking on a surfel map, odometry to camera poses and
    its fusion with the visual estimate, tracking-failure recovery, and OctoMap /
    occupancy-grid export. Depends on Eigen, OpenCV, yaml-cpp and OctoMap; no roscpp.
  </description>
  <maintainer email="groundfusion@example.org">groundfusion developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>eigen</depend>
  <depend>libopencv-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>liboctomap-dev</depend>
  <depend>libceres-dev</depend>
  <test_depend>gtest</test_depend>
</package>
