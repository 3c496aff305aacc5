# Camera-to-base calibration in the small office: the robot stands 2.2 m in
# front of the checkerboard on the north wall (board_north, 8 x 6 inner
# corners, 5 cm squares), then turns to +-20 deg, drives 0.5 m towards the
# board and turns again, stopping 2 s at each of seven poses. The camera has
# office_loop's mount error (8 / -5 / 4 mm, 0.4 / -0.6 / 0.3 deg), which the
# calibration must find. The first stop is the paper's known-board set-up (the
# board's pose in the base frame is in the dataset's checkerboards.yaml); all
# seven give the hand-eye calibration, the floor in the depth supplying the
# camera height, roll and pitch that planar motion cannot (about 30 s).
name: calibration
description: "checkerboard in front of the robot at seven poses (camera-to-base calibration)"
world: small_office.yaml
seed: 1101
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

robot:
  start: {x_m: 3.7, y_m: 3.4, yaw_deg: 90.0}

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
    - wait: 2 s
    - turn: 20 deg
    - wait: 2 s
    - turn: -40 deg
    - wait: 2 s
    - turn: 20 deg
    - forward: 0.8 m
    - wait: 2 s
    - turn: 20 deg
    - wait: 2 s
    - turn: -40 deg
    - wait: 2 s
    - turn: 20 deg
    - wait: 2 s
