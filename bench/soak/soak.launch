<launch>
  <!-- The soak (bench/soak/run_soak.sh runs it with soak_logger.py beside it):
       the simulated TurtleBot2 drives office_loop's rectangle 14 times
       (soak_office.yaml) in simulated time, and the SLAM nodelet maps it at idle
       priority, as in the demo.
         roslaunch bench/soak/soak.launch [realtime_factor:=1.0] [map_dir:=DIR]
           [manager_prefix:=CMD (default scripts/run_idle.sh; e.g. a wrapper
            that runs heaptrack on it)] -->
  <arg name="realtime_factor" default="1.0"/>
  <arg name="map_dir" default="/tmp/groundfusion_soak_maps"/>
  <arg name="manager_prefix" default="$(dirname)/../../scripts/run_idle.sh"/>
  <include file="$(dirname)/../../launch/sim.launch">
    <arg name="scenario" value="$(dirname)/soak_office.yaml"/>
    <arg name="use_sim_time" value="true"/>
    <arg name="realtime_factor" value="$(arg realtime_factor)"/>
    <arg name="drive_script" value="true"/>
    <arg name="launch_prefix" value="$(dirname)/../../scripts/run_pinned.sh"/>
  </include>
  <include file="$(dirname)/../../launch/slam.launch">
    <arg name="map_dir" value="$(arg map_dir)"/>
    <arg name="manager_prefix" value="$(arg manager_prefix)"/>
  </include>
</launch>
