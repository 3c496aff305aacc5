<launch>
  <!-- The groundfusion camera nodelet, includable:
         <include file="$(find groundfusion_camera)/launch/camera.launch">
           <arg name="backend" value="freenect"/>   (openni2 | freenect | synthetic)
           <arg name="manager" value="/slam_manager"/>   (a running manager: its global name)
           <arg name="start_manager" value="false"/>      (join the SLAM's manager: zero-copy)
         </include>
       Topics in the namespace `camera`: rgb/image_raw, depth_registered/image_raw,
       their camera_info; parameters: config/camera.yaml and docs/nodes/camera_nodelet.md. -->
  <arg name="camera" default="camera"/>
  <arg name="backend" default="openni2"/>
  <arg name="device" default=""/>
  <!-- Started here (in the camera namespace), or, with start_manager false, a running
       manager by its global name, e.g. /slam_manager (launch/slam.launch's). -->
  <arg name="manager" default="camera_manager"/>
  <arg name="start_manager" default="true"/>
  <arg name="config" default="$(find groundfusion_camera)/config/camera.yaml"/>
  <arg name="rgb_calibration_file" default=""/>
  <arg name="depth_calibration_file" default=""/>
  <arg name="publish_tf" default="true"/>

  <group ns="$(arg camera)">
    <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager"
          output="screen"/>
    <node pkg="nodelet" type="nodelet" name="driver"
          args="load groundfusion_camera/CameraNodelet $(arg manager)" output="screen">
      <rosparam command="load" file="$(arg config)"/>
      <param name="backend" value="$(arg backend)"/>
      <param name="device" value="$(arg device)"/>
      <param name="rgb_calibration_file" value="$(arg rgb_calibration_file)"/>
      <param name="depth_calibration_file" value="$(arg depth_calibration_file)"/>
      <param name="publish_tf" value="$(arg publish_tf)"/>
    </node>
  </group>
</launch>
