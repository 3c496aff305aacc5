// Map messages of the SLAM nodelet, from a snapshot of the map
// (groundfusion_core/mapper): the surfel cloud (sensor_msgs/PointCloud2), the
// OctoMap as rviz markers, and the 2D occupancy grid (nav_msgs/OccupancyGrid),
// in the ROS map frame (z up, metres). The files (PLY, .bt, PGM/YAML) are the
// core's exporters (mapper/map_export.h). Pure functions; thread-safe.
#pragma once

#include <geometry_msgs/PoseStamped.h>
#include <groundfusion_msgs/Octomap.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Path.h>
#include <ros/time.h>
#include <sensor_msgs/PointCloud2.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "groundfusion_core/mapper/map_snapshot.h"
#include "groundfusion_core/navmap/octomap_export.h"

namespace groundfusion_ros {

using groundfusion::MapSnapshot;

/// Fields x y z rgb (float32, PCL's packed colour) normal_x normal_y normal_z,
/// little-endian, dense, in the map frame. voxel_m <= 0: one point per stable
/// surfel; > 0: one point per occupied voxel of that size (map frame), the mean
/// of its surfels' positions and colours and their normalised mean normal, in
/// the order the voxels were first met (a few-centimetre voxel keeps a large
/// map's message to a few megabytes).
sensor_msgs::PointCloud2 toPointCloud2(const MapSnapshot& snapshot, const std::string& frame_id,
                                       const ros::Time& stamp, double voxel_m = 0.0);

/// Appends `pose` to `path`, keeping at most max_poses (beyond, every other
/// pose is dropped: the whole path at half the density). True when the path
/// is due for publishing: its first pose, or period_s (<= 0: always) after
/// the stamp of the last publication, which is then path->header.stamp.
bool appendToPath(nav_msgs::Path* path, const geometry_msgs::PoseStamped& pose, size_t max_poses,
                  double period_s);

/// The path rebuilt from a trajectory (map frame; after a loop-closure
/// correction moved it): every k-th pose, k the smallest that keeps at most
/// max_poses, always with the newest. Its header keeps frame_id; the stamp
/// becomes the newest pose's.
void setPathFromTrajectory(nav_msgs::Path* path, const std::vector<groundfusion::StampedPose>& trajectory_map,
                           size_t max_poses);

/// Occupied leaves as CUBE_LIST markers (one marker per leaf size, namespace
/// "occupied", id = tree depth), coloured by height from blue (z_low_m) to red
/// (z_high_m). An empty tree gives a DELETEALL marker.
visualization_msgs::MarkerArray octomapMarkers(const octomap::OcTree& tree, const std::string& frame_id,
                                               const ros::Time& stamp, double z_low_m, double z_high_m);

/// The tree's binary serialisation (OcTree::writeBinaryConst) in the
/// octomap_msgs/Octomap layout.
groundfusion_msgs::Octomap octomapBinaryMsg(const octomap::OcTree& tree, const std::string& frame_id,
                                            const ros::Time& stamp);

/// nav_msgs/OccupancyGrid of a projected grid; the origin is at z = floor_z_m.
nav_msgs::OccupancyGrid toOccupancyGridMsg(const groundfusion::OccupancyGrid2D& grid,
                                           const std::string& frame_id, const ros::Time& stamp,
                                           double floor_z_m);

}  // namespace groundfusion_ros
