<launch>
  <!-- Recorded data into the same SLAM nodelet, in simulated time. Either
         roslaunch launch/replay.launch dataset:=/path/to/tum_folder [rate:=0.25] [fusion_mode:=visual]
       (a TUM-layout folder: real TUM / ICL-NUIM, or simulate_dataset's output with
       odometry.txt and extrinsics.yaml, then fusion_mode:=adaptive works), or
         roslaunch launch/replay.launch bag:=/path/to/file.bag [rate:=1.0] [fusion_mode:=adaptive]
       (rosbag play with clock, once the nodelet subscribes; the bag must hold the camera topics and /tf with
       odom -> base_footprint and the camera mount).
       Without odometry (real TUM data) use fusion_mode:=visual. -->
  <arg name="dataset" default=""/>
  <arg name="bag" default=""/>
  <arg name="rate" default="0.25"/>
  <arg name="loop" default="false"/>
  <arg name="fusion_mode" default="visual"/>
  <arg name="rviz" default="false"/>
  <arg name="shutdown_octomap_path" default=""/>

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
  <node if="$(eval bag != '')" pkg="rosbag" type="play" name="rosbag_play" output="screen"
        args="--clock --wait-for-subscribers --rate $(arg rate) $(arg bag)"/>
  <include file="$(dirname)/slam.launch">
    <arg name="fusion_mode" value="$(arg fusion_mode)"/>
    <arg name="shutdown_octomap_path" value="$(arg shutdown_octomap_path)"/>
  </include>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(dirname)/../rviz/slam.rviz"/>
</launch>
