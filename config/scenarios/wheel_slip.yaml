# office_loop's rectangle with a base that fails its odometry: held in place
# three times for 2 s while its wheels keep turning at the commanded speed (a
# chair leg, a carpet edge: the odometry reports 0.2 m/s, the base does not
# move, the gyro sees no turn), and wheels slipping (turning 1.5 x the distance
# driven) for 3 s on the last side. The drive follows the odometry, so the true
# loop ends 1.2 m short of the odometry's.
name: wheel_slip
description: "office loop, base stuck 3 x 2 s with its wheels turning, and 3 s of wheel slip"
world: small_office.yaml
seed: 1001
difficulties: [wheel_slip]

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
  - {type: stuck, start_s: 3.0, duration_s: 2.0}
  - {type: stuck, start_s: 15.0, duration_s: 2.0}
  - {type: stuck, start_s: 29.0, duration_s: 2.0}
  - {type: slip, start_s: 40.0, duration_s: 3.0, factor: 1.5}
