# Along the walls of a plainly painted room, stopping 1 m in front of each wall
# so that blank paint fills the whole view (the camera's lowest ray meets the
# floor 1.36 m ahead), and turning in the corners.
name: low_texture
description: "blank painted walls filling the view in painted_room"
world: painted_room.yaml
seed: 1006
difficulties: [low_texture, blank_wall]

robot:
  start: {x_m: 2.5, y_m: 1.0, yaw_deg: 180.0}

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
    - forward: 1.5 m      # to (1.0, 1.0), the west wall 1 m ahead
    - wait: 2 s
    - turn: -90 deg       # facing north
    - forward: 3.0 m      # to (1.0, 4.0), the north wall 1 m ahead
    - wait: 2 s
    - turn: -90 deg       # facing east
    - forward: 2.0 m      # to (3.0, 4.0), the east wall 1 m ahead
    - wait: 2 s
    - turn: -90 deg       # facing south
    - forward: 3.0 m      # to (3.0, 1.0), the south wall 1 m ahead
    - wait: 2 s
    - turn: -90 deg       # facing west again
