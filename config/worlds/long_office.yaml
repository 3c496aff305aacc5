# An open-plan office, 20 m x 10 m x 3 m: two rows of desk clusters behind
# low partitions, three columns on the centre line, shelves and posters on the
# walls, a meeting corner and one colleague walking along the north aisle.
# Free lanes for the robot: y in [3.5, 4.4] and [5.6, 6.5], x in [1.5, 18.5].
name: long_office
description: "20 x 10 m open-plan office with desk rows, partitions and columns"
frame: "world: x east, y north, z up, floor at z = 0, metres"

materials:
  plaster: {type: paint, color: [0.80, 0.78, 0.72], contrast: 0.05, scale_m: 0.4}
  brick: {type: brick, color: [0.58, 0.28, 0.18], color2: [0.76, 0.74, 0.70]}
  concrete: {type: noise, color: [0.60, 0.60, 0.58], color2: [0.45, 0.45, 0.44], scale_m: 0.08, contrast: 0.45}
  carpet: {type: carpet, color: [0.30, 0.34, 0.40], color2: [0.14, 0.16, 0.20]}
  carpet_tiles: {type: tiles, color: [0.38, 0.36, 0.34], color2: [0.30, 0.28, 0.27], element_size_m: [0.5, 0.5], gap_m: 0.003, scale_m: 0.004, contrast: 0.5}
  ceiling: {type: tiles, color: [0.86, 0.86, 0.84], color2: [0.62, 0.62, 0.62], element_size_m: [0.6, 0.6], gap_m: 0.015, contrast: 0.1}
  desk_light: {type: wood, color: [0.78, 0.66, 0.50], color2: [0.60, 0.48, 0.34], element_size_m: [1.6, 0.8], gap_m: 0.0, contrast: 0.4}
  steel: {type: noise, color: [0.55, 0.56, 0.58], color2: [0.38, 0.39, 0.42], scale_m: 0.03, contrast: 0.5}
  partition: {type: carpet, color: [0.30, 0.42, 0.55], color2: [0.18, 0.26, 0.36], scale_m: 0.003, contrast: 0.7}
  partition_green: {type: carpet, color: [0.35, 0.50, 0.30], color2: [0.20, 0.30, 0.16], scale_m: 0.003, contrast: 0.7}
  shelf_wood: {type: wood, color: [0.70, 0.52, 0.34], color2: [0.48, 0.32, 0.18], element_size_m: [1.2, 0.1]}
  column: {type: noise, color: [0.74, 0.73, 0.70], color2: [0.58, 0.57, 0.55], scale_m: 0.05, contrast: 0.4}
  fabric: {type: noise, color: [0.25, 0.25, 0.30], color2: [0.12, 0.12, 0.15], scale_m: 0.006, contrast: 0.8}
  leaves: {type: noise, color: [0.15, 0.45, 0.12], color2: [0.04, 0.18, 0.04], scale_m: 0.03, contrast: 1.0}
  pot: {type: noise, color: [0.20, 0.20, 0.22], color2: [0.10, 0.10, 0.11], scale_m: 0.01, contrast: 0.4}

rooms:
  - name: open_plan
    min_m: [0.0, 0.0]
    max_m: [20.0, 10.0]
    height_m: 3.0
    wall_thickness_m: 0.2
    wall_material: plaster
    wall_materials: {south: brick, east: plaster, north: plaster, west: concrete}
    floor_material: carpet_tiles
    ceiling_material: ceiling
    doorways:
      - {wall: west, center_m: 5.0, width_m: 1.2, height_m: 2.2}
      - {wall: north, center_m: 10.0, width_m: 1.0, height_m: 2.1}

walls:
  # Low partitions facing the lanes (the camera at 1.6 m sees over them).
  - {name: partition_south, from_m: [2.0, 3.0], to_m: [16.0, 3.0], thickness_m: 0.05, height_m: 1.2, material: partition,
     openings: [{center_m: 7.0, width_m: 1.0, height_m: 1.2}]}
  - {name: partition_north, from_m: [2.0, 7.0], to_m: [16.0, 7.0], thickness_m: 0.05, height_m: 1.2, material: partition_green,
     openings: [{center_m: 5.0, width_m: 1.0, height_m: 1.2}, {center_m: 11.0, width_m: 1.0, height_m: 1.2}]}

tables:
  - {name: desk_s1, position_m: [3.0, 2.0], size_m: [1.6, 0.8], height_m: 0.74, material: desk_light, leg_material: steel}
  - {name: desk_s2, position_m: [4.7, 2.0], size_m: [1.6, 0.8], height_m: 0.74, material: desk_light, leg_material: steel}
  - {name: desk_s3, position_m: [10.0, 2.0], size_m: [1.6, 0.8], height_m: 0.74, material: desk_light, leg_material: steel}
  - {name: desk_s4, position_m: [11.7, 2.0], size_m: [1.6, 0.8], height_m: 0.74, material: desk_light, leg_material: steel}
  - {name: desk_s5, position_m: [13.4, 2.0], size_m: [1.6, 0.8], height_m: 0.74, material: desk_light, leg_material: steel}
  - {name: desk_n1, position_m: [3.5, 8.0], size_m: [1.6, 0.8], height_m: 0.74, material: desk_light, leg_material: steel}
  - {name: desk_n2, position_m: [5.2, 8.0], size_m: [1.6, 0.8], height_m: 0.74, material: desk_light, leg_material: steel}
  - {name: desk_n3, position_m: [8.0, 8.0], size_m: [1.6, 0.8], height_m: 0.74, material: desk_light, leg_material: steel}
  - {name: desk_n4, position_m: [14.0, 8.0], size_m: [1.6, 0.8], height_m: 0.74, material: desk_light, leg_material: steel}
  - {name: meeting_table, position_m: [18.2, 8.0], size_m: [1.8, 1.0], yaw_deg: 90, height_m: 0.74, top_thickness_m: 0.03, material: desk_light, leg_material: steel}

boxes:
  - {name: chair_s1, position_m: [3.0, 1.2], size_m: [0.45, 0.45, 0.9], material: fabric}
  - {name: chair_s3, position_m: [10.2, 1.2], size_m: [0.45, 0.45, 0.9], material: fabric}
  - {name: chair_n2, position_m: [5.0, 8.65], size_m: [0.45, 0.45, 0.9], material: fabric}
  - {name: cabinet_1, position_m: [7.3, 2.0], size_m: [0.5, 0.6, 1.1], material: steel}
  - {name: cabinet_2, position_m: [16.8, 2.0], size_m: [0.5, 0.6, 1.3], material: steel}
  - {name: printer, position_m: [19.5, 5.0], size_m: [0.6, 0.6, 1.0], material: steel}

shelves:
  - {name: shelf_n1, position_m: [2.0, 9.82], size_m: [1.2, 0.35, 1.9], yaw_deg: 0, levels: 5, material: shelf_wood, seed: 3}
  - {name: shelf_n2, position_m: [12.0, 9.82], size_m: [1.2, 0.35, 1.9], yaw_deg: 0, levels: 5, material: shelf_wood, seed: 4}
  - {name: shelf_n3, position_m: [13.4, 9.82], size_m: [1.2, 0.35, 1.9], yaw_deg: 0, levels: 5, material: shelf_wood, seed: 5}
  - {name: shelf_e1, position_m: [19.8, 2.5], size_m: [1.2, 0.35, 1.7], yaw_deg: -90, levels: 4, material: shelf_wood, seed: 6}

cylinders:
  - {name: column_1, position_m: [5.0, 5.0], radius_m: 0.25, height_m: 3.0, material: column}
  - {name: column_2, position_m: [10.0, 5.0], radius_m: 0.25, height_m: 3.0, material: column}
  - {name: column_3, position_m: [15.0, 5.0], radius_m: 0.25, height_m: 3.0, material: column}
  - {name: plant_pot, position_m: [0.5, 9.4], radius_m: 0.25, height_m: 0.5, material: pot}
  - {name: plant_leaves, position_m: [0.5, 9.4], base_z_m: 0.5, radius_m: 0.35, height_m: 0.9, material: leaves}

posters:
  - {name: poster_s1, center_m: [6.5, 0.0, 1.6], size_m: [0.7, 1.0], yaw_deg: 90, seed: 21}
  - {name: poster_s2, center_m: [15.0, 0.0, 1.6], size_m: [0.7, 1.0], yaw_deg: 90, seed: 22}
  - {name: poster_n1, center_m: [7.0, 10.0, 1.6], size_m: [0.6, 0.84], yaw_deg: -90, seed: 23}
  - {name: poster_n2, center_m: [16.5, 10.0, 1.6], size_m: [0.84, 0.6], yaw_deg: -90, seed: 24}
  - {name: poster_e1, center_m: [20.0, 6.8, 1.5], size_m: [0.6, 0.84], yaw_deg: 180, seed: 25}
  - {name: poster_w1, center_m: [0.0, 2.5, 1.5], size_m: [0.6, 0.84], yaw_deg: 0, seed: 26}
  - {name: poster_w2, center_m: [0.0, 7.5, 1.5], size_m: [0.6, 0.84], yaw_deg: 0, seed: 27}
  - {name: poster_col1, center_m: [5.0, 4.75, 1.4], size_m: [0.4, 0.56], yaw_deg: -90, seed: 28}
  - {name: poster_col3, center_m: [15.0, 5.25, 1.4], size_m: [0.4, 0.56], yaw_deg: 90, seed: 29}

pedestrians:
  - {name: colleague, path_m: [[1.5, 9.1], [11.0, 9.1]], speed_mps: 1.0, start_time_s: 2.0, seed: 3}

lighting:
  ambient: 0.35
  sun_direction: [0.2, -0.5, -1.0]
  sun_intensity: 0.2
  lights:
    - {position_m: [4.0, 3.0, 2.9], intensity: 0.3, falloff_m: 3.5}
    - {position_m: [10.0, 3.0, 2.9], intensity: 0.3, falloff_m: 3.5}
    - {position_m: [16.0, 3.0, 2.9], intensity: 0.3, falloff_m: 3.5}
    - {position_m: [4.0, 7.0, 2.9], intensity: 0.3, falloff_m: 3.5}
    - {position_m: [10.0, 7.0, 2.9], intensity: 0.3, falloff_m: 3.5}
    - {position_m: [16.0, 7.0, 2.9], intensity: 0.3, falloff_m: 3.5}
