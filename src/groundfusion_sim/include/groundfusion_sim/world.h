// A simulated indoor world, parsed from a YAML file under config/worlds/.
//
// World frame: right-handed, z up, the floor at z = 0, metres and radians
// (angles are written in degrees in the YAML files, `*_deg`). x and y are the
// world's own floor-plan axes; `yaw` is measured from +x towards +y.
//
// A world holds rooms (axis-aligned rectangles with walls of a given thickness,
// doorways, floor and ceiling), free-standing walls, furniture (boxes, tables
// with thin tops, shelves, cylinders), posters, checkerboards, pedestrians and
// the lighting. Every surface refers to a named material with a procedural
// texture (see Material). The file format is documented in
// src/groundfusion_sim/README.md.
//
// Plain data, no threading concerns. loadWorld() validates everything and throws
// ConfigError naming the file, the line, the key and what was expected.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_sim/config_error.h"

namespace groundfusion {
class ConfigReader;
}

namespace groundfusion {
namespace sim {

/// Procedural texture families. All are evaluated from surface coordinates in
/// metres, so detail has a fixed physical size (a few mm to a few cm).
enum class MaterialType {
  kPaint,    // plain colour with a faint large-scale variation (low texture)
  kWood,     // planks with grain rings along the plank
  kBrick,    // running-bond bricks with mortar and per-brick colour
  kCarpet,   // fine multi-octave fibre noise
  kTiles,    // square tiles with grout and per-tile colour
  kPoster,   // a random graphic: colour blocks, a disc and lines of "text"
  kNoise,    // two-colour multi-octave value noise
  kChecker,  // black/white squares (used by checkerboards)
};

struct Material {
  std::string name;
  MaterialType type = MaterialType::kPaint;
  Eigen::Vector3f color{0.8f, 0.8f, 0.8f};   // main albedo, linear RGB in [0, 1]
  Eigen::Vector3f color2{0.3f, 0.3f, 0.3f};  // grain / mortar / grout / 2nd colour
  double scale_m = 0.02;      // feature size (grain spacing, noise cell, text line)
  Eigen::Vector2d element_size_m{0.215, 0.065};  // brick, tile or plank size (u, v)
  double gap_m = 0.01;        // mortar / grout width
  double contrast = 0.5;      // amplitude of the texture in [0, 1]
  std::uint32_t seed = 0;     // pattern seed (posters, per-element variation)
};

/// A doorway in one wall of a room: a gap from the floor up to height_m.
struct Doorway {
  std::string wall;       // "south" (y = min), "north" (y = max), "west", "east"
  double center_m = 0.0;  // along the wall from the room's min corner (x or y)
  double width_m = 0.9;
  double height_m = 2.1;
};

/// An axis-aligned room: interior [min_m, max_m] x [0, height_m], walls of
/// wall_thickness_m outside the interior, a floor and (optionally) a ceiling.
struct Room {
  std::string name;
  Eigen::Vector2d min_m{0.0, 0.0};
  Eigen::Vector2d max_m{5.0, 6.0};
  double height_m = 2.6;
  double wall_thickness_m = 0.12;
  // Wall materials in the order south, east, north, west.
  std::string wall_materials[4];
  std::string floor_material;
  std::string ceiling_material;
  bool has_ceiling = true;
  std::vector<Doorway> doorways;
};

/// An opening in a free-standing wall (a door when sill_m == 0, else a window).
struct WallOpening {
  double center_m = 0.0;  // along the wall from `from_m`
  double width_m = 0.9;
  double height_m = 2.1;  // top of the opening above the floor
  double sill_m = 0.0;    // bottom of the opening above the floor
};

/// A straight wall (or partition) from from_m to to_m, centred on that line.
struct Wall {
  std::string name;
  Eigen::Vector2d from_m{0.0, 0.0};
  Eigen::Vector2d to_m{1.0, 0.0};
  double thickness_m = 0.1;
  double height_m = 2.6;
  double base_z_m = 0.0;
  std::string material;
  std::vector<WallOpening> openings;
};

/// A solid box standing at (position_m, base_z_m), rotated by yaw about +z.
struct Box {
  std::string name;
  Eigen::Vector2d position_m{0.0, 0.0};  // centre of the footprint
  double base_z_m = 0.0;                 // height of the bottom face
  Eigen::Vector3d size_m{1.0, 1.0, 1.0}; // along the box's x, y and z
  double yaw_rad = 0.0;
  std::string material;
  std::string top_material;  // empty: same as material
};

/// A table: a thin planar top whose upper surface is at height_m, and four legs.
struct Table {
  std::string name;
  Eigen::Vector2d position_m{0.0, 0.0};
  Eigen::Vector2d size_m{1.6, 0.8};  // top length (x) and depth (y)
  double yaw_rad = 0.0;
  double height_m = 0.75;            // upper surface of the top
  double top_thickness_m = 0.025;
  double leg_width_m = 0.05;
  double leg_inset_m = 0.04;
  std::string material;       // top
  std::string leg_material;   // empty: same as material
};

/// An open shelf: two sides, `levels` boards, a back panel, optionally books.
struct Shelf {
  std::string name;
  Eigen::Vector2d position_m{0.0, 0.0};
  Eigen::Vector3d size_m{0.8, 0.35, 1.8};  // width (x), depth (y), height
  double yaw_rad = 0.0;                    // the open front faces the shelf's -y
  int levels = 5;
  double board_thickness_m = 0.02;
  std::string material;
  bool books = true;          // rows of coloured books on the boards
  std::uint32_t seed = 0;
};

/// An upright cylinder (column, bin, pot), drawn with `segments` facets.
struct Cylinder {
  std::string name;
  Eigen::Vector2d position_m{0.0, 0.0};
  double base_z_m = 0.0;
  double radius_m = 0.2;
  double height_m = 1.0;
  std::string material;
  int segments = 40;
};

/// A poster: a thin (3 mm) panel whose front faces the direction yaw_rad.
struct Poster {
  std::string name;
  Eigen::Vector3d center_m{0.0, 0.0, 1.5};
  Eigen::Vector2d size_m{0.6, 0.84};  // width, height
  double yaw_rad = 0.0;               // direction of the front face's normal
  std::uint32_t seed = 0;             // selects the graphic
  std::string material;               // empty: a kPoster material with `seed`
};

/// A planar checkerboard with rows x cols INNER corners and a white margin.
/// Board frame (OpenCV object frame): origin at the first inner corner, x along
/// a row (cols), y along a column (rows), z into the board (the front faces -z).
struct Checkerboard {
  std::string name;
  int cols = 8;                 // inner corners along x
  int rows = 6;                 // inner corners along y
  double square_size_m = 0.05;
  double margin_m = 0.03;       // white border beyond the outer squares
  double thickness_m = 0.005;
  SE3 T_W_board;                // pose of the board frame in the world
};

/// A person-sized shape (legs, torso, arms, head) walking along a polyline.
struct Pedestrian {
  std::string name;
  std::vector<Eigen::Vector2d> path_m;  // at least 2 points
  double speed_mps = 1.2;
  bool loop = false;          // true: closed loop, false: back and forth
  bool once = false;          // walk the path once and stand at its end
  double start_time_s = 0.0;  // stands at path_m[0] before this time
  double height_m = 1.75;
  std::string material;       // clothes
  std::uint32_t seed = 0;
};

struct PointLight {
  Eigen::Vector3d position_m{0.0, 0.0, 2.5};
  double intensity = 0.6;  // diffuse gain at distance 0
  double falloff_m = 4.0;  // gain / (1 + (d / falloff_m)^2)
};

struct Lighting {
  double ambient = 0.35;
  Eigen::Vector3d sun_direction{0.3, 0.2, -1.0};  // direction light travels
  double sun_intensity = 0.25;
  std::vector<PointLight> lights;
};

struct World {
  std::string name;
  std::string description;
  std::string file;  // the YAML file it was loaded from
  std::map<std::string, Material> materials;
  std::vector<Room> rooms;
  std::vector<Wall> walls;
  std::vector<Box> boxes;
  std::vector<Table> tables;
  std::vector<Shelf> shelves;
  std::vector<Cylinder> cylinders;
  std::vector<Poster> posters;
  std::vector<Checkerboard> checkerboards;
  std::vector<Pedestrian> pedestrians;
  Lighting lighting;

  /// The material by name; throws std::out_of_range naming it if unknown.
  const Material& material(const std::string& name) const;
};

/// Parses and validates a world file. Throws ConfigError naming the file,
/// the line, the key and what was expected.
World loadWorld(const std::string& path);
/// Same from the top level of a world file (its file names the world).
World parseWorld(ConfigReader& root);

/// Parses one pedestrian entry (shared with the scenario's extra pedestrians).
Pedestrian parsePedestrian(ConfigReader& entry);

/// Position (x, y) and heading of a pedestrian at time t_s.
void pedestrianState(const Pedestrian& p, double t_s, Eigen::Vector2d* position_m,
                     double* heading_rad, double* walked_m);

/// The inner corners of a checkerboard in world coordinates, row-major
/// (rows x cols), i.e. T_W_board * (c * s, r * s, 0).
std::vector<Eigen::Vector3d> checkerboardCornersWorld(const Checkerboard& board);

}  // namespace sim
}  // namespace groundfusion
