// Map outputs from a synthetic snapshot: a wall of surfels seen by two keyframes.
// Cloud layout and values, markers and the grid message (the files: the
// core's map_export_test).
#include "groundfusion_ros/map_outputs.h"

#include "groundfusion_core/mapper/map_export.h"

#include <gtest/gtest.h>

#include <sstream>
#include <tuple>
#include <set>
#include <stdlib.h>

#include <cstring>
#include <filesystem>
#include <fstream>

namespace gf = groundfusion;
namespace fs = std::filesystem;

namespace groundfusion_ros {
namespace {

// Camera optical frame looking along +x of the map (z forward, x right, y down),
// 1 m above the floor; a wall at x = 2 m from y = -1..1, z = 0..1.5; a floor.
MapSnapshot makeSnapshot() {
  MapSnapshot s;
  // W = the map rotated by 90 deg about z and shifted: exercises T_map_W.
  s.T_map_W = gf::SE3::fromXYYaw(0.5, -0.25, 0.3);
  const gf::SE3 T_W_map = s.T_map_W.inverse();
  for (double y = -1.0; y <= 1.0; y += 0.02) {
    for (double z = 0.0; z <= 1.5; z += 0.02) {
      const Eigen::Vector3d p_map(2.0, y, z);
      s.surfels.positions_W.push_back((T_W_map * p_map).cast<float>());
      s.surfels.normals_W.push_back((T_W_map.rotation() * Eigen::Vector3d(-1, 0, 0)).cast<float>());
      s.surfels.colours.push_back({200, 100, 50});
    }
  }
  gf::PinholeCamera cam;
  cam.width = 160;
  cam.height = 120;
  cam.fx = cam.fy = 130.0;
  cam.cx = 79.5;
  cam.cy = 59.5;
  Eigen::Matrix3d R_map_C;
  R_map_C << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical z -> map x, x -> -y, y -> -z
  for (double y0 : {-0.2, 0.2}) {
    gf::KeyframeDepth kf;
    const gf::SE3 T_map_C(R_map_C, Eigen::Vector3d(0.0, y0, 1.0));
    kf.T_W_C = T_W_map * T_map_C;
    kf.camera = cam;
    kf.depth_m = cv::Mat(cam.height, cam.width, CV_32FC1, cv::Scalar(0.0f));
    for (int v = 0; v < cam.height; ++v) {
      for (int u = 0; u < cam.width; ++u) {
        // Depth of the wall plane x = 2 along this pixel's ray (z = 2 in the optical frame).
        const double zc = 2.0;
        const double z_map = 1.0 - (v - cam.cy) / cam.fy * zc;
        const double y_map = y0 - (u - cam.cx) / cam.fx * zc;
        if (z_map >= 0.0 && z_map <= 1.5 && std::abs(y_map) <= 1.0) kf.depth_m.at<float>(v, u) = 2.0f;
      }
    }
    s.keyframes.push_back(kf);
    s.trajectory_map.push_back({10.0 + y0, T_map_C});
  }
  s.surfels_total = s.surfels.positions_W.size();
  return s;
}

TEST(MapOutputsTest, PointCloudLayoutAndMapFrame) {
  const MapSnapshot s = makeSnapshot();
  const sensor_msgs::PointCloud2 c = toPointCloud2(s, "map", ros::Time(12.5));
  ASSERT_EQ(c.width, s.surfels.positions_W.size());
  ASSERT_EQ(c.point_step, 28u);
  ASSERT_EQ(c.data.size(), 28u * c.width);
  ASSERT_EQ(c.fields.size(), 7u);
  EXPECT_EQ(c.fields[3].name, "rgb");
  EXPECT_EQ(c.header.frame_id, "map");
  float v[7];
  std::memcpy(v, &c.data[0], sizeof(v));
  EXPECT_NEAR(v[0], 2.0, 1e-4);  // back in the map frame: x = 2 m
  EXPECT_NEAR(v[1], -1.0, 1e-4);
  EXPECT_NEAR(v[4], -1.0, 1e-4);  // normal_x
  uint32_t rgb;
  std::memcpy(&rgb, &v[3], 4);
  EXPECT_EQ(rgb, (200u << 16) | (100u << 8) | 50u);
}

TEST(MapOutputsTest, PointCloudVoxelsAverageTheirSurfels) {
  // voxel 0: every surfel, byte for byte the cloud without a voxel.
  const MapSnapshot wall = makeSnapshot();
  EXPECT_EQ(toPointCloud2(wall, "map", ros::Time(1.0), 0.0).data,
            toPointCloud2(wall, "map", ros::Time(1.0)).data);
  // A wall at x = 2.013 m of the map, surfels 2 cm apart, placed so that none
  // lies within 1 mm of a 5 cm voxel's face (the expected voxels below do not
  // depend on rounding).
  MapSnapshot s;
  s.T_map_W = gf::SE3::fromXYYaw(0.5, -0.25, 0.3);
  const gf::SE3 T_W_map = s.T_map_W.inverse();
  for (int k = 0; k <= 100; ++k) {
    for (int j = 0; j <= 75; ++j) {
      const Eigen::Vector3d p_map(2.013, -0.987 + 0.02 * k, 0.011 + 0.02 * j);
      s.surfels.positions_W.push_back((T_W_map * p_map).cast<float>());
      s.surfels.normals_W.push_back((T_W_map.rotation() * Eigen::Vector3d(-1, 0, 0)).cast<float>());
      s.surfels.colours.push_back({200, 100, 50});
    }
  }
  const sensor_msgs::PointCloud2 all = toPointCloud2(s, "map", ros::Time(1.0));
  // 5 cm voxels in the map frame: the occupied voxels, counted here from the
  // surfels' map coordinates, each one point inside its voxel.
  const double voxel = 0.05;
  std::set<std::tuple<int, int, int>> cells;
  for (const Eigen::Vector3f& p_W : s.surfels.positions_W) {
    const Eigen::Vector3d p = s.T_map_W * p_W.cast<double>();
    cells.insert({static_cast<int>(std::floor(p.x() / voxel)), static_cast<int>(std::floor(p.y() / voxel)),
                  static_cast<int>(std::floor(p.z() / voxel))});
  }
  const sensor_msgs::PointCloud2 c = toPointCloud2(s, "map", ros::Time(1.0), voxel);
  EXPECT_EQ(c.width, cells.size());
  EXPECT_LT(c.width * 4, all.width);  // 2 cm spacing: ~6 surfels a voxel
  EXPECT_EQ(c.data.size(), 28u * c.width);
  std::set<std::tuple<int, int, int>> seen;
  for (uint32_t i = 0; i < c.width; ++i) {
    float v[7];
    std::memcpy(v, &c.data[i * c.point_step], sizeof(v));
    EXPECT_NEAR(v[0], 2.013, 1e-4) << i;  // the mean of points on the wall is on the wall
    EXPECT_NEAR(v[4], -1.0, 1e-5) << i;  // unit mean normal
    EXPECT_NEAR(std::hypot(v[5], v[6]), 0.0, 1e-5) << i;
    uint32_t rgb;
    std::memcpy(&rgb, &v[3], 4);
    EXPECT_EQ(rgb, (200u << 16) | (100u << 8) | 50u) << i;
    seen.insert({static_cast<int>(std::floor(v[0] / voxel)), static_cast<int>(std::floor(v[1] / voxel)),
                 static_cast<int>(std::floor(v[2] / voxel))});
  }
  EXPECT_EQ(seen, cells);  // every point in its own voxel, every voxel once
}

TEST(MapOutputsTest, OctoMapMarkersAndGrid) {
  const MapSnapshot s = makeSnapshot();
  gf::OctoMapConfig oc;
  oc.ray_step_px = 2;
  gf::OctoMapStats stats;
  const auto tree = gf::buildMapOctoMap(s, oc, &stats);
  ASSERT_GT(stats.occupied_leaves, 100u);
  ASSERT_GT(stats.free_leaves, 100u);
  // The wall is occupied at x = 2, in front of it free.
  const octomap::OcTreeNode* wall = tree->search(2.01, 0.0, 0.7);
  ASSERT_NE(wall, nullptr);
  EXPECT_TRUE(tree->isNodeOccupied(wall));
  const octomap::OcTreeNode* air = tree->search(1.0, 0.0, 1.0);
  ASSERT_NE(air, nullptr);
  EXPECT_FALSE(tree->isNodeOccupied(air));

  const visualization_msgs::MarkerArray m = octomapMarkers(*tree, "map", ros::Time(1.0), 0.0, 1.5);
  ASSERT_GE(m.markers.size(), 2u);
  EXPECT_EQ(m.markers[0].action, visualization_msgs::Marker::DELETEALL);
  size_t cubes = 0;
  for (size_t i = 1; i < m.markers.size(); ++i) {
    EXPECT_EQ(m.markers[i].type, visualization_msgs::Marker::CUBE_LIST);
    EXPECT_EQ(m.markers[i].points.size(), m.markers[i].colors.size());
    cubes += m.markers[i].points.size();
  }
  size_t occupied = 0;
  for (auto it = tree->begin_leafs(); it != tree->end_leafs(); ++it) occupied += tree->isNodeOccupied(*it);
  EXPECT_EQ(cubes, occupied);

  // ~octomap_binary: octomap_msgs' layout, read back as octomap_msgs' users do.
  const groundfusion_msgs::Octomap bin = octomapBinaryMsg(*tree, "map", ros::Time(1.0));
  EXPECT_EQ(bin.header.frame_id, "map");
  EXPECT_TRUE(bin.binary);
  EXPECT_EQ(bin.id, "OcTree");
  EXPECT_DOUBLE_EQ(bin.resolution, tree->getResolution());
  ASSERT_FALSE(bin.data.empty());
  std::stringstream in(std::string(reinterpret_cast<const char*>(bin.data.data()), bin.data.size()),
                       std::ios_base::in | std::ios_base::binary);
  octomap::OcTree back(bin.resolution);
  ASSERT_TRUE(back.readBinaryData(in));
  size_t back_occupied = 0, back_leaves = 0, leaves = 0;
  for (auto it = back.begin_leafs(); it != back.end_leafs(); ++it) {
    ++back_leaves;
    back_occupied += back.isNodeOccupied(*it);
  }
  for (auto it = tree->begin_leafs(); it != tree->end_leafs(); ++it) ++leaves;
  EXPECT_EQ(back_occupied, occupied);
  EXPECT_EQ(back_leaves, leaves);
  const octomap::OcTreeNode* wall_back = back.search(2.01, 0.0, 0.7);
  ASSERT_NE(wall_back, nullptr);
  EXPECT_TRUE(back.isNodeOccupied(wall_back));

  gf::OccupancyGridConfig gc;
  const gf::OccupancyGrid2D grid = gf::projectToGrid(*tree, gc);
  const nav_msgs::OccupancyGrid g = toOccupancyGridMsg(grid, "map", ros::Time(1.0), 0.0);
  ASSERT_EQ(g.data.size(), static_cast<size_t>(g.info.width) * g.info.height);
  auto cell = [&](double x, double y) {
    const int cx = static_cast<int>(std::floor((x - g.info.origin.position.x) / g.info.resolution));
    const int cy = static_cast<int>(std::floor((y - g.info.origin.position.y) / g.info.resolution));
    return g.data[static_cast<size_t>(cy) * g.info.width + cx];
  };
  EXPECT_EQ(cell(2.01, 0.0), 100);
  EXPECT_EQ(cell(1.2, 0.0), 0);
}

// ~path stays bounded (fault: it grew with every frame and was re-sent whole
// each frame): at most max_poses, thinned evenly, published once per period.
TEST(MapOutputsTest, PathIsBoundedAndPublishedAtItsPeriod) {
  nav_msgs::Path path;
  size_t published = 0;
  const int frames = 30 * 600;  // ten minutes at 30 Hz
  for (int i = 0; i < frames; ++i) {
    geometry_msgs::PoseStamped p;
    p.header.stamp = ros::Time(100.0 + i / 30.0);
    p.pose.position.x = 0.01 * i;
    published += appendToPath(&path, p, 1000, 1.0);
    ASSERT_LE(path.poses.size(), 1000u);
  }
  EXPECT_GE(path.poses.size(), 500u);
  EXPECT_NEAR(path.poses.front().pose.position.x, 0.0, 0.05);                     // the whole path,
  EXPECT_DOUBLE_EQ(path.poses.back().pose.position.x, 0.01 * (frames - 1));       // up to the last pose
  EXPECT_NEAR(static_cast<double>(published), 600.0, 2.0);                        // once a second
  // A period of 0 publishes every pose; time going back publishes at once.
  nav_msgs::Path every;
  geometry_msgs::PoseStamped p;
  p.header.stamp = ros::Time(10.0);
  EXPECT_TRUE(appendToPath(&every, p, 10, 0.0));
  EXPECT_TRUE(appendToPath(&every, p, 10, 0.0));
  nav_msgs::Path back;
  EXPECT_TRUE(appendToPath(&back, p, 10, 1.0));
  p.header.stamp = ros::Time(5.0);
  EXPECT_TRUE(appendToPath(&back, p, 10, 1.0));
}

TEST(MapOutputsTest, PathRebuiltFromACorrectedTrajectory) {
  std::vector<groundfusion::StampedPose> traj;
  for (int i = 0; i < 2501; ++i) traj.push_back({100.0 + i / 30.0, groundfusion::SE3::fromTranslation({0.01 * i, 0.0, 0.0})});
  nav_msgs::Path path;
  path.header.frame_id = "map";
  geometry_msgs::PoseStamped stale;
  path.poses.assign(7, stale);
  setPathFromTrajectory(&path, traj, 1000);
  ASSERT_LE(path.poses.size(), 1000u);
  EXPECT_GE(path.poses.size(), 800u);
  EXPECT_DOUBLE_EQ(path.poses.back().pose.position.x, 0.01 * 2500);  // the newest pose is kept
  EXPECT_EQ(path.poses.back().header.frame_id, "map");
  EXPECT_NEAR(path.header.stamp.toSec(), 100.0 + 2500 / 30.0, 1e-6);
  for (size_t i = 1; i < path.poses.size(); ++i) {
    ASSERT_LT(path.poses[i - 1].header.stamp, path.poses[i].header.stamp);
  }
  setPathFromTrajectory(&path, {}, 1000);
  EXPECT_TRUE(path.poses.empty());
}

}  // namespace
}  // namespace groundfusion_ros
