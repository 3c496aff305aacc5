# A Kinect v1 IR (depth) camera (test fixture).
image_width: 640
image_height: 480
camera_name: depth_A00362A12345
camera_matrix:
  rows: 3
  cols: 3
  data: [580.5, 0, 314.2, 0, 581.1, 241.7, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.0995, 0.3169, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [580.5, 0, 314.2, 0, 0, 581.1, 241.7, 0, 0, 0, 1, 0]
