# A large loop through the open-plan office: east along the south lane, back
# west along the north lane, around the three columns (~100 s at 0.3 m/s).
name: long_office
description: "12 x 2 m loop around the columns of the open-plan office"
world: long_office.yaml
seed: 1007
difficulties: [large_loop]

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
