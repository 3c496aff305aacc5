# Fast turns in place and short drives in the small office: up to 3 rad/s
# (the Kobuki's limit is 3.14 rad/s, 3 rad/s^2), with motion blur from the
# camera's rotation during a 20 ms exposure.
name: fast_turns
description: "turns in place at 1.5-3 rad/s with motion blur, short drives between"
world: small_office.yaml
seed: 1003
difficulties: [fast_turns, motion_blur]

camera:
  exposure_s: 0.02
  motion_blur: true
  motion_blur_samples: 9

robot:
  start: {x_m: 2.5, y_m: 3.0, yaw_deg: 0.0}

odometry:
  left_scale_error: 0.004
  right_scale_error: -0.003
  slip_sigma_sqrt_m: 0.003
  gyro_scale_error: 0.002
  gyro_bias_radps: 0.0005
  gyro_bias_walk_radps_sqrt_s: 0.00002
  gyro_noise_radps_sqrt_hz: 0.0015

drive:
  feedback: odometry
  segments:
    - wait: 1 s
    - {turn: 360 deg, speed_radps: 1.5}
    - forward: 0.5 m
    - {turn: -270 deg, speed_radps: 3.0}
    - {forward: 0.6 m, speed_mps: 0.4}
    - {turn: 180 deg, speed_radps: 2.5}
    - {forward: 0.6 m, speed_mps: 0.4}
    - {turn: -90 deg, speed_radps: 3.0}
    - {turn: 450 deg, speed_radps: 2.0}
    - wait: 1 s
