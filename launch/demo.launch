<launch>
  <!-- The demo: the simulated TurtleBot2 drives a scenario's scripted path in
       simulated time, the SLAM nodelet maps it, and the demo recorder saves the
       map and the ground truth into out_dir when the drive is over, then ends the
       launch. `make demo` runs it headless and evaluates the result.
         roslaunch launch/demo.launch [scenario:=office_loop] [realtime_factor:=1.0]
           [rviz:=true] [out_dir:=/tmp/groundfusion_demo] [record:=true] [loop_closure:=true]
       realtime_factor < 1 slows the simulator down so that the SLAM (sharing the
       two cores with it) fuses more of the 30 Hz frames. -->
  <arg name="scenario" default="office_loop"/>
  <arg name="realtime_factor" default="1.0"/>
  <arg name="rviz" default="false"/>
  <arg name="record" default="true"/>
  <arg name="out_dir" default="/tmp/groundfusion_demo"/>
  <arg name="fusion_mode" default="adaptive"/>
  <!-- Loop closure and relocalisation in the SLAM: true | false, or "" for
       the config file's (config/slam.yaml: false). -->
  <arg name="loop_closure" default=""/>
  <arg name="max_duration_s" default="300.0"/>
  <!-- The SLAM at idle CPU priority (scripts/run_idle.sh): the simulated Kinect is
       hardware on the robot and must not be slowed down by the SLAM it feeds. -->
  <arg name="slam_idle" default="true"/>
  <!-- The simulator pinned to one CPU (scripts/run_pinned.sh; with slam_idle, its
       single render thread then keeps its CPU and its cache). -->
  <arg name="sim_pinned" default="true"/>

  <include file="$(dirname)/sim.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="use_sim_time" value="true"/>
    <arg name="realtime_factor" value="$(arg realtime_factor)"/>
    <arg name="drive_script" value="true"/>
    <arg name="rviz" value="false"/>
    <arg if="$(arg sim_pinned)" name="launch_prefix" value="$(dirname)/../scripts/run_pinned.sh"/>
  </include>
  <include file="$(dirname)/slam.launch">
    <arg name="fusion_mode" value="$(arg fusion_mode)"/>
    <arg name="loop_closure" value="$(arg loop_closure)"/>
    <arg name="map_dir" value="$(arg out_dir)"/>
    <arg if="$(arg slam_idle)" name="manager_prefix" value="$(dirname)/../scripts/run_idle.sh"/>
  </include>
  <!-- Records ground truth and health, saves the map at the end, ends the launch;
       also places the ground-truth tree under map (map -> gt_world) for rviz. -->
  <node if="$(arg record)" pkg="groundfusion_ros" type="demo_recorder.py" name="demo_recorder"
        output="screen" required="true">
    <param name="out_dir" value="$(arg out_dir)"/>
    <param name="max_duration_s" value="$(arg max_duration_s)"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(dirname)/../rviz/slam.rviz"/>
</launch>
