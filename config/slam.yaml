# Parameters of the groundfusion SLAM nodelet (private namespace).
# Loaded by launch/slam.launch; every key is documented in README.md.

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
# Camera-to-base extrinsic: "tf" (base_footprint -> camera optical frame) or a
# calibration YAML path (see calibration/).
extrinsic_source: tf

# Fusion of the base odometry with the visual estimate (DESIGN.md 2.4).
fusion_mode: adaptive     # visual | odometry | fixed | adaptive | tight
balance_scale: 1.0        # s: weight a = clamp(s * d, weight_min, weight_max)
fixed_weight: 0.5         # a in the fixed mode
weight_min: 0.0
weight_max: 1.0

# Publishing periods (<= 0 disables).
map_publish_period_s: 1.0
diagnostics_period_s: 1.0

# Inputs (the OpenNI2 driver's topics; the simulator publishes the same).
rgb_topic: /camera/rgb/image_raw
depth_topic: /camera/depth_registered/image_raw
camera_info_topic: /camera/rgb/camera_info
# Core parameter files, relative paths from the launch file ("" = built-in defaults).
tracking_config: ""
fusion_config: ""
