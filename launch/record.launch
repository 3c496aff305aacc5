<launch>
  <!-- Records what the SLAM needs into a rosbag, for mapping later or on another
       machine with launch/replay.launch bag:=FILE.bag (docs/record_replay.md).
       On the robot's laptop, next to the base and camera drivers (no SLAM needed):
         roslaunch launch/record.launch bag:=$HOME/office.bag [compression:=lz4]
       With the simulator: roslaunch launch/sim.launch drive_script:=true record_bag:=/tmp/office.bag
       Ctrl-C (or the end of `duration`) closes the bag (rosbag writes FILE.bag.active
       until then). Default topics: the colour and registered depth images and the
       colour camera_info (the OpenNI2 / freenect driver's names, the simulator's too),
       /tf (odom -> base_footprint from the base driver) and /tf_static (the camera
       mount, if a driver publishes it), and the base's /odom. Raw 640x480 at 30 Hz is
       about 46 MB/s to disk (bench/results/bandwidth.md): check the disk keeps up.
       Start it before the camera driver (or the simulator) publishes, or its first
       frames are missed while the connections come up. -->
  <!-- The bag's path: a file name (relative to $ROS_HOME, ~/.ros) or an absolute path;
       "" = $ROS_HOME/<prefix>_<date-time>.bag. -->
  <arg name="bag" default=""/>
  <arg name="prefix" default="groundfusion"/>
  <arg name="rgb_topic" default="/camera/rgb/image_raw"/>
  <arg name="depth_topic" default="/camera/depth_registered/image_raw"/>
  <arg name="camera_info_topic" default="/camera/rgb/camera_info"/>
  <!-- The base's odometry message (none = not recorded; the SLAM reads odometry from /tf). -->
  <arg name="odom_topic" default="/odom"/>
  <arg name="odom_opt" value="$(eval '' if odom_topic in ('', 'none') else odom_topic)"/>
  <!-- The whole list (replaces the topics above when set), and topics to add to it. -->
  <arg name="topics" default="$(arg rgb_topic) $(arg depth_topic) $(arg camera_info_topic) /tf /tf_static $(arg odom_opt)"/>
  <arg name="extra_topics" default=""/>
  <!-- none | lz4 | bz2: chunks compressed as they are written. Measured on the
       simulator's 30 Hz topics (bench/results/bandwidth.md): lz4 76 % of the raw size
       for little CPU; bz2 50 %, but about two CPU seconds per second of images: it
       fell behind and lost frames on two cores. -->
  <arg name="compression" default="none"/>
  <!-- Stop after this long ("" = until Ctrl-C), e.g. 60 (s) or 5m. -->
  <arg name="duration" default=""/>
  <!-- rosbag's in-memory queue in MB: when the disk is slower than the camera,
       messages are dropped once it is full. -->
  <arg name="buffsize_mb" default="1024"/>
  <arg name="node_name" default="record"/>

  <arg name="output_opt" value="$(eval ('-O ' + bag) if bag != '' else ('-o ' + prefix))"/>
  <arg name="compression_opt" value="$(eval {'none': '', 'lz4': '--lz4', 'bz2': '--bz2'}[compression])"/>
  <arg name="duration_opt" value="$(eval ('--duration=' + str(duration)) if str(duration) != '' else '')"/>
  <node pkg="rosbag" type="record" name="$(arg node_name)" output="screen"
        args="$(arg output_opt) $(arg compression_opt) $(arg duration_opt) --buffsize=$(arg buffsize_mb)
              --tcpnodelay $(arg topics) $(arg extra_topics)"/>
</launch>
