# long_office's loop driven three times (loop closure, issue 33): east along
# the south lane, back west along the north lane, around the three columns,
# three laps of 28 m (~330 s at 0.3 m/s), the odometry drifting as in
# long_office. The base follows its true pose (a robot driven along the same
# loop each time): on its drifting odometry it would leave the lane by the
# second lap.
name: long_office_laps
description: "the 12 x 2 m loop around the columns of the open-plan office, three laps"
world: long_office.yaml
seed: 1014
difficulties: [large_loop, repeated_loop]

robot:
  start: {x_m: 3.5, y_m: 4.0, yaw_deg: 0.0}

odometry:
  left_scale_error: 0.004
  right_scale_error: -0.003
  slip_sigma_sqrt_m: 0.003
  gyro_scale_error: 0.002
  gyro_bias_radps: 0.0005
  gyro_bias_walk_radps_sqrt_s: 0.00002
  gyro_noise_radps_sqrt_hz: 0.0015

drive:
  feedback: ground_truth
  linear_speed_mps: 0.3
  angular_speed_radps: 0.4
  segments:
    - forward: 12.0 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 12.0 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 12.0 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 12.0 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 12.0 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
    - forward: 12.0 m
    - turn: 90 deg
    - forward: 2.0 m
    - turn: 90 deg
