# Down the middle of a 30 m corridor, from x = 8 to x = 16 and back to x = 12:
# the ends are always more than 4.5 m away, so only the side walls and the
# floor are within range (degenerate along the corridor).
name: corridor_out_of_range
description: "straight drive along a corridor whose ends are beyond the sensor's range"
world: corridor.yaml
seed: 1004
difficulties: [out_of_range]

robot:
  start: {x_m: 8.0, y_m: 1.1, yaw_deg: 0.0}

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
    - forward: 8.0 m
    - turn: 180 deg
    - forward: 4.0 m
