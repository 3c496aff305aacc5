# Parameters of the groundfusion camera nodelet (private namespace), loaded by
# launch/camera.launch. The values here are the node's defaults (a test checks
# that they agree); docs/nodes/camera_nodelet.md documents each.

# openni2 (Asus Xtion / PrimeSense, or an .oni recording), freenect (Kinect v1)
# or synthetic (a moving test pattern, no hardware).
backend: openni2
# openni2: a device URI, an .oni path, or "" for the device_index-th device;
# freenect: a camera serial, or "" for the device_index-th Kinect.
device: ""
device_index: 0
width: 640
height: 480
fps: 30
# Depth registered to colour by the device (openni2: hardware registration;
# freenect: its registered-depth mode). Unregistered depth goes to depth/image_raw.
depth_registration: true
# openni2: depth / colour frame sync; image mirroring.
frame_sync: true
mirror: false
# freenect: bayer (the raw mosaic, debayered with OpenCV) or rgb (libfreenect's).
colour_format: bayer
# Colour and depth captured at most this far apart (s) make one frame; 0: half a period.
max_pair_dt_s: 0.0
# .oni recordings: loop, playback speed (1 as recorded, 0 as fast as read), and
# whether the recorded depth was registered.
oni_loop: false
oni_speed: 1.0
oni_depth_registered: false

# Stamps: device (the device clock mapped onto ROS time) or host (arrival time).
stamp_source: device
stamp_window_s: 10.0
stamp_reset_threshold_s: 0.5
stamp_reset_confirm_samples: 3
# Subtracted from the mapped stamps: the smallest capture-to-arrival delay (s).
fixed_latency_s: 0.0
# Bayer demosaicing: bilinear or edge_aware.
debayer: bilinear

# Retry a missing, failed or unplugged device every retry_period_s; a stream
# without a frame for no_frame_timeout_s is reopened.
retry_period_s: 2.0
grab_timeout_s: 0.5
no_frame_timeout_s: 3.0

# camera_calibration YAMLs ("" = from the device's field of view).
rgb_calibration_file: ""
depth_calibration_file: ""

# TF frames (openni2_launch's names); publish_tf false when the robot's URDF has them.
camera_link_frame: camera_link
rgb_frame: camera_rgb_frame
rgb_optical_frame: camera_rgb_optical_frame
depth_frame: camera_depth_frame
depth_optical_frame: camera_depth_optical_frame
publish_tf: true
rgb_frame_y_m: -0.045
depth_frame_y_m: -0.02

diagnostics_period_s: 1.0
queue_size: 5
repeat_error_period_s: 30.0
