# office_loop's base, odometry and world with a small, slow camera, for the
# executor's action rostest (patterns_action.test): it needs the base, its
# odometry and the ground truth, not the images, and rendering 640x480 at
# 30 Hz would hold the simulator at real time. Its scripted drive is unused.
name: office_loop_action_test
description: "office_loop's robot in small_office, an 80x60 camera at 5 Hz"
world: small_office.yaml
seed: 1001
difficulties: []

camera:
  rate_hz: 5
  width: 80
  height: 60
  fx: 65.625
  fy: 65.625
  cx: 39.5
  cy: 29.5
  mount: {xyz_m: [0.0, 0.0, 1.6], rpy_deg: [0.0, 25.0, 0.0]}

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
    - wait: 1 s
