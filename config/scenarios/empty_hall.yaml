# A 2 m square loop around the centre of an empty 16 x 16 m hall: every wall is
# more than 5 m away, so only the floor is within range.
name: empty_hall
description: "square loop in an empty hall; only the floor within range"
world: empty_hall.yaml
seed: 1005
difficulties: [floor_only]

robot:
  start: {x_m: 7.0, y_m: 7.0, yaw_deg: 0.0}

odometry:
  left_scale_error: 0.004
  right_scale_error: -0.003
  slip_sigma_sqrt_m: 0.003
  gyro_scale_error: 0.002
  gyro_bias_radps: 0.0005
  gyro_bias_walk_radps_sqrt_s: 0.00002
  gyro_noise_radps_sqrt_hz: 0.0015

drive:
  segments:
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
