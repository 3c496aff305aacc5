<launch>
  <!-- The movement-pattern executor (groundfusion_patterns), optionally with the SLAM.
       On the robot (the base and camera drivers running, as for robot.launch):
         roslaunch launch/patterns.launch pattern:=2 slam:=true [loop_closure:=true]
       In simulation (the office_loop scenario's robot, driven only by the executor):
         roslaunch launch/patterns.launch sim:=true pattern:=1 [slam:=true] [rviz:=true]
       Pattern 1: a full circle at each of `spots` spots `spacing_m` apart; Pattern 2:
       `loops` rectangles from the start corner, the first length_m x width_m, each
       growth_m larger. On the robot the executor waits (autostart false): start the
       parameters' pattern with rosservice call /patterns/start, or send a goal to the
       /patterns/execute action (groundfusion_msgs/ExecutePattern: a fixed pattern or
       one planned over a rectangle or /map); in simulation it starts at the first
       odometry (autostart:=true). It stops on the bumper, a cliff, or rosservice call
       /patterns/stop (/patterns/resume).
       On the robot the executor's command goes through the velocity multiplexer
       (mux, default true unless sim): it publishes on /cmd_vel_mux/input/patterns, the
       lowest of the Kobuki arrangement (launch/base_mux.launch, started here), below
       the safety controller, teleop and navigation; mux:=false publishes straight on
       base_cmd_topic (when a mux of your own runs, set cmd_topic to its input). In
       simulation it publishes on /mobile_base/commands/velocity, the topic the
       simulator listens on (mux:=true puts the mux in between there too). -->
  <arg name="sim" default="false"/>
  <arg name="scenario" default="office_loop"/>
  <arg name="slam" default="false"/>
  <!-- With slam: loop closure true | false (Pattern 2's loops are made for it), or
       "" for the config file's (config/slam.yaml: false). -->
  <arg name="loop_closure" default=""/>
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
  <arg name="mux" default="$(eval not sim)"/>
  <arg name="base_cmd_topic" default="/mobile_base/commands/velocity"/>
  <arg name="cmd_topic" default="$(eval '/cmd_vel_mux/input/patterns' if mux else base_cmd_topic)"/>

  <include if="$(arg sim)" file="$(dirname)/sim.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="drive_script" value="false"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
  <include if="$(arg slam)" file="$(dirname)/slam.launch">
    <arg name="extrinsic_source" value="$(arg extrinsic)"/>
    <arg name="loop_closure" value="$(arg loop_closure)"/>
  </include>

  <include if="$(arg mux)" file="$(dirname)/base_mux.launch">
    <arg name="base_cmd_topic" value="$(arg base_cmd_topic)"/>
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
    <param name="cmd_topic" value="$(arg cmd_topic)"/>
  </node>
</launch>
