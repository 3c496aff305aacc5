<launch>
  <!-- The movement-pattern executor (groundfusion_patterns), optionally with the SLAM.
       On the robot (the base and camera drivers running, as for robot.launch):
         roslaunch launch/patterns.launch pattern:=2 slam:=true
       In simulation (the office_loop scenario's robot, driven only by the executor):
         roslaunch launch/patterns.launch sim:=true pattern:=1 [slam:=true] [rviz:=true]
       Pattern 1: a full circle at each of `spots` spots `spacing_m` apart; Pattern 2:
       `loops` rectangles from the start corner, the first length_m x width_m, each
       growth_m larger. On the robot the executor waits (autostart false): start the
       parameters' pattern with rosservice call /patterns/start, or send a goal to the
       /patterns/execute action (groundfusion_msgs/ExecutePattern: a fixed pattern or
       one planned over a rectangle or /map); in simulation it starts at the first
       odometry (autostart:=true). It stops on the bumper, a cliff, or rosservice call
       /patterns/stop (/patterns/resume). -->
  <arg name="sim" default="false"/>
  <arg name="scenario" default="office_loop"/>
  <arg name="slam" default="false"/>
  <arg name="rviz" default="false"/>
  <arg name="pattern" default="1"/>
  <arg name="spots" default="3"/>
  <arg name="spacing_m" default="0.6"/>
  <arg name="loops" default="2"/>
  <arg name="length_m" default="1.2"/>
  <arg name="width_m" default="0.8"/>
  <arg name="growth_m" default="0.4"/>
  <arg name="clockwise" default="false"/>
  <arg name="extrinsic" default="$(dirname)/../calibration/camera_to_base.yaml"/>
  <arg name="shutdown_when_done" default="false"/>
  <!-- Off on the robot: a base that drives at the first odometry surprises people. -->
  <arg name="autostart" default="$(arg sim)"/>

  <include if="$(arg sim)" file="$(dirname)/sim.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="drive_script" value="false"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
  <include if="$(arg slam)" file="$(dirname)/slam.launch">
    <arg name="extrinsic_source" value="$(arg extrinsic)"/>
  </include>

  <node pkg="groundfusion_patterns" type="pattern_executor" name="patterns" output="screen"
        required="$(arg shutdown_when_done)">
    <param name="pattern" value="$(arg pattern)"/>
    <param name="spots" value="$(arg spots)"/>
    <param name="spacing_m" value="$(arg spacing_m)"/>
    <param name="loops" value="$(arg loops)"/>
    <param name="length_m" value="$(arg length_m)"/>
    <param name="width_m" value="$(arg width_m)"/>
    <param name="growth_m" value="$(arg growth_m)"/>
    <param name="clockwise" value="$(arg clockwise)"/>
    <param name="extrinsic" value="$(arg extrinsic)"/>
    <param name="shutdown_when_done" value="$(arg shutdown_when_done)"/>
    <param name="autostart" value="$(arg autostart)"/>
  </node>
</launch>
