<launch>
  <!-- Stands in for the real robot's drivers in robot_launch.test: the
       simulator in wall-clock time publishes what the Kobuki driver (odom ->
       base_footprint on /tf) and the OpenNI2 driver (/camera/rgb/image_raw,
       /camera/depth_registered/image_raw, /camera/rgb/camera_info) would. -->
  <node pkg="groundfusion_sim" type="sim_node" name="robot_stand_in" output="screen" required="true">
    <param name="scenario" value="office_loop"/>
    <param name="drive_script" value="true"/>
    <env name="OMP_NUM_THREADS" value="1"/>
    <env name="OMP_WAIT_POLICY" value="passive"/>
  </node>
</launch>
