# Camera-to-base extrinsic T_B_C: the camera optical frame (z forward, x right,
# y down) in base_footprint (x forward, y left, z up). This default is the
# simulator's nominal mount (the paper's set-up): camera_link 1.6 m above the floor
# on the robot's axis, pitched 25 degrees down. The calibration node overwrites it
# with the measured extrinsic of a real robot.
parent_frame: base_footprint
child_frame: camera_rgb_optical_frame
translation_m: [0.0, 0.0, 1.6]
rotation_xyzw: [-0.596367810529, 0.596367810529, -0.379928196591, 0.379928196591]
source: "nominal mount: 1.6 m high, 25 deg pitch down (simulator default)"
