<launch>
  <!-- The real TurtleBot2 + Kinect. This launch file runs the SLAM; the robot's
       drivers are NOT in Debian 12 and must be provided by the user:
         * a Kobuki base driver publishing odom -> base_footprint on /tf (e.g.
           kobuki_node from source), and
         * the camera: groundfusion's camera nodelet (groundfusion_camera) runs in
           the SLAM's manager, camera_backend:=freenect for the Kinect v1 (default),
           openni2 for an Xtion / PrimeSense; or pass another driver's launch file
           as camera_launch (it must publish /camera/rgb/image_raw,
           /camera/depth_registered/image_raw 16UC1 mm and /camera/rgb/camera_info),
           or camera_backend:=none when the camera runs elsewhere.
       For example:
         roslaunch launch/robot.launch base_launch:=/path/kobuki.launch [camera_backend:=openni2]
       The camera extrinsic comes from the calibration YAML (no camera TF needed). -->
  <arg name="base_launch" default=""/>
  <arg name="camera_launch" default=""/>
  <arg name="camera_backend" default="freenect"/>
  <arg name="extrinsic" default="$(dirname)/../calibration/camera_to_base.yaml"/>
  <arg name="fusion_mode" default="adaptive"/>
  <arg name="rviz" default="false"/>
  <arg name="shutdown_octomap_path" default=""/>
  <!-- The SLAM's other arguments, as launch/slam.launch's (launch/replay.launch takes the
       same, so that a bag recorded on the robot maps as the robot would). -->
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

  <param name="/use_sim_time" value="false"/>
  <include if="$(eval base_launch != '')" file="$(arg base_launch)"/>
  <include if="$(eval camera_launch != '')" file="$(arg camera_launch)"/>
  <include if="$(eval camera_launch == '' and camera_backend != 'none')"
           file="$(find groundfusion_camera)/launch/camera.launch">
    <arg name="backend" value="$(arg camera_backend)"/>
    <arg name="manager" value="/slam_manager"/>
    <arg name="start_manager" value="false"/>
  </include>
  <include file="$(dirname)/slam.launch">
    <arg name="fusion_mode" value="$(arg fusion_mode)"/>
    <arg name="extrinsic_source" value="$(arg extrinsic)"/>
    <arg name="shutdown_octomap_path" value="$(arg shutdown_octomap_path)"/>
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
