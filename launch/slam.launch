<launch>
  <!-- The groundfusion SLAM nodelet in a nodelet manager, all parameters from
       config/ (slam.yaml for the node, tracking.yaml and fusion.yaml for the core).
         roslaunch launch/slam.launch [fusion_mode:=adaptive] [manager:=slam_manager]
           [start_manager:=false  (load into an existing manager, e.g. the camera's)]
           [extrinsic_source:=tf | calibration/camera_to_base.yaml]
           [shutdown_octomap_path:=/tmp/map.bt] [map_dir:=/path/to/maps]
       Topics, services and parameters: docs/nodes/slam_nodelet.md. -->
  <arg name="manager" default="slam_manager"/>
  <arg name="start_manager" default="true"/>
  <arg name="config" default="$(dirname)/../config/slam.yaml"/>
  <arg name="tracking_config" default="$(dirname)/../config/tracking.yaml"/>
  <arg name="fusion_config" default="$(dirname)/../config/fusion.yaml"/>
  <arg name="fusion_mode" default="adaptive"/>
  <arg name="extrinsic_source" default="tf"/>
  <arg name="shutdown_octomap_path" default=""/>
  <!-- Where ~save_map (and the save before a reset) writes; "" = $ROS_HOME/groundfusion_maps. -->
  <arg name="map_dir" default=""/>
  <arg name="map_publish_period_s" default="1.0"/>
  <!-- A launch-prefix for the manager, e.g. "$(dirname)/../scripts/run_idle.sh" (the
       demo's: the SLAM then takes only the CPU the simulator leaves). -->
  <arg name="manager_prefix" default=""/>

  <!-- OpenMP threads sleep between parallel regions instead of spinning: the
       camera driver (or the simulator) needs the same two cores. glibc serves
       every allocation of 1 MB or more (the map's arrays, the export's copies)
       from memory of its own, returned to the system when freed; by default it
       raises that threshold up to 32 MB as large blocks are freed, and the
       resident memory of a long run then grows with the holes they leave. -->
  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager"
        output="screen" launch-prefix="$(arg manager_prefix)">
    <env name="OMP_WAIT_POLICY" value="passive"/>
    <env name="MALLOC_MMAP_THRESHOLD_" value="1048576"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="slam" args="load groundfusion_ros/SlamNodelet $(arg manager)"
        output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <param name="tracking_config" value="$(arg tracking_config)"/>
    <param name="fusion_config" value="$(arg fusion_config)"/>
    <param name="fusion_mode" value="$(arg fusion_mode)"/>
    <param name="extrinsic_source" value="$(arg extrinsic_source)"/>
    <param name="shutdown_octomap_path" value="$(arg shutdown_octomap_path)"/>
    <param name="map_dir" value="$(arg map_dir)"/>
    <param name="map_publish_period_s" value="$(arg map_publish_period_s)"/>
  </node>
</launch>
