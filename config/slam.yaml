# Parameters of the groundfusion SLAM nodelet (private namespace).
# Loaded by launch/slam.launch; every key is documented in docs/nodes/slam_nodelet.md.
# The values here are the node's defaults (a test checks that they agree).

# REP-105 frames.
map_frame: map
odom_frame: odom
base_frame: base_footprint

# Colour / depth / camera-info synchronisation.
approximate_sync: true
sync_queue_size: 10
max_sync_dt_s: 0.02

# Odometry through TF: wait this long for odom -> base_footprint at an image stamp.
tf_wait_s: 0.1
# map -> odom is broadcast every transform_publish_period s (<= 0: once per
# processed frame, at the image stamp) from the latest estimate, stamped
# transform_tolerance s ahead of now; it holds its last value while no frame arrives.
transform_publish_period: 0.05
transform_tolerance: 0.05
# Camera-to-base extrinsic: "tf" (base_footprint -> camera optical frame) or a
# calibration YAML path (see calibration/).
extrinsic_source: tf

# The fusion of the base odometry with the visual estimate (fusion_mode,
# balance_scale, fixed_weight, weight_min, weight_max) is configured in
# config/fusion.yaml (~fusion_config); ROS parameters of those names, given by
# a launch file or dynamic_reconfigure, override it.

# Loop closure and relocalisation (the loop_closure block of config/fusion.yaml);
# this overrides its `enabled`.
loop_closure: false

# In a fused mode, a frame without odometry at its stamp: skipped with an error
# (true) or tracked visually with a warning (false).
require_odometry: true

# Real time: a frame that starts processing more than track_only_backlog_s after it
# arrived (the previous one took longer than the camera period) is tracked but not
# fused nor rendered, so that tracking keeps up with the camera; at most
# max_track_only_frames in a row. <= 0: every frame is fused (frames may be dropped).
track_only_backlog_s: 0.010
max_track_only_frames: 8
# Frames waiting for processing; a frame arriving at a full queue drops the oldest.
max_queued_frames: 15

# Publishing periods (<= 0 disables): the map cloud (~map_cloud, only while
# subscribed) and /diagnostics.
map_publish_period_s: 1.0
# The map cloud has one point per voxel of this size (the mean of its surfels),
# so that an office's map (several hundred thousand surfels, tens of MB as one
# point each) stays a few MB a message. 0: every surfel.
map_cloud_voxel_m: 0.02
diagnostics_period_s: 1.0
# The camera's frame rate the diagnostics check the synchronised frames against (Hz).
expected_camera_rate_hz: 30.0

# OctoMap (~octomap_markers) and 2D grid (grid_topic), rebuilt from a snapshot on a
# background thread every octomap_period_s (<= 0: only on save and at shutdown).
octomap_period_s: 5.0
# ~path (latched): at most once per path_publish_period_s (s; <= 0: every frame),
# at most max_path_poses poses (beyond, every other pose is dropped); ~pose and
# the saved trajectory.txt have every frame.
path_publish_period_s: 1.0
max_path_poses: 5000
octomap_resolution_m: 0.05
octomap_max_range_m: 4.0      # free-space rays are cut here
octomap_ray_step_px: 4        # every n-th pixel (of 640x480) of a keyframe casts a ray
keyframe_distance_m: 0.2      # keyframes for free-space carving
keyframe_angle_deg: 15.0
max_keyframes: 400
# Height band of the 2D grid (map frame, z up): floor + min .. floor + max.
floor_z_m: 0.0
min_obstacle_height_m: 0.05
max_obstacle_height_m: 1.7    # the TurtleBot2 with the Kinect shelf
grid_topic: /map
# OctoMap written at shutdown ("" = none); the save_map service writes all files.
shutdown_octomap_path: ""

# Time restarting (a looping bag, a restarted simulator) resets the map, but only
# when more than one message says so: the ROS clock gone back with the frames, or
# time_reset_confirm_frames frames in a row stamped more than time_reset_back_s (s)
# before the last processed one (each after the one before). A single stale frame
# is dropped. Before the reset the map is saved into map_dir/before_reset_<stamp>/
# ("" = $ROS_HOME/groundfusion_maps) unless save_before_reset is false.
time_reset_back_s: 1.0
time_reset_confirm_frames: 3
# A frame stamped more than this (s) after the ROS clock is dropped.
max_future_s: 1.0
map_dir: ""
save_before_reset: true
# true: the process's allocator keeps the memory a frame frees for the next frame
# (fewer page faults for every frame's images), at the cost of resident memory:
# each thread's arena may hold up to 256 MiB freed (bench/results/soak.md).
retain_freed_memory: false

# ROS 1 has no authentication: anyone who reaches the master can call the
# services. false: no ~reset, ~set_fusion_mode or dynamic_reconfigure (~save_map
# stays, and writes inside map_dir only).
mutating_services: true

# Inputs (the OpenNI2 driver's topics; the simulator publishes the same).
rgb_topic: /camera/rgb/image_raw
depth_topic: /camera/depth_registered/image_raw
camera_info_topic: /camera/rgb/camera_info
# The images' image_transport: raw, or an installed plugin (Debian 12 ships none
# besides raw; compressed_image_transport built from source adds "compressed").
image_transport: raw
# Core parameter files, relative paths from the launch file ("" = built-in defaults).
tracking_config: ""
fusion_config: ""
