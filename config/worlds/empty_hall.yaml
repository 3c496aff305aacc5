# An empty hall, 16 m x 16 m x 4 m. The scenario keeps the robot within 1 m of
# the centre, so every wall is more than 5 m away, beyond the Kinect's 4.5 m:
# only the (textured) floor is within range.
name: empty_hall
description: "16 x 16 m empty hall; from its centre only the floor is within range"
frame: "world: x east, y north, z up, floor at z = 0, metres"

materials:
  concrete_floor: {type: noise, color: [0.58, 0.57, 0.55], color2: [0.36, 0.35, 0.34], scale_m: 0.15, contrast: 0.55}
  painted_block: {type: brick, color: [0.75, 0.75, 0.72], color2: [0.62, 0.62, 0.60], element_size_m: [0.39, 0.19], gap_m: 0.01, contrast: 0.15}
  roof: {type: paint, color: [0.7, 0.7, 0.7], contrast: 0.03}

rooms:
  - name: hall
    min_m: [0.0, 0.0]
    max_m: [16.0, 16.0]
    height_m: 4.0
    wall_thickness_m: 0.25
    wall_material: painted_block
    floor_material: concrete_floor
    ceiling_material: roof
    doorways:
      - {wall: south, center_m: 8.0, width_m: 3.0, height_m: 3.0}

lighting:
  ambient: 0.4
  sun_intensity: 0.2
  lights:
    - {position_m: [5.0, 5.0, 3.9], intensity: 0.5, falloff_m: 5.0}
    - {position_m: [11.0, 5.0, 3.9], intensity: 0.5, falloff_m: 5.0}
    - {position_m: [5.0, 11.0, 3.9], intensity: 0.5, falloff_m: 5.0}
    - {position_m: [11.0, 11.0, 3.9], intensity: 0.5, falloff_m: 5.0}
