# A plain room, 4 m x 5 m x 2.6 m, with blank painted walls and a plain floor:
# near a wall the view holds nothing but uniform paint (photometrically blank,
# geometrically a single plane).
name: painted_room
description: "4 x 5 m room with blank painted walls and a plain floor (low texture)"
frame: "world: x east, y north, z up, floor at z = 0, metres"

materials:
  paint_white: {type: paint, color: [0.82, 0.81, 0.78], contrast: 0.01, scale_m: 0.8}
  paint_beige: {type: paint, color: [0.78, 0.72, 0.62], contrast: 0.01, scale_m: 0.8}
  linoleum: {type: paint, color: [0.55, 0.55, 0.52], contrast: 0.02, scale_m: 0.5}
  ceiling: {type: paint, color: [0.85, 0.85, 0.85], contrast: 0.01}
  cabinet: {type: paint, color: [0.60, 0.62, 0.65], contrast: 0.02}

rooms:
  - name: room
    min_m: [0.0, 0.0]
    max_m: [4.0, 5.0]
    height_m: 2.6
    wall_thickness_m: 0.12
    wall_material: paint_white
    wall_materials: {east: paint_beige}
    floor_material: linoleum
    ceiling_material: ceiling

boxes:
  - {name: cabinet, position_m: [3.7, 4.7], size_m: [0.5, 0.5, 0.9], material: cabinet}

lighting:
  ambient: 0.4
  sun_intensity: 0.15
  lights:
    - {position_m: [2.0, 2.5, 2.5], intensity: 0.5, falloff_m: 3.0}
