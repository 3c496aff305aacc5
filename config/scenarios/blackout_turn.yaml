# office_loop with the camera blacked out for 4.2 s (126 frames) during the
# first 90 degree turn (8.3-12.5 s): the robot comes back facing a part of the
# office the map has barely seen (3 % of the view), so vision cannot re-acquire
# on the map. For the recovery that extends the map at the odometry pose
# (fusion.yaml recovery.extend_below_coverage); not part of the fusion study.
name: blackout_turn
description: "office loop, camera blacked out for 4.2 s during the first turn"
world: small_office.yaml
seed: 1001
difficulties: [frame_drops]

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

frame_drops:
  probability: 0.0
  run_start_probability: 0.0
  run_length: 1
  runs:
    - {start_s: 8.3, frames: 126}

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
