# A corridor 30 m long and 2.2 m wide. The scenario drives along its middle
# between x = 8 and x = 18, so both ends are more than 4.5 m (the Kinect's
# range) away: only the side walls and the floor give depth, and nothing
# constrains motion along the corridor geometrically.
name: corridor
description: "30 x 2.2 m corridor, ends beyond the sensor's 4.5 m range from the path"
frame: "world: x along the corridor (east), y across (north), z up, floor at z = 0, metres"

materials:
  plaster: {type: paint, color: [0.80, 0.78, 0.70], contrast: 0.06, scale_m: 0.3}
  plaster_blue: {type: paint, color: [0.55, 0.62, 0.72], contrast: 0.06, scale_m: 0.3}
  tiles: {type: tiles, color: [0.72, 0.70, 0.66], color2: [0.42, 0.41, 0.40], element_size_m: [0.4, 0.4], gap_m: 0.005, scale_m: 0.01, contrast: 0.35}
  ceiling: {type: tiles, color: [0.86, 0.86, 0.84], color2: [0.62, 0.62, 0.62], element_size_m: [0.6, 0.6], gap_m: 0.015, contrast: 0.1}
  door: {type: wood, color: [0.58, 0.38, 0.20], color2: [0.36, 0.22, 0.10], element_size_m: [2.2, 0.3], gap_m: 0.0}
  frame: {type: noise, color: [0.35, 0.35, 0.36], color2: [0.25, 0.25, 0.26], scale_m: 0.02, contrast: 0.3}
  skirting: {type: noise, color: [0.25, 0.22, 0.20], color2: [0.15, 0.13, 0.12], scale_m: 0.01, contrast: 0.4}
  steel: {type: noise, color: [0.55, 0.56, 0.58], color2: [0.38, 0.39, 0.42], scale_m: 0.03, contrast: 0.5}
  fire_red: {type: noise, color: [0.75, 0.10, 0.08], color2: [0.50, 0.05, 0.04], scale_m: 0.02, contrast: 0.3}

rooms:
  - name: corridor
    min_m: [0.0, 0.0]
    max_m: [30.0, 2.2]
    height_m: 2.7
    wall_thickness_m: 0.15
    wall_material: plaster
    wall_materials: {north: plaster_blue}
    floor_material: tiles
    ceiling_material: ceiling

boxes:
  # Doors 2 cm proud of the walls, with frames; skirting boards along the walls.
  - {name: door_s1, position_m: [5.0, 0.01], size_m: [0.9, 0.02, 2.05], material: door}
  - {name: door_s2, position_m: [10.5, 0.01], size_m: [0.9, 0.02, 2.05], material: door}
  - {name: door_s3, position_m: [16.0, 0.01], size_m: [0.9, 0.02, 2.05], material: door}
  - {name: door_s4, position_m: [21.5, 0.01], size_m: [0.9, 0.02, 2.05], material: door}
  - {name: door_s5, position_m: [27.0, 0.01], size_m: [0.9, 0.02, 2.05], material: door}
  - {name: door_n1, position_m: [7.7, 2.19], size_m: [0.9, 0.02, 2.05], material: door}
  - {name: door_n2, position_m: [13.2, 2.19], size_m: [0.9, 0.02, 2.05], material: door}
  - {name: door_n3, position_m: [18.7, 2.19], size_m: [0.9, 0.02, 2.05], material: door}
  - {name: door_n4, position_m: [24.2, 2.19], size_m: [0.9, 0.02, 2.05], material: door}
  - {name: skirting_s, position_m: [15.0, 0.006], size_m: [30.0, 0.012, 0.08], material: skirting}
  - {name: skirting_n, position_m: [15.0, 2.194], size_m: [30.0, 0.012, 0.08], material: skirting}
  - {name: extinguisher_cabinet, position_m: [12.0, 0.08], base_z_m: 0.8, size_m: [0.4, 0.16, 0.7], material: fire_red}
  - {name: radiator_1, position_m: [8.6, 0.05], base_z_m: 0.15, size_m: [1.0, 0.1, 0.6], material: steel}
  - {name: radiator_2, position_m: [19.6, 2.15], base_z_m: 0.15, size_m: [1.0, 0.1, 0.6], material: steel}

posters:
  - {name: notice_1, center_m: [6.5, 2.2, 1.5], size_m: [0.42, 0.6], yaw_deg: -90, seed: 31}
  - {name: notice_2, center_m: [9.3, 0.0, 1.5], size_m: [0.6, 0.42], yaw_deg: 90, seed: 32}
  - {name: notice_3, center_m: [11.4, 2.2, 1.45], size_m: [0.42, 0.6], yaw_deg: -90, seed: 33}
  - {name: notice_4, center_m: [14.2, 0.0, 1.5], size_m: [0.42, 0.6], yaw_deg: 90, seed: 34}
  - {name: notice_5, center_m: [16.3, 2.2, 1.5], size_m: [0.6, 0.84], yaw_deg: -90, seed: 35}
  - {name: notice_6, center_m: [18.0, 0.0, 1.5], size_m: [0.42, 0.6], yaw_deg: 90, seed: 36}
  - {name: notice_7, center_m: [21.0, 2.2, 1.5], size_m: [0.42, 0.6], yaw_deg: -90, seed: 37}

lighting:
  ambient: 0.35
  sun_intensity: 0.15
  lights:
    - {position_m: [4.0, 1.1, 2.6], intensity: 0.3, falloff_m: 3.0}
    - {position_m: [9.0, 1.1, 2.6], intensity: 0.3, falloff_m: 3.0}
    - {position_m: [14.0, 1.1, 2.6], intensity: 0.3, falloff_m: 3.0}
    - {position_m: [19.0, 1.1, 2.6], intensity: 0.3, falloff_m: 3.0}
    - {position_m: [24.0, 1.1, 2.6], intensity: 0.3, falloff_m: 3.0}
