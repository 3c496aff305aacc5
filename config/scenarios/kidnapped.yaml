# office_loop's rectangle, and half way along its second side the base is
# lifted, carried 0.5 m back along its path and turned 20 deg, and put down
# again over 3 s, with the camera covered while it is carried (the Kobuki stops
# its wheels on a wheel drop; the gyro sees the turn). Nothing in the odometry
# says where the base went: the map must not be extended at a guessed pose.
name: kidnapped
description: "office loop, base lifted and carried 0.5 m back (turned 20 deg) with the camera covered"
world: small_office.yaml
seed: 1001
difficulties: [kidnapped]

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

base_faults:
  - {type: lift, start_s: 17.0, duration_s: 3.0, carry: {dx_m: -0.5, dy_m: 0.0, dyaw_deg: 20.0}, cover_camera: true}
