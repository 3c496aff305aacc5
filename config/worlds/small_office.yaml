# A small office, 5 m x 6 m x 2.6 m, with a desk (thin planar top, upper surface
# at 0.75 m), shelves with books, a sofa, cabinets, posters, a whiteboard, a
# plant and a checkerboard on the north wall. The robot's loop area is the free
# rectangle x in [1.4, 3.6], y in [1.6, 4.4].
name: small_office
description: "5 x 6 m office with furniture; desk top (2.5 cm thick) at 0.75 m"
frame: "world: x east, y north, z up, floor at z = 0, metres"

materials:
  plaster: {type: paint, color: [0.78, 0.76, 0.70], contrast: 0.05, scale_m: 0.3}
  brick: {type: brick, color: [0.55, 0.25, 0.17], color2: [0.75, 0.73, 0.68]}
  wood_panel: {type: wood, color: [0.62, 0.42, 0.24], color2: [0.38, 0.24, 0.12], element_size_m: [2.4, 0.2]}
  carpet: {type: carpet, color: [0.36, 0.38, 0.44], color2: [0.16, 0.17, 0.22]}
  ceiling: {type: tiles, color: [0.85, 0.85, 0.83], color2: [0.6, 0.6, 0.6], element_size_m: [0.6, 0.6], gap_m: 0.015, contrast: 0.1}
  desk_oak: {type: wood, color: [0.66, 0.47, 0.28], color2: [0.42, 0.27, 0.14], element_size_m: [1.8, 0.16], gap_m: 0.0}
  steel: {type: noise, color: [0.55, 0.56, 0.58], color2: [0.38, 0.39, 0.42], scale_m: 0.03, contrast: 0.5}
  blue_cabinet: {type: noise, color: [0.18, 0.30, 0.55], color2: [0.10, 0.17, 0.33], scale_m: 0.02, contrast: 0.6}
  fabric_red: {type: noise, color: [0.60, 0.15, 0.12], color2: [0.30, 0.06, 0.05], scale_m: 0.006, contrast: 0.8}
  shelf_wood: {type: wood, color: [0.72, 0.55, 0.36], color2: [0.50, 0.35, 0.20], element_size_m: [1.2, 0.1]}
  cardboard: {type: noise, color: [0.62, 0.46, 0.28], color2: [0.45, 0.32, 0.18], scale_m: 0.01, contrast: 0.5}
  whiteboard: {type: paint, color: [0.92, 0.92, 0.92], contrast: 0.02}
  leaves: {type: noise, color: [0.15, 0.45, 0.12], color2: [0.04, 0.18, 0.04], scale_m: 0.03, contrast: 1.0}
  pot: {type: noise, color: [0.55, 0.30, 0.20], color2: [0.35, 0.18, 0.12], scale_m: 0.01, contrast: 0.4}

rooms:
  - name: office
    min_m: [0.0, 0.0]
    max_m: [5.0, 6.0]
    height_m: 2.6
    wall_thickness_m: 0.12
    wall_material: plaster
    wall_materials: {south: brick, east: plaster, north: plaster, west: wood_panel}
    floor_material: carpet
    ceiling_material: ceiling
    doorways:
      - {wall: north, center_m: 4.2, width_m: 0.9, height_m: 2.1}

tables:
  - name: desk
    position_m: [0.45, 3.0]
    size_m: [1.6, 0.8]
    yaw_deg: 90
    height_m: 0.75
    top_thickness_m: 0.025
    material: desk_oak
    leg_material: steel

boxes:
  - {name: filing_cabinet, position_m: [0.35, 0.40], size_m: [0.5, 0.6, 1.3], material: steel}
  - {name: office_chair_seat, position_m: [1.05, 3.2], size_m: [0.45, 0.45, 0.45], material: fabric_red}
  - {name: office_chair_back, position_m: [1.25, 3.2], base_z_m: 0.45, size_m: [0.06, 0.45, 0.45], material: fabric_red}
  - {name: sofa_seat, position_m: [2.6, 0.45], size_m: [1.7, 0.8, 0.42], material: fabric_red}
  - {name: sofa_back, position_m: [2.6, 0.12], base_z_m: 0.42, size_m: [1.7, 0.16, 0.42], material: fabric_red}
  - {name: low_cabinet, position_m: [4.2, 0.30], size_m: [1.0, 0.5, 0.8], material: blue_cabinet, top_material: desk_oak}
  - {name: box_1, position_m: [2.4, 5.65], size_m: [0.5, 0.4, 0.35], yaw_deg: 8, material: cardboard}
  - {name: box_2, position_m: [2.45, 5.65], base_z_m: 0.35, size_m: [0.4, 0.35, 0.3], yaw_deg: -5, material: cardboard}
  - {name: box_3, position_m: [3.05, 5.7], size_m: [0.45, 0.45, 0.45], yaw_deg: 20, material: cardboard}
  - {name: whiteboard, position_m: [1.3, 5.985], base_z_m: 0.9, size_m: [1.2, 0.03, 0.9], material: whiteboard}

shelves:
  - {name: shelf_east_1, position_m: [4.82, 2.2], size_m: [1.2, 0.35, 1.9], yaw_deg: -90, levels: 5, material: shelf_wood, seed: 1}
  - {name: shelf_east_2, position_m: [4.82, 3.6], size_m: [1.0, 0.35, 1.6], yaw_deg: -90, levels: 4, material: shelf_wood, seed: 2}

cylinders:
  - {name: bin, position_m: [0.95, 2.0], radius_m: 0.14, height_m: 0.35, material: steel}
  - {name: plant_pot, position_m: [4.55, 5.55], radius_m: 0.2, height_m: 0.45, material: pot}
  - {name: plant_leaves, position_m: [4.55, 5.55], base_z_m: 0.45, radius_m: 0.32, height_m: 0.7, material: leaves}

posters:
  - {name: poster_west_1, center_m: [0.0, 2.2, 1.55], size_m: [0.6, 0.84], yaw_deg: 0, seed: 11}
  - {name: poster_west_2, center_m: [0.0, 4.3, 1.5], size_m: [0.5, 0.7], yaw_deg: 0, seed: 12}
  - {name: poster_north, center_m: [2.9, 6.0, 1.5], size_m: [0.7, 1.0], yaw_deg: -90, seed: 13}
  - {name: poster_east, center_m: [5.0, 4.7, 1.45], size_m: [0.6, 0.84], yaw_deg: 180, seed: 14}
  - {name: poster_east_2, center_m: [5.0, 1.0, 1.5], size_m: [0.84, 0.6], yaw_deg: 180, seed: 15}
  - {name: poster_south, center_m: [1.2, 0.0, 1.4], size_m: [0.5, 0.7], yaw_deg: 90, seed: 16}

checkerboards:
  # 8 x 6 inner corners, 5 cm squares, on the north wall at 1.0 m (centre).
  - {name: board_north, cols: 8, rows: 6, square_size_m: 0.05, margin_m: 0.03, center_m: [3.7, 5.99, 1.0], yaw_deg: -90}

lighting:
  ambient: 0.35
  sun_direction: [0.3, 0.2, -1.0]
  sun_intensity: 0.2
  lights:
    - {position_m: [1.5, 2.0, 2.5], intensity: 0.55, falloff_m: 3.0}
    - {position_m: [3.5, 4.2, 2.5], intensity: 0.55, falloff_m: 3.0}
