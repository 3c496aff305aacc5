<launch>
  <!-- Recorded data into the same SLAM nodelet, in simulated time. Either
         roslaunch launch/replay.launch dataset:=/path/to/tum_folder [rate:=0.25] [fusion_mode:=visual]
       (a TUM-layout folder: real TUM / ICL-NUIM, or simulate_dataset's output with
       odometry.txt and extrinsics.yaml, then fusion_mode:=adaptive works), or
         roslaunch launch/replay.launch bag:=/path/to/file.bag [rate:=1.0] [fusion_mode:=adaptive]
           [extrinsic:=calibration/camera_to_base.yaml]
       (rosbag play with clock, once the nodelet subscribes; the bag must hold the camera topics and /tf with
       odom -> base_footprint, and the camera mount on /tf_static unless extrinsic is a calibration YAML:
       launch/record.launch writes such a bag, docs/record_replay.md).
       Without odometry (real TUM data) use fusion_mode:=visual.
       The SLAM's arguments are those of the live launch files (robot.launch's extrinsic,
       fusion_mode, shutdown_octomap_path; slam.launch's topics, frames, config files,
       map_dir, manager), so a bag recorded on the robot maps as the robot would. -->
  <arg name="dataset" default=""/>
  <arg name="bag" default=""/>
  <arg name="rate" default="0.25"/>
  <arg name="loop" default="false"/>
  <!-- The bag's topics to play: rosbag play waits for a subscriber on each one played
       (wait_for_subscribers), so by default only what the SLAM reads (not /odom).
       all = every topic of the bag (then set wait_for_subscribers false if nothing
       subscribes to one of them, e.g. /odom). -->
  <arg name="bag_topics" default="/camera/rgb/image_raw /camera/depth_registered/image_raw /camera/rgb/camera_info /tf /tf_static"/>
  <arg name="wait_for_subscribers" default="true"/>
  <!-- Seconds of the bag to skip, and extra rosbag play options (e.g. "-u 30" to play 30 s). -->
  <arg name="start_s" default="0"/>
  <arg name="play_args" default=""/>
  <arg name="fusion_mode" default="visual"/>
  <arg name="rviz" default="false"/>
  <arg name="shutdown_octomap_path" default=""/>

  <!-- The SLAM, as in launch/robot.launch and launch/slam.launch. -->
  <!-- "tf" (the camera mount from the bag's /tf_static) or a calibration YAML, as robot.launch's. -->
  <arg name="extrinsic" default="tf"/>
  <arg name="manager" default="slam_manager"/>
  <arg name="start_manager" default="true"/>
  <arg name="node_name" default="slam"/>
  <arg name="manager_prefix" default=""/>
  <arg name="config" default="$(dirname)/../config/slam.yaml"/>
  <arg name="tracking_config" default="$(dirname)/../config/tracking.yaml"/>
  <arg name="fusion_config" default="$(dirname)/../config/fusion.yaml"/>
  <arg name="loop_closure" default=""/>
  <arg name="map_dir" default=""/>
  <arg name="map_publish_period_s" default="1.0"/>
  <arg name="rgb_topic" default="camera/rgb/image_raw"/>
  <arg name="depth_topic" default="camera/depth_registered/image_raw"/>
  <arg name="camera_info_topic" default="camera/rgb/camera_info"/>
  <arg name="image_transport" default="raw"/>
  <arg name="map_frame" default="map"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="base_frame" default="base_footprint"/>
  <arg name="grid_topic" default="map"/>

  <param name="/use_sim_time" value="true"/>
  <!-- When the data ends the SLAM keeps running: save with
       rosservice call /slam/save_map "name: 'replay'" (into ~/.ros/groundfusion_maps), then Ctrl-C
       (with shutdown_octomap_path the .bt is also written at exit). -->
  <node if="$(eval dataset != '')" pkg="groundfusion_ros" type="tum_player.py" name="tum_player"
        output="screen">
    <param name="dataset" value="$(arg dataset)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="loop" value="$(arg loop)"/>
  </node>
  <arg name="wait_opt" value="$(eval '--wait-for-subscribers' if wait_for_subscribers else '')"/>
  <arg name="loop_opt" value="$(eval '--loop' if loop else '')"/>
  <arg name="topics_opt" value="$(eval '' if bag_topics in ('', 'all') else ('--topics ' + bag_topics))"/>
  <node if="$(eval bag != '')" pkg="rosbag" type="play" name="rosbag_play" output="screen"
        args="--clock $(arg wait_opt) --rate $(arg rate) $(arg loop_opt) --start $(arg start_s) $(arg play_args)
              $(arg bag) $(arg topics_opt)"/>
  <include file="$(dirname)/slam.launch">
    <arg name="fusion_mode" value="$(arg fusion_mode)"/>
    <arg name="extrinsic_source" value="$(arg extrinsic)"/>
    <arg name="shutdown_octomap_path" value="$(arg shutdown_octomap_path)"/>
    <arg name="manager" value="$(arg manager)"/>
    <arg name="start_manager" value="$(arg start_manager)"/>
    <arg name="node_name" value="$(arg node_name)"/>
    <arg name="manager_prefix" value="$(arg manager_prefix)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="tracking_config" value="$(arg tracking_config)"/>
    <arg name="fusion_config" value="$(arg fusion_config)"/>
    <arg name="loop_closure" value="$(arg loop_closure)"/>
    <arg name="map_dir" value="$(arg map_dir)"/>
    <arg name="map_publish_period_s" value="$(arg map_publish_period_s)"/>
    <arg name="rgb_topic" value="$(arg rgb_topic)"/>
    <arg name="depth_topic" value="$(arg depth_topic)"/>
    <arg name="camera_info_topic" value="$(arg camera_info_topic)"/>
    <arg name="image_transport" value="$(arg image_transport)"/>
    <arg name="map_frame" value="$(arg map_frame)"/>
    <arg name="odom_frame" value="$(arg odom_frame)"/>
    <arg name="base_frame" value="$(arg base_frame)"/>
    <arg name="grid_topic" value="$(arg grid_topic)"/>
  </include>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(dirname)/../rviz/slam.rviz"/>
</launch>
