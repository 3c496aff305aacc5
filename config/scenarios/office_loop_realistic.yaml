# office_loop (the baseline: a closed 1.6 m x 2.0 m rectangle, ~52 s, in the
# small office at 0.2 m/s and 0.4 rad/s) with the Kinect v1's colour-stream
# faults: colour misregistered to the depth, 12 ms behind it, a 20 ms rolling
# shutter, auto exposure, white balance drift and motion blur (the
# colour_sensor "realistic" preset, groundfusion_sim README "Sensor models").
# Everything else is office_loop's.
name: office_loop_realistic
description: "office_loop with the Kinect v1 colour faults: misregistration, colour-depth offset, rolling shutter, auto exposure and white balance, motion blur"
world: small_office.yaml
seed: 1001
difficulties: []

camera:
  rate_hz: 30
  width: 640
  height: 480
  fx: 525.0
  fy: 525.0
  cx: 319.5
  cy: 239.5
  mount: {xyz_m: [0.0, 0.0, 1.6], rpy_deg: [0.0, 25.0, 0.0]}
  mount_error: {xyz_m: [0.008, -0.005, 0.004], rpy_deg: [0.4, -0.6, 0.3]}

colour_sensor: {preset: realistic}

robot:
  start: {x_m: 1.7, y_m: 2.0, yaw_deg: 0.0}

odometry:
  rate_hz: 50
  left_scale_error: 0.004
  right_scale_error: -0.003
  slip_sigma_sqrt_m: 0.003
  gyro_scale_error: 0.002
  gyro_bias_radps: 0.0005
  gyro_bias_walk_radps_sqrt_s: 0.00002
  gyro_noise_radps_sqrt_hz: 0.0015

drive:
  feedback: odometry
  linear_speed_mps: 0.2
  angular_speed_radps: 0.4
  segments:
    - forward: 1.6 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 1.6 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
