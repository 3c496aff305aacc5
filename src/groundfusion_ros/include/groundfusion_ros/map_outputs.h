// Map outputs of the SLAM nodelet, from a snapshot of the map: the surfel cloud
// (sensor_msgs/PointCloud2 and PLY), the OctoMap as rviz markers, the 2D
// occupancy grid (nav_msgs/OccupancyGrid), and the save-to-directory of all
// files. Everything is expressed in the ROS map frame (z up, metres).
//
// A MapSnapshot is copied from the live system under the nodelet's lock (a few
// milliseconds); everything here then runs on the copy, off the tracking
// thread. Pure functions on their arguments; thread-safe.
#pragma once

#include <nav_msgs/OccupancyGrid.h>
#include <ros/time.h>
#include <sensor_msgs/PointCloud2.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/io/trajectory_io.h"
#include "groundfusion_core/navmap/octomap_export.h"

namespace groundfusion_ros {

/// Stable surfels, keyframes and trajectory of the map at one instant.
struct MapSnapshot {
  groundfusion::SE3 T_map_W;                   // SLAM world frame W in the ROS map frame
  std::vector<Eigen::Vector3f> positions_W;    // stable surfels (confidence >= stable)
  std::vector<Eigen::Vector3f> normals_W;      // unit normals, W
  std::vector<std::array<uint8_t, 3>> colours;  // RGB
  std::vector<groundfusion::KeyframeDepth> keyframes;  // poses in W
  std::vector<groundfusion::StampedPose> trajectory_map;  // camera poses T_map_C
  size_t surfels_total = 0;                    // all surfels, stable or not
};

/// Fields x y z rgb (float32, PCL's packed colour) normal_x normal_y normal_z,
/// little-endian, dense, in the map frame. voxel_m <= 0: one point per stable
/// surfel; > 0: one point per occupied voxel of that size (map frame), the mean
/// of its surfels' positions and colours and their normalised mean normal, in
/// the order the voxels were first met (the demo's office map: 716,548
/// surfels, 20 MB a message; 2 cm voxels: 166,634 points).
sensor_msgs::PointCloud2 toPointCloud2(const MapSnapshot& snapshot, const std::string& frame_id,
                                       const ros::Time& stamp, double voxel_m = 0.0);

/// Binary little-endian PLY (x y z nx ny nz float, red green blue uchar) of the
/// stable surfels in the map frame.
std::string formatPly(const MapSnapshot& snapshot);

/// The OctoMap of the snapshot in the map frame (buildOctoMap).
std::unique_ptr<octomap::OcTree> buildMapOctoMap(const MapSnapshot& snapshot,
                                                 const groundfusion::OctoMapConfig& config,
                                                 groundfusion::OctoMapStats* stats = nullptr);

/// Occupied leaves as CUBE_LIST markers (one marker per leaf size, namespace
/// "occupied", id = tree depth), coloured by height from blue (z_low_m) to red
/// (z_high_m). An empty tree gives a DELETEALL marker.
visualization_msgs::MarkerArray octomapMarkers(const octomap::OcTree& tree, const std::string& frame_id,
                                               const ros::Time& stamp, double z_low_m, double z_high_m);

/// nav_msgs/OccupancyGrid of a projected grid; the origin is at z = floor_z_m.
nav_msgs::OccupancyGrid toOccupancyGridMsg(const groundfusion::OccupancyGrid2D& grid,
                                           const std::string& frame_id, const ros::Time& stamp,
                                           double floor_z_m);

/// The floor plane of the map: a least-squares plane through the stable
/// surfels whose normal is within 15 deg of +z and that lie within 0.2 m of
/// `floor_z_m` (map frame), refined twice on the points within 3 cm of it.
/// (groundfusion::fitMapFloor of the snapshot's surfels.)
using FloorFit = groundfusion::MapFloorFit;
FloorFit fitFloor(const MapSnapshot& snapshot, double floor_z_m);

/// The snapshot with its map frame levelled on the floor (T_level_map * T_map_W)
/// when the fit is ok, else unchanged. Used for the 2D grid: a map tilted by a
/// camera mount error (a degree is 7 cm at 4 m) would otherwise lift the far
/// floor into the obstacle band. The horizontal shift this causes is below a
/// centimetre for tilts under 1 deg.
MapSnapshot levelled(const MapSnapshot& snapshot, const FloorFit& fit);

struct SaveResult {
  bool success = false;
  std::string message;             // what was written, or what went wrong
  std::vector<std::string> files;  // absolute paths written
};

/// Writes map.ply, map.bt, map.pgm, map.yaml and trajectory.txt into
/// `directory` (created if missing). map.ply, map.bt and trajectory.txt are in
/// the map frame; map.pgm / map.yaml are projected from the floor-levelled
/// OctoMap (fitFloor; the map frame itself when there is too little floor). The files go to a temporary folder inside
/// `directory` first and are renamed into place only when all were written, so
/// a failure (unwritable directory, disk full) leaves no partial file; the
/// message then names the path and the system error. Never throws.
SaveResult saveMapFiles(const std::string& directory, const MapSnapshot& snapshot,
                        const groundfusion::OctoMapConfig& octomap_config,
                        const groundfusion::OccupancyGridConfig& grid_config);

}  // namespace groundfusion_ros
