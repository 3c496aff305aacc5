// Maps for navigation from the dense map: an OctoMap (3D occupancy) and a 2D
// occupancy grid, written in the formats the ROS navigation stack reads.
//
// OctoMap (buildOctoMap): occupied cells are the voxels that contain at least
// `min_surfels_per_voxel` stable surfels; free cells are the voxels traversed by
// rays from keyframe camera centres through their (subsampled) depth pixels,
// up to one voxel before the measured surface (one ray per end voxel and
// keyframe, to its centre; a free voxel's log-odds are the number of keyframes
// whose rays cross it times logodds(prob_miss), clamped: OctoMap's
// insertPointCloud with `discretize`). Occupied wins: a voxel with surfels is
// never free; it is set to the clamping maximum, so grazing rays cannot erase
// a wall. Everything is expressed in an output frame given by
// T_out_W (e.g. the gravity-aligned ROS map frame), metres.
//
// 2D grid (projectToGrid): a column of the OctoMap is occupied if any occupied
// voxel lies in the robot's height band [floor + min_obstacle_height,
// floor + max_obstacle_height], free if it is not occupied and has a free voxel
// in the band (or at floor level), unknown otherwise. Values as
// nav_msgs/OccupancyGrid: -1 unknown, 0 free, 100 occupied; row-major, row 0
// at origin_y (the bottom of the map).
//
// Files: writeOctoMapBinary (.bt) and writeMapServerFiles (.pgm + .yaml in
// map_server's format, trinary) are atomic (temporary file + rename).
// Threading: pure functions; buildOctoMap is single-threaded (OctoMap is not
// thread-safe for updates).
#pragma once

#include <octomap/OcTree.h>

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {

struct OctoMapConfig {
  double resolution_m = 0.05;
  int min_surfels_per_voxel = 1;
  double max_range_m = 4.0;      // rays longer than this are cut (free up to here)
  int ray_step_px = 4;           // every n-th pixel in x and y casts a ray
  double prob_miss = 0.4;        // OctoMap free update probability
  double clamping_min = 0.12;
  double clamping_max = 0.97;

  void validate() const;  // throws std::invalid_argument naming the field
};

/// A keyframe for free-space carving: its pose, intrinsics and depth (metres).
struct KeyframeDepth {
  SE3 T_W_C;
  PinholeCamera camera;
  cv::Mat depth_m;  // CV_32FC1, 0 = invalid
  int frame_index = -1;  // the SLAM system's index of the frame (-1: unknown)
};

struct OctoMapStats {
  size_t occupied_leaves = 0;
  size_t free_leaves = 0;
  size_t surfels_used = 0;
  size_t rays_cast = 0;
};

/// The OctoMap's voxels before they go into a tree: every known voxel (free
/// or occupied) at the finest level with its log-odds and centre (output frame).
struct VoxelOccupancy {
  struct Voxel {
    octomap::OcTreeKey key;
    float log_odds;
    double x, y, z;  // centre, metres (as the tree's leaf iterator)
  };
  double resolution_m = 0.05;
  std::vector<Voxel> voxels;
};

/// Classifies the voxels from surfel positions (world frame W) and keyframes
/// (the work of buildOctoMap without the tree). stats: voxel counts.
VoxelOccupancy classifyVoxels(const std::vector<Eigen::Vector3f>& surfels_W,
                              const std::vector<KeyframeDepth>& keyframes, const SE3& T_out_W,
                              const OctoMapConfig& config, OctoMapStats* stats = nullptr);

/// The OctoMap of classified voxels (stats: leaf counts of the pruned tree).
std::unique_ptr<octomap::OcTree> buildOctoMap(const VoxelOccupancy& voxels, const OctoMapConfig& config,
                                              OctoMapStats* stats = nullptr);

/// Builds the OctoMap from surfel positions (world frame W) and keyframes.
std::unique_ptr<octomap::OcTree> buildOctoMap(const std::vector<Eigen::Vector3f>& surfels_W,
                                              const std::vector<KeyframeDepth>& keyframes,
                                              const SE3& T_out_W, const OctoMapConfig& config,
                                              OctoMapStats* stats = nullptr);

/// Writes a .bt file atomically; throws std::runtime_error naming the path.
void writeOctoMapBinary(const octomap::OcTree& tree, const std::string& path);
/// Reads a .bt file; throws std::runtime_error naming the path if unreadable.
std::unique_ptr<octomap::OcTree> readOctoMapBinary(const std::string& path);

/// How two OctoMaps of one resolution agree, voxel by voxel at the finest
/// level (pruned leaves expanded): each voxel is unknown (not in the tree),
/// free or occupied in each.
struct OctoMapComparison {
  size_t known_a = 0, known_b = 0;        // voxels free or occupied in a, in b
  size_t occupied_a = 0, occupied_b = 0;
  size_t occupied_both = 0;
  size_t free_both = 0;
  size_t occupied_a_free_b = 0, free_a_occupied_b = 0;
  size_t known_a_unknown_b = 0, unknown_a_known_b = 0;
  /// Occupied voxels of one with no occupied voxel of the other within one
  /// voxel (the 27-neighbourhood): more than a surface that moved across a
  /// voxel boundary.
  size_t occupied_a_far_from_b = 0, occupied_b_far_from_a = 0;

  /// Every voxel has the same state in both.
  bool identical() const {
    return occupied_a_free_b == 0 && free_a_occupied_b == 0 && known_a_unknown_b == 0 && unknown_a_known_b == 0;
  }
};
/// Throws std::invalid_argument when the resolutions differ.
OctoMapComparison compareOctoMaps(const octomap::OcTree& a, const octomap::OcTree& b);

struct OccupancyGridConfig {
  double floor_z_m = 0.0;              // floor height in the output frame
  double min_obstacle_height_m = 0.05; // band start above the floor
  double max_obstacle_height_m = 1.7;  // band end: the robot's height (with the camera shelf)
  double occupied_threshold = 0.5;     // OctoMap occupancy probability

  void validate() const;
};

struct OccupancyGrid2D {
  double resolution_m = 0.05;
  double origin_x_m = 0.0;  // world position of cell (0, 0)'s corner
  double origin_y_m = 0.0;
  int width = 0;
  int height = 0;
  std::vector<int8_t> data;  // row-major, -1 unknown, 0 free, 100 occupied

  int8_t at(int x, int y) const { return data[static_cast<size_t>(y) * width + x]; }
  /// Cell of a world point, false if outside.
  bool cellOf(double x_m, double y_m, int* cx, int* cy) const;
  size_t count(int8_t value) const;
};

OccupancyGrid2D projectToGrid(const octomap::OcTree& tree, const OccupancyGridConfig& config);
/// The same grid straight from the classified voxels (no tree to build): the
/// SLAM nodelet's periodic /map update.
OccupancyGrid2D projectToGrid(const VoxelOccupancy& voxels, const OccupancyGridConfig& config);

/// The floor plane of a map, for levelling it before the 2D grid is projected:
/// z = a x + b y + c fitted (three passes, gates 0.2 then 0.03 m) to the
/// surfels whose normal is within 15 deg of +z and whose height is within
/// 0.2 m of floor_z_m, all in the output (map) frame.
struct MapFloorFit {
  bool ok = false;          // enough floor (>= 500 surfels) and a tilt below 5 deg
  size_t points = 0;        // surfels used in the final fit
  double tilt_deg = 0.0;    // angle between the plane normal and +z
  double height_m = 0.0;    // plane height at the floor points' centroid
  SE3 T_level_map;          // maps the fitted floor onto z = floor_z_m
};
/// positions_W / normals_W: the surfels in the SLAM world frame W (same
/// length); T_map_W: W in the output frame.
MapFloorFit fitMapFloor(const std::vector<Eigen::Vector3f>& positions_W,
                        const std::vector<Eigen::Vector3f>& normals_W, const SE3& T_map_W,
                        double floor_z_m);

/// Writes `<basename>.pgm` and `<basename>.yaml` (map_server format: image
/// path, resolution, origin [x, y, yaw], negate 0, occupied_thresh 0.65,
/// free_thresh 0.196; pixels 0 occupied, 254 free, 205 unknown; top row = max y).
void writeMapServerFiles(const OccupancyGrid2D& grid, const std::string& basename);

}  // namespace groundfusion
