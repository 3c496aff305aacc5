# People crossing the view in the open-plan office: three cross the robot's
# lane 2-3 m ahead of it, one walks towards it along the other lane, and the
# world's colleague walks along the north aisle.
name: pedestrians
description: "pedestrians crossing the camera's view in long_office"
world: long_office.yaml
seed: 1008
difficulties: [pedestrians]

robot:
  start: {x_m: 3.0, y_m: 4.0, yaw_deg: 0.0}

odometry:
  left_scale_error: 0.004
  right_scale_error: -0.003
  slip_sigma_sqrt_m: 0.003
  gyro_scale_error: 0.002
  gyro_bias_radps: 0.0005
  gyro_bias_walk_radps_sqrt_s: 0.00002
  gyro_noise_radps_sqrt_hz: 0.0015

pedestrians:
  use_world: true
  extra:
    - {name: crosser_1, path_m: [[6.2, 3.3], [6.2, 6.8]], speed_mps: 1.2, once: true, start_time_s: 4.0, seed: 1}
    - {name: crosser_2, path_m: [[9.0, 6.8], [9.0, 3.3]], speed_mps: 1.0, once: true, start_time_s: 17.0, seed: 2}
    - {name: crosser_3, path_m: [[11.5, 3.3], [11.5, 6.8]], speed_mps: 1.3, once: true, start_time_s: 30.0, seed: 4}
    - {name: oncoming, path_m: [[15.5, 6.0], [2.5, 6.0]], speed_mps: 0.9, once: true, start_time_s: 8.0, seed: 5}

drive:
  segments:
    - forward: 10.0 m
    - turn: 180 deg
    - forward: 4.0 m
