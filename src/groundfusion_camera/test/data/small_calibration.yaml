# A 320x240 camera (test fixture: a size mismatch with a 640x480 stream).
image_width: 320
image_height: 240
camera_name: small
camera_matrix:
  rows: 3
  cols: 3
  data: [262.5, 0, 159.5, 0, 262.5, 119.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0, 0, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [262.5, 0, 159.5, 0, 0, 262.5, 119.5, 0, 0, 0, 1, 0]
