<launch>
  <!-- The groundfusion SLAM nodelet in a nodelet manager, all parameters from
       config/ (slam.yaml for the node, tracking.yaml and fusion.yaml for the core).
       A thin entry point over the package's includable launch file,
       $(find groundfusion_ros)/launch/slam.launch (every argument is passed on).
         roslaunch launch/slam.launch [fusion_mode:=adaptive] [manager:=slam_manager]
           [start_manager:=false  (load into an existing manager, e.g. the camera's)]
           [extrinsic_source:=tf | calibration/camera_to_base.yaml] [loop_closure:=true]
           [shutdown_octomap_path:=/tmp/map.bt] [map_dir:=/path/to/maps]
           [rgb_topic:=... depth_topic:=... camera_info_topic:=... map_frame:=... ...]
       Topics, services and parameters: docs/nodes/slam_nodelet.md. -->
  <arg name="manager" default="slam_manager"/>
  <arg name="start_manager" default="true"/>
  <arg name="node_name" default="slam"/>
  <arg name="config" default="$(dirname)/../config/slam.yaml"/>
  <arg name="tracking_config" default="$(dirname)/../config/tracking.yaml"/>
  <arg name="fusion_config" default="$(dirname)/../config/fusion.yaml"/>
  <arg name="fusion_mode" default="adaptive"/>
  <arg name="extrinsic_source" default="tf"/>
  <!-- true | false, or "" for the config file's (config/slam.yaml: false). -->
  <arg name="loop_closure" default=""/>
  <arg name="shutdown_octomap_path" default=""/>
  <!-- Where ~save_map (and the save before a reset) writes; "" = $ROS_HOME/groundfusion_maps. -->
  <arg name="map_dir" default=""/>
  <arg name="map_publish_period_s" default="1.0"/>
  <!-- A launch-prefix for the manager, e.g. "$(dirname)/../scripts/run_idle.sh" (the
       demo's: the SLAM then takes only the CPU the simulator leaves). -->
  <arg name="manager_prefix" default=""/>
  <!-- Inputs, frames and the grid's topic (relative names: /camera/... at the top level). -->
  <arg name="rgb_topic" default="camera/rgb/image_raw"/>
  <arg name="depth_topic" default="camera/depth_registered/image_raw"/>
  <arg name="camera_info_topic" default="camera/rgb/camera_info"/>
  <arg name="image_transport" default="raw"/>
  <arg name="map_frame" default="map"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="base_frame" default="base_footprint"/>
  <arg name="grid_topic" default="map"/>

  <include file="$(find groundfusion_ros)/launch/slam.launch" pass_all_args="true"/>
</launch>
