<?xml version="1.0"?>
<package format="2">
  <name>groundfusion_msgs</name>
  <version>0.1.0</version>
  <description>
    Messages of groundfusion that std, sensor, nav and diagnostic messages cannot
    express: the Kobuki bumper event (kobuki_msgs is not packaged in Debian 12; same
    fields and constants, so tools written for the real base read it alike), the
    SLAM nodelet's per-frame tracking health, its services (save the map,
    switch the fusion mode), and the pattern executor's action (ExecutePattern).
  </description>
  <maintainer email="groundfusion@example.org">groundfusion developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>actionlib_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
