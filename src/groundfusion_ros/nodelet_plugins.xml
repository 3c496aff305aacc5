<library path="lib/libgroundfusion_slam_nodelet">
  <class name="groundfusion_ros/SlamNodelet" type="groundfusion_ros::SlamNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Dense RGB-D SLAM with odometry fusion: tracking, fusion and surfel mapping on the
      CPU, publishing the map -> odom correction, poses, maps and tracking health.
    </description>
  </class>
</library>
