<launch>
  <!-- The simulated TurtleBot2 + Kinect in a world, speaking the robot's topics.
       roslaunch launch/sim.launch scenario:=office_loop [world:=long_office]
         [drive_script:=true] [rviz:=true] [use_sim_time:=true] [realtime_factor:=1.0]
         [record_bag:=/tmp/office.bag  (the camera topics, /tf, /tf_static, /odom into a
          rosbag with launch/record.launch, for launch/replay.launch bag:=...)] -->
  <arg name="scenario" default="office_loop"/>
  <arg name="world" default=""/>
  <arg name="use_sim_time" default="true"/>
  <arg name="realtime_factor" default="1.0"/>
  <arg name="drive_script" default="false"/>
  <arg name="shutdown_when_done" default="false"/>
  <arg name="duration_s" default="0.0"/>
  <arg name="depth_encoding" default="16UC1"/>
  <!-- The camera's static TF: "nominal" (the configured mount, what a robot's URDF says)
       or "true" (with the scenario's mount error: the truth a calibration is checked against). -->
  <arg name="camera_tf" default="nominal"/>
  <arg name="rviz" default="false"/>
  <!-- The renderer's OpenMP threads. 1 by default: next to the SLAM on two cores a
       two-thread render was no faster (~25 ms a frame either way) and waits for a second core. -->
  <arg name="render_threads" default="1"/>
  <!-- A launch-prefix for sim_node, e.g. "$(dirname)/../scripts/run_pinned.sh" (the demo's). -->
  <arg name="launch_prefix" default=""/>
  <arg name="rviz_config" default="$(dirname)/../rviz/sim.rviz"/>
  <!-- A rosbag of the robot's topics, as launch/record.launch writes on the robot ("" = none). -->
  <arg name="record_bag" default=""/>
  <arg name="record_compression" default="none"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="groundfusion_sim" type="sim_node" name="groundfusion_sim" output="screen" launch-prefix="$(arg launch_prefix)"
        required="$(arg shutdown_when_done)">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="world" value="$(arg world)"/>
    <param name="realtime_factor" value="$(arg realtime_factor)"/>
    <param name="drive_script" value="$(arg drive_script)"/>
    <param name="shutdown_when_done" value="$(arg shutdown_when_done)"/>
    <param name="duration_s" value="$(arg duration_s)"/>
    <param name="depth_encoding" value="$(arg depth_encoding)"/>
    <param name="camera_tf" type="str" value="$(arg camera_tf)"/>
    <!-- The renderer's OpenMP threads sleep between frames (the SLAM shares the cores). -->
    <env name="OMP_WAIT_POLICY" value="passive"/>
    <env name="OMP_NUM_THREADS" value="$(arg render_threads)"/>
  </node>

  <include if="$(eval record_bag != '')" file="$(dirname)/record.launch">
    <arg name="bag" value="$(arg record_bag)"/>
    <arg name="compression" value="$(arg record_compression)"/>
  </include>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(arg rviz_config)"/>
</launch>
