// Ground truth of the static world for map evaluation: a dense point sampling
// of all visible static surfaces with normals and albedo, and a voxel
// occupancy grid (OctoMap OcTree) of the voxels those surfaces pass through.
//
// "Visible" surfaces: every face of the static scene except the outsides of
// room walls and contact faces (a point is dropped when the point 3 mm along
// its normal lies inside a solid, e.g. a box's bottom on the floor or the floor
// under a box). Pedestrians are dynamic and excluded. Ceilings are included.
//
// Sampling: each triangle is sampled on a square lattice of `spacing_m` in its
// face's texture frame (anchored in the world, so neighbouring triangles of a
// face neither overlap nor leave gaps); cylinder facets use their own frame.
//
// Pure functions, thread-safe (sampling uses OpenMP).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "groundfusion_sim/scene_mesh.h"

namespace octomap {
class OcTree;
}

namespace groundfusion {
namespace sim {

struct SurfacePoint {
  Eigen::Vector3f position_m;
  Eigen::Vector3f normal;
  std::uint8_t rgb[3];
};

std::vector<SurfacePoint> sampleWorldSurface(const SceneMesh& mesh, double spacing_m);

/// Writes a binary little-endian PLY (x y z nx ny nz red green blue).
/// Throws std::runtime_error naming the file on failure.
void writePly(const std::string& path, const std::vector<SurfacePoint>& points);

/// Occupied voxels of the visible static surfaces at `resolution_m` (sampled
/// at a quarter of the resolution). The caller owns the tree.
octomap::OcTree* buildOccupancy(const SceneMesh& mesh, double resolution_m, size_t* occupied);

}  // namespace sim
}  // namespace groundfusion
