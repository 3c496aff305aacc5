#include "groundfusion_ros/map_outputs.h"

#include "groundfusion_ros_common/conversions.h"

#include <sensor_msgs/PointField.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <map>
#include <Eigen/Geometry>
#include <unordered_map>
#include <vector>


namespace groundfusion_ros {

namespace gf = groundfusion;

namespace {

void addField(sensor_msgs::PointCloud2* cloud, const std::string& name, uint32_t offset) {
  sensor_msgs::PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = sensor_msgs::PointField::FLOAT32;
  f.count = 1;
  cloud->fields.push_back(f);
}

// Height colour map: blue (low) -> cyan -> green -> yellow -> red (high).
std_msgs::ColorRGBA heightColour(double z, double z_low, double z_high) {
  double t = z_high > z_low ? (z - z_low) / (z_high - z_low) : 0.5;
  t = std::clamp(t, 0.0, 1.0);
  std_msgs::ColorRGBA c;
  c.a = 1.0f;
  c.r = static_cast<float>(std::clamp(1.5 - std::abs(4.0 * t - 3.0), 0.0, 1.0));
  c.g = static_cast<float>(std::clamp(1.5 - std::abs(4.0 * t - 2.0), 0.0, 1.0));
  c.b = static_cast<float>(std::clamp(1.5 - std::abs(4.0 * t - 1.0), 0.0, 1.0));
  return c;
}

}  // namespace

namespace {

// One point of the cloud, in the map frame.
struct CloudPoint {
  Eigen::Vector3f p, n;
  std::array<uint8_t, 3> rgb;
};

// The voxels' points (voxel_m > 0), in the map frame.
std::vector<CloudPoint> voxelPoints(const MapSnapshot& s, double voxel_m) {
  const Eigen::Matrix3f R = s.T_map_W.rotation().cast<float>();
  const Eigen::Vector3f t = s.T_map_W.translation().cast<float>();
  std::vector<CloudPoint> out;
  // Sums per voxel, in the order the voxels are first met.
  struct Sum {
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero(), rgb = Eigen::Vector3d::Zero();
    Eigen::Vector3f first_n;
    int count = 0;
  };
  std::unordered_map<uint64_t, size_t> index;
  std::vector<Sum> sums;
  index.reserve(s.surfels.positions_W.size() / 4 + 1);
  const double inv = 1.0 / voxel_m;
  // 21 bits a coordinate (wrapping): +-10 km at 1 cm.
  auto cell = [inv](float v) {
    return static_cast<uint64_t>(static_cast<int64_t>(std::floor(v * inv))) & 0x1FFFFFu;
  };
  for (size_t i = 0; i < s.surfels.positions_W.size(); ++i) {
    const Eigen::Vector3f p = R * s.surfels.positions_W[i] + t;
    const Eigen::Vector3f n = R * s.surfels.normals_W[i];
    const uint64_t key = (cell(p.x()) << 42) | (cell(p.y()) << 21) | cell(p.z());
    auto [it, added] = index.emplace(key, sums.size());
    if (added) {
      sums.emplace_back();
      sums.back().first_n = n;
    }
    Sum& sum = sums[it->second];
    sum.p += p.cast<double>();
    sum.n += n.cast<double>();
    sum.rgb += Eigen::Vector3d(s.surfels.colours[i][0], s.surfels.colours[i][1], s.surfels.colours[i][2]);
    ++sum.count;
  }
  out.reserve(sums.size());
  for (const Sum& sum : sums) {
    const double k = 1.0 / sum.count;
    const Eigen::Vector3d n = sum.n.norm() > 1e-6 ? sum.n.normalized() : sum.first_n.cast<double>();
    const Eigen::Vector3d c = sum.rgb * k;
    out.push_back({(sum.p * k).cast<float>(), n.cast<float>(),
                   {static_cast<uint8_t>(std::lround(c.x())), static_cast<uint8_t>(std::lround(c.y())),
                    static_cast<uint8_t>(std::lround(c.z()))}});
  }
  return out;
}

}  // namespace

bool appendToPath(nav_msgs::Path* path, const geometry_msgs::PoseStamped& pose, size_t max_poses,
                  double period_s) {
  path->poses.push_back(pose);
  if (path->poses.size() > max_poses) {
    // Every other pose, keeping the newest.
    std::vector<geometry_msgs::PoseStamped> kept;
    kept.reserve(path->poses.size() / 2 + 1);
    const size_t n = path->poses.size();
    for (size_t i = (n - 1) % 2; i < n; i += 2) kept.push_back(path->poses[i]);
    path->poses.swap(kept);
  }
  const bool due = path->poses.size() == 1 || period_s <= 0.0 ||
                   (pose.header.stamp - path->header.stamp).toSec() >= period_s ||
                   pose.header.stamp < path->header.stamp;
  if (due) path->header.stamp = pose.header.stamp;
  return due;
}

void setPathFromTrajectory(nav_msgs::Path* path, const std::vector<groundfusion::StampedPose>& trajectory_map,
                           size_t max_poses) {
  path->poses.clear();
  const size_t n = trajectory_map.size();
  if (n == 0 || max_poses == 0) return;
  const size_t step = (n + max_poses - 1) / max_poses;
  for (size_t i = (n - 1) % step; i < n; i += step) {
    geometry_msgs::PoseStamped p;
    p.header.frame_id = path->header.frame_id;
    p.header.stamp.fromSec(trajectory_map[i].t);
    p.pose = toPose(trajectory_map[i].T);
    path->poses.push_back(p);
  }
  path->header.stamp = path->poses.back().header.stamp;
}

sensor_msgs::PointCloud2 toPointCloud2(const MapSnapshot& s, const std::string& frame_id,
                                       const ros::Time& stamp, double voxel_m) {
  const bool voxels = voxel_m > 0.0;
  const std::vector<CloudPoint> points = voxels ? voxelPoints(s, voxel_m) : std::vector<CloudPoint>();
  sensor_msgs::PointCloud2 cloud;
  cloud.header.frame_id = frame_id;
  cloud.header.stamp = stamp;
  addField(&cloud, "x", 0);
  addField(&cloud, "y", 4);
  addField(&cloud, "z", 8);
  addField(&cloud, "rgb", 12);
  addField(&cloud, "normal_x", 16);
  addField(&cloud, "normal_y", 20);
  addField(&cloud, "normal_z", 24);
  cloud.point_step = 28;
  cloud.height = 1;
  cloud.width = static_cast<uint32_t>(voxels ? points.size() : s.surfels.positions_W.size());
  cloud.row_step = cloud.point_step * cloud.width;
  cloud.is_bigendian = false;
  cloud.is_dense = true;
  cloud.data.resize(static_cast<size_t>(cloud.row_step));
  auto put = [&](size_t i, const Eigen::Vector3f& p, const Eigen::Vector3f& n, const std::array<uint8_t, 3>& c) {
    const uint32_t rgb = (static_cast<uint32_t>(c[0]) << 16) | (static_cast<uint32_t>(c[1]) << 8) | c[2];
    float v[7] = {p.x(), p.y(), p.z(), 0.0f, n.x(), n.y(), n.z()};
    std::memcpy(&v[3], &rgb, sizeof(float));
    std::memcpy(&cloud.data[i * cloud.point_step], v, sizeof(v));
  };
  if (voxels) {
    for (size_t i = 0; i < points.size(); ++i) put(i, points[i].p, points[i].n, points[i].rgb);
  } else {  // every surfel, straight into the message
    const Eigen::Matrix3f R = s.T_map_W.rotation().cast<float>();
    const Eigen::Vector3f t = s.T_map_W.translation().cast<float>();
    for (size_t i = 0; i < s.surfels.positions_W.size(); ++i) {
      put(i, R * s.surfels.positions_W[i] + t, R * s.surfels.normals_W[i], s.surfels.colours[i]);
    }
  }
  return cloud;
}

groundfusion_msgs::Octomap octomapBinaryMsg(const octomap::OcTree& tree, const std::string& frame_id,
                                            const ros::Time& stamp) {
  groundfusion_msgs::Octomap msg;
  msg.header.frame_id = frame_id;
  msg.header.stamp = stamp;
  msg.binary = true;
  msg.id = tree.getTreeType();
  msg.resolution = tree.getResolution();
  std::stringstream ss(std::ios_base::in | std::ios_base::out | std::ios_base::binary);
  if (!tree.writeBinaryData(ss)) throw std::runtime_error("octomapBinaryMsg: OcTree::writeBinaryData failed");
  const std::string bytes = ss.str();
  msg.data.resize(bytes.size());
  std::memcpy(msg.data.data(), bytes.data(), bytes.size());
  return msg;
}

visualization_msgs::MarkerArray octomapMarkers(const octomap::OcTree& tree, const std::string& frame_id,
                                               const ros::Time& stamp, double z_low_m, double z_high_m) {
  std::map<unsigned, visualization_msgs::Marker> by_depth;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    visualization_msgs::Marker& m = by_depth[it.getDepth()];
    if (m.points.empty()) {
      m.header.frame_id = frame_id;
      m.header.stamp = stamp;
      m.ns = "occupied";
      m.id = static_cast<int>(it.getDepth());
      m.type = visualization_msgs::Marker::CUBE_LIST;
      m.action = visualization_msgs::Marker::ADD;
      m.pose.orientation.w = 1.0;
      m.scale.x = m.scale.y = m.scale.z = it.getSize();
      m.color.a = 1.0f;
    }
    geometry_msgs::Point p;
    p.x = it.getX();
    p.y = it.getY();
    p.z = it.getZ();
    m.points.push_back(p);
    m.colors.push_back(heightColour(p.z, z_low_m, z_high_m));
  }
  visualization_msgs::MarkerArray array;
  visualization_msgs::Marker clear;
  clear.header.frame_id = frame_id;
  clear.header.stamp = stamp;
  clear.ns = "occupied";
  clear.action = visualization_msgs::Marker::DELETEALL;
  array.markers.push_back(clear);  // leaf sizes that vanished must not linger
  for (auto& [depth, m] : by_depth) array.markers.push_back(std::move(m));
  return array;
}

nav_msgs::OccupancyGrid toOccupancyGridMsg(const gf::OccupancyGrid2D& grid, const std::string& frame_id,
                                           const ros::Time& stamp, double floor_z_m) {
  nav_msgs::OccupancyGrid msg;
  msg.header.frame_id = frame_id;
  msg.header.stamp = stamp;
  msg.info.map_load_time = stamp;
  msg.info.resolution = static_cast<float>(grid.resolution_m);
  msg.info.width = static_cast<uint32_t>(grid.width);
  msg.info.height = static_cast<uint32_t>(grid.height);
  msg.info.origin.position.x = grid.origin_x_m;
  msg.info.origin.position.y = grid.origin_y_m;
  msg.info.origin.position.z = floor_z_m;
  msg.info.origin.orientation.w = 1.0;
  msg.data = grid.data;
  return msg;
}

}  // namespace groundfusion_ros
