<launch>
  <!-- The real TurtleBot2 + Kinect. This launch file runs the SLAM; the robot's
       drivers are NOT in Debian 12 and must be provided by the user:
         * a Kobuki base driver publishing odom -> base_footprint on /tf (e.g.
           kobuki_node from source), and
         * an OpenNI2 camera driver publishing /camera/rgb/image_raw,
           /camera/depth_registered/image_raw (registered depth, 16UC1 mm) and
           /camera/rgb/camera_info (e.g. openni2_camera / openni2_launch from
           source, with depth_registration:=true; groundfusion's own driver is a
           later issue).
       Pass their launch files to have them started here:
         roslaunch launch/robot.launch base_launch:=/path/kobuki.launch camera_launch:=/path/openni2.launch
       The camera extrinsic comes from the calibration YAML (no camera TF needed). -->
  <arg name="base_launch" default=""/>
  <arg name="camera_launch" default=""/>
  <arg name="extrinsic" default="$(dirname)/../calibration/camera_to_base.yaml"/>
  <arg name="fusion_mode" default="adaptive"/>
  <arg name="rviz" default="false"/>
  <arg name="shutdown_octomap_path" default=""/>

  <param name="/use_sim_time" value="false"/>
  <include if="$(eval base_launch != '')" file="$(arg base_launch)"/>
  <include if="$(eval camera_launch != '')" file="$(arg camera_launch)"/>
  <include file="$(dirname)/slam.launch">
    <arg name="fusion_mode" value="$(arg fusion_mode)"/>
    <arg name="extrinsic_source" value="$(arg extrinsic)"/>
    <arg name="shutdown_octomap_path" value="$(arg shutdown_octomap_path)"/>
  </include>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(dirname)/../rviz/slam.rviz"/>
</launch>
