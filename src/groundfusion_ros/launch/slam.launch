<launch>
  <!-- The groundfusion SLAM nodelet, includable from a user's launch file:
         <include file="$(find groundfusion_ros)/launch/slam.launch">
           <arg name="rgb_topic" value="/my_cam/rgb/image_raw"/>        (any arg below)
           <arg name="manager" value="/camera_manager"/>  <arg name="start_manager" value="false"/>
         </include>
       In place of RTAB-Map's rgbd_odometry + rtabmap include: the odometry comes from
       TF (odom_frame -> base_frame, the base driver's), the camera mount from TF or a
       calibration YAML (extrinsic_source), and the SLAM publishes map_frame -> odom_frame.

       Topics are relative names by default (camera/rgb/image_raw, ...): at the top level
       they are /camera/..., the OpenNI2 driver's; inside <group ns="robot1"> they are
       /robot1/camera/.... They can be set by the args, or remapped the usual ROS way: a
       <remap> in scope of the include (e.g. in the enclosing <group>) reaches the
       nodelet's subscriptions (nodelet load forwards its remappings to the manager):
         <group ns="robot1">
           <remap from="camera/rgb/image_raw" to="/my_cam/rgb/image_raw"/>
           <include file="$(find groundfusion_ros)/launch/slam.launch"/>
         </group>
       The args here override the same keys of the config file. Outputs: ~pose, ~path,
       ~health, ~map_cloud, ... in the nodelet's namespace (/slam/... by default),
       grid_topic, /tf, /diagnostics; services ~save_map, ~reset, ~set_fusion_mode.
       Everything: docs/nodes/slam_nodelet.md. -->

  <!-- The nodelet manager: started here (in the including namespace), or with
       start_manager false an existing manager by name (its global name, e.g. the
       camera driver's /camera/camera_manager), for zero-copy images. -->
  <arg name="manager" default="slam_manager"/>
  <arg name="start_manager" default="true"/>
  <!-- A launch-prefix for the manager started here (e.g. scripts/run_idle.sh). -->
  <arg name="manager_prefix" default=""/>
  <!-- The nodelet's name: its topics and services are under it (~pose = /<name>/pose). -->
  <arg name="node_name" default="slam"/>

  <!-- Configuration: the node's parameters (config/slam.yaml) and the core's files. The
       repository's config/ is beside the package sources (src/groundfusion_ros/../../config). -->
  <arg name="config_dir" default="$(find groundfusion_ros)/../../config"/>
  <arg name="config" default="$(arg config_dir)/slam.yaml"/>
  <arg name="tracking_config" default="$(arg config_dir)/tracking.yaml"/>
  <arg name="fusion_config" default="$(arg config_dir)/fusion.yaml"/>
  <!-- visual | odometry | fixed | adaptive | tight (docs/fusion.md). -->
  <arg name="fusion_mode" default="adaptive"/>
  <!-- "tf" (base_frame -> the camera's optical frame from TF) or a calibration YAML
       (e.g. calibration/camera_to_base.yaml). -->
  <arg name="extrinsic_source" default="tf"/>
  <!-- Loop closure and relocalisation (docs/loop_closure.md): true | false, or "" for
       the config file's loop_closure (config/slam.yaml: false). -->
  <arg name="loop_closure" default=""/>

  <!-- Inputs. -->
  <arg name="rgb_topic" default="camera/rgb/image_raw"/>
  <arg name="depth_topic" default="camera/depth_registered/image_raw"/>
  <arg name="camera_info_topic" default="camera/rgb/camera_info"/>
  <!-- raw, or an installed image_transport plugin (Debian 12 ships only raw). -->
  <arg name="image_transport" default="raw"/>
  <!-- REP-105 frames: the SLAM publishes map_frame -> odom_frame; the base driver
       odom_frame -> base_frame. -->
  <arg name="map_frame" default="map"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="base_frame" default="base_footprint"/>

  <!-- Outputs. -->
  <arg name="grid_topic" default="map"/>
  <!-- Where ~save_map (and the save before a reset) writes; "" = $ROS_HOME/groundfusion_maps. -->
  <arg name="map_dir" default=""/>
  <arg name="shutdown_octomap_path" default=""/>
  <arg name="map_publish_period_s" default="1.0"/>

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
  <node pkg="nodelet" type="nodelet" name="$(arg node_name)"
        args="load groundfusion_ros/SlamNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <param name="tracking_config" value="$(arg tracking_config)"/>
    <param name="fusion_config" value="$(arg fusion_config)"/>
    <param name="fusion_mode" value="$(arg fusion_mode)"/>
    <param name="extrinsic_source" value="$(arg extrinsic_source)"/>
    <param if="$(eval arg('loop_closure') != '')" name="loop_closure" type="bool" value="$(arg loop_closure)"/>
    <param name="rgb_topic" value="$(arg rgb_topic)"/>
    <param name="depth_topic" value="$(arg depth_topic)"/>
    <param name="camera_info_topic" value="$(arg camera_info_topic)"/>
    <param name="image_transport" value="$(arg image_transport)"/>
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <param name="grid_topic" value="$(arg grid_topic)"/>
    <param name="map_dir" value="$(arg map_dir)"/>
    <param name="shutdown_octomap_path" value="$(arg shutdown_octomap_path)"/>
    <param name="map_publish_period_s" value="$(arg map_publish_period_s)"/>
  </node>
</launch>
