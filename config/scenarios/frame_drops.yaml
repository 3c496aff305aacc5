# The office loop with dropped camera frames: isolated drops (3 %), random
# short runs, and three long explicit runs of 0.5 s, 1 s and 2 s.
name: frame_drops
description: "office loop with isolated drops and runs of dropped frames (0.5 s, 1 s, 2 s)"
world: small_office.yaml
seed: 1002
difficulties: [frame_drops]

robot:
  start: {x_m: 1.7, y_m: 2.0, yaw_deg: 0.0}

odometry:
  left_scale_error: 0.004
  right_scale_error: -0.003
  slip_sigma_sqrt_m: 0.003
  gyro_scale_error: 0.002
  gyro_bias_radps: 0.0005
  gyro_bias_walk_radps_sqrt_s: 0.00002
  gyro_noise_radps_sqrt_hz: 0.0015

frame_drops:
  probability: 0.03
  run_start_probability: 0.004
  run_length: 8
  runs:
    - {start_s: 9.0, frames: 15}
    - {start_s: 22.0, frames: 30}
    - {start_s: 36.0, frames: 60}

drive:
  segments:
    - forward: 1.6 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 1.6 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
