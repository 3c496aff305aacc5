// The world as triangles for the rasteriser, plus solids for collisions and
// ground-truth visibility.
//
// Every box is 6 faces / 12 triangles, a cylinder `segments` facets plus two
// caps. Faces carry the material and a texture frame: vertical faces use
// s = p . u (u horizontal, = up x n) and t = p.z; horizontal faces s = p.x,
// t = p.y, all in world coordinates, so patterns continue across boxes.
// Posters and checkerboards override the frame of their front face.
//
// Ground truth: a face is `truth_visible` unless it is the outside of a room
// wall (faces away from the room). Contact faces (a box bottom on the floor,
// the floor under a box) are removed later by the solid test (world_truth.h).
//
// Plain data; build functions are pure.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "groundfusion_sim/world.h"

namespace groundfusion {
namespace sim {

struct Face {
  int material = 0;                 // index into SceneMesh::materials
  Eigen::Vector3f normal{0, 0, 1};  // outward unit normal (planar faces)
  Eigen::Vector3f origin{0, 0, 0};  // texture frame: s = (p - origin) . u_axis
  Eigen::Vector3f u_axis{1, 0, 0};  //                t = (p - origin) . v_axis
  Eigen::Vector3f v_axis{0, 1, 0};
  bool cylinder = false;            // curved side: normal and s from the axis
  Eigen::Vector2f axis_xy{0, 0};
  float radius = 0.f;
  bool truth_visible = true;
  bool dynamic = false;             // pedestrians: not part of the static truth
};

struct MeshTriangle {
  Eigen::Vector3f v[3];
  Eigen::Vector3f normal;  // outward unit normal of this triangle
  int face = 0;
};

/// A solid volume: an oriented box or an upright cylinder.
struct Solid {
  bool cylinder = false;
  Eigen::Vector3d center{0, 0, 0};
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // box axes in the world
  Eigen::Vector3d half{0.5, 0.5, 0.5};              // box half extents
  double radius = 0.0;                              // cylinder (axis = z, height 2 half.z)
  bool obstacle = true;                             // blocks the robot (not floor/ceiling)
  /// The ground truth treats faces inside it as hidden (contact faces). False
  /// for an open piece of furniture's bounding box (a shelf: an obstacle, but
  /// its boards and books are seen); its parts are then solids of their own.
  bool hides_surfaces = true;
  std::string name;

  bool contains(const Eigen::Vector3d& p, double margin = 0.0) const;
  double zMin() const;
  double zMax() const;
  /// Footprint on the floor: convex polygon (CCW) for boxes.
  std::vector<Eigen::Vector2d> footprint() const;
};

struct SceneMesh {
  std::vector<Material> materials;
  std::map<std::string, int> material_index;
  std::vector<Face> faces;
  std::vector<MeshTriangle> triangles;
  std::vector<Solid> solids;
  int static_triangles = 0;  // triangles before any dynamic ones

  int addMaterial(const Material& m);  // returns its index (replaces same name)
  int materialId(const std::string& name) const;  // throws std::out_of_range
};

/// Static geometry of a world (rooms, walls, furniture, posters, boards) and
/// the materials of its pedestrians.
SceneMesh buildStaticScene(const World& world);

/// Appends the pedestrians at time t_s (dynamic faces, no solids).
void addPedestrians(const World& world, double t_s, SceneMesh* mesh);

/// Adds an oriented box. `materials`: per face in the order +x, -x, +y, -y,
/// +z, -z of the box axes. Returns the index of its first face.
int addBox(SceneMesh* mesh, const Eigen::Vector3d& center, const Eigen::Matrix3d& R,
           const Eigen::Vector3d& half, const int materials[6], bool solid, bool dynamic,
           const std::string& name);

}  // namespace sim
}  // namespace groundfusion
