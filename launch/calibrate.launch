<launch>
  <!-- Camera-to-base calibration from a checkerboard (groundfusion_calibration).
       On the robot: the base driver and the camera driver running (as for robot.launch),
         roslaunch launch/calibrate.launch
       then drive the base, the board in view, to 5-7 stops (turns of +-20 deg, 0.5-0.8 m
       towards the board between them), standing 2 s at each, and
         rosservice call /calibration/calibrate
       It writes calibration/camera_to_base.yaml (atomically) and publishes the result as
       base_footprint -> camera_rgb_optical_frame_calibrated.
       In simulation: roslaunch launch/calibrate.launch sim:=true
       drives the calibration scenario, solves after its seven stops, writes
       /tmp/groundfusion_calibration_sim.yaml (not the shipped file) and exits. -->
  <arg name="sim" default="false"/>
  <arg name="method" default="hand_eye"/>
  <!-- known_board: FILE or FILE:BLOCK with the board in base_footprint at the first stop
       (translation_m, rotation_xyzw); the simulator writes it into each dataset's
       checkerboards.yaml. -->
  <arg name="board_pose" default=""/>
  <arg name="board_cols" default="8"/>
  <arg name="board_rows" default="6"/>
  <arg name="square_size_m" default="0.05"/>
  <arg name="calibration_dir" default="$(dirname)/../calibration"/>
  <arg name="initial_extrinsic" default="$(arg calibration_dir)/camera_to_base.yaml"/>
  <arg name="output" default="$(eval '/tmp/groundfusion_calibration_sim.yaml' if arg('sim') else arg('calibration_dir') + '/camera_to_base.yaml')"/>
  <arg name="solve_after_stops" default="$(eval 7 if arg('sim') else 0)"/>
  <arg name="shutdown_when_done" default="$(arg sim)"/>
  <arg name="rviz" default="false"/>

  <include if="$(arg sim)" file="$(dirname)/sim.launch">
    <arg name="scenario" value="calibration"/>
    <arg name="drive_script" value="true"/>
    <arg name="camera_tf" value="true"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>

  <node pkg="groundfusion_calibration" type="calibration_node" name="calibration" output="screen"
        required="$(arg shutdown_when_done)">
    <param name="method" value="$(arg method)"/>
    <param name="board_pose" value="$(arg board_pose)"/>
    <param name="board_cols" value="$(arg board_cols)"/>
    <param name="board_rows" value="$(arg board_rows)"/>
    <param name="square_size_m" value="$(arg square_size_m)"/>
    <param name="initial_extrinsic" value="$(arg initial_extrinsic)"/>
    <param name="output" value="$(arg output)"/>
    <param name="solve_after_stops" value="$(arg solve_after_stops)"/>
    <param name="shutdown_when_done" value="$(arg shutdown_when_done)"/>
  </node>
</launch>
