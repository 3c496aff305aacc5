#include "groundfusion_core/navmap/octomap_export.h"

#include <octomap/octomap.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "groundfusion_core/io/atomic_file.h"

namespace groundfusion {

void OctoMapConfig::validate() const {
  auto fail = [](const std::string& w) { throw std::invalid_argument("OctoMapConfig: " + w); };
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m)) fail("resolution_m must be > 0");
  if (min_surfels_per_voxel < 1) fail("min_surfels_per_voxel must be >= 1");
  if (!(max_range_m > 0.0)) fail("max_range_m must be > 0");
  if (ray_step_px < 1) fail("ray_step_px must be >= 1");
  if (!(prob_miss > 0.0 && prob_miss < 0.5)) fail("prob_miss must be in (0, 0.5)");
  if (!(clamping_min > 0.0 && clamping_min < 0.5)) fail("clamping_min must be in (0, 0.5)");
  if (!(clamping_max > 0.5 && clamping_max < 1.0)) fail("clamping_max must be in (0.5, 1)");
}

void OccupancyGridConfig::validate() const {
  auto fail = [](const std::string& w) { throw std::invalid_argument("OccupancyGridConfig: " + w); };
  if (!std::isfinite(floor_z_m)) fail("floor_z_m must be finite");
  if (!(min_obstacle_height_m >= 0.0)) fail("min_obstacle_height_m must be >= 0");
  if (!(max_obstacle_height_m > min_obstacle_height_m)) {
    fail("max_obstacle_height_m (" + std::to_string(max_obstacle_height_m) +
         ") must exceed min_obstacle_height_m (" + std::to_string(min_obstacle_height_m) + ")");
  }
  if (!(occupied_threshold > 0.0 && occupied_threshold < 1.0)) fail("occupied_threshold must be in (0, 1)");
}

std::unique_ptr<octomap::OcTree> buildOctoMap(const std::vector<Eigen::Vector3f>& surfels_W,
                                              const std::vector<KeyframeDepth>& keyframes,
                                              const SE3& T_out_W, const OctoMapConfig& config,
                                              OctoMapStats* stats) {
  config.validate();
  auto tree = std::make_unique<octomap::OcTree>(config.resolution_m);
  tree->setProbMiss(config.prob_miss);
  tree->setClampingThresMin(config.clamping_min);
  tree->setClampingThresMax(config.clamping_max);
  OctoMapStats st;

  // Occupied voxels first, as a key set, so free carving can skip them.
  std::unordered_map<octomap::OcTreeKey, int, octomap::OcTreeKey::KeyHash> surfel_count;
  const Eigen::Matrix3f R = T_out_W.rotation().cast<float>();
  const Eigen::Vector3f t = T_out_W.translation().cast<float>();
  for (const Eigen::Vector3f& p_W : surfels_W) {
    if (!p_W.allFinite()) continue;
    const Eigen::Vector3f p = R * p_W + t;
    octomap::OcTreeKey key;
    if (!tree->coordToKeyChecked(octomap::point3d(p.x(), p.y(), p.z()), key)) continue;
    ++surfel_count[key];
    ++st.surfels_used;
  }

  // Free space by ray casting from each keyframe.
  octomap::KeyRay ray;
  for (const KeyframeDepth& kf : keyframes) {
    if (kf.depth_m.empty() || kf.depth_m.type() != CV_32FC1) continue;
    const SE3 T_out_C = T_out_W * kf.T_W_C;
    const Eigen::Vector3d o = T_out_C.translation();
    const octomap::point3d origin(o.x(), o.y(), o.z());
    for (int v = 0; v < kf.depth_m.rows; v += config.ray_step_px) {
      const float* row = kf.depth_m.ptr<float>(v);
      for (int u = 0; u < kf.depth_m.cols; u += config.ray_step_px) {
        double z = row[u];
        if (!(z > 0.0) || !std::isfinite(z)) continue;
        Eigen::Vector3d dir = kf.camera.backProject(u, v, 1.0);
        double range = z * dir.norm();
        bool cut = false;
        if (range > config.max_range_m) {
          z *= config.max_range_m / range;
          range = config.max_range_m;
          cut = true;
        }
        const Eigen::Vector3d e = T_out_C * kf.camera.backProject(u, v, z);
        const octomap::point3d end(e.x(), e.y(), e.z());
        if (!tree->computeRayKeys(origin, end, ray)) continue;
        ++st.rays_cast;
        size_t n = ray.size();
        // computeRayKeys excludes the end voxel; also spare the voxel before the
        // surface (depth noise) unless the ray was cut at max range.
        if (!cut && n > 0) --n;
        size_t i = 0;
        for (auto it = ray.begin(); it != ray.end() && i < n; ++it, ++i) {
          if (surfel_count.count(*it)) continue;
          tree->updateNode(*it, false, true);
        }
      }
    }
  }
  const float occupied_logodds = octomap::logodds(config.clamping_max);
  for (const auto& [key, count] : surfel_count) {
    if (count < config.min_surfels_per_voxel) continue;
    tree->setNodeValue(key, occupied_logodds, true);
  }
  tree->updateInnerOccupancy();
  for (auto it = tree->begin_leafs(); it != tree->end_leafs(); ++it) {
    if (tree->isNodeOccupied(*it)) {
      ++st.occupied_leaves;
    } else {
      ++st.free_leaves;
    }
  }
  if (stats) *stats = st;
  return tree;
}

void writeOctoMapBinary(const octomap::OcTree& tree, const std::string& path) {
  std::ostringstream os(std::ios::binary);
  // writeBinaryConst keeps the caller's tree unpruned state untouched.
  if (!tree.writeBinaryConst(os)) throw std::runtime_error(path + ": cannot serialise the OctoMap");
  writeFileAtomically(path, os.str());
}

std::unique_ptr<octomap::OcTree> readOctoMapBinary(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the OctoMap file");
  auto tree = std::make_unique<octomap::OcTree>(0.05);
  if (!tree->readBinary(in)) throw std::runtime_error(path + ": not a valid binary OctoMap (.bt)");
  return tree;
}

bool OccupancyGrid2D::cellOf(double x_m, double y_m, int* cx, int* cy) const {
  const int x = static_cast<int>(std::floor((x_m - origin_x_m) / resolution_m));
  const int y = static_cast<int>(std::floor((y_m - origin_y_m) / resolution_m));
  if (x < 0 || y < 0 || x >= width || y >= height) return false;
  *cx = x;
  *cy = y;
  return true;
}

size_t OccupancyGrid2D::count(int8_t value) const {
  return static_cast<size_t>(std::count(data.begin(), data.end(), value));
}

OccupancyGrid2D projectToGrid(const octomap::OcTree& tree, const OccupancyGridConfig& config) {
  config.validate();
  OccupancyGrid2D g;
  g.resolution_m = tree.getResolution();
  if (tree.size() == 0) return g;
  double minx, miny, minz, maxx, maxy, maxz;
  tree.getMetricMin(minx, miny, minz);
  tree.getMetricMax(maxx, maxy, maxz);
  const double res = g.resolution_m;
  g.origin_x_m = std::floor(minx / res) * res;
  g.origin_y_m = std::floor(miny / res) * res;
  g.width = static_cast<int>(std::ceil((maxx - g.origin_x_m) / res - 1e-9));
  g.height = static_cast<int>(std::ceil((maxy - g.origin_y_m) / res - 1e-9));
  g.width = std::max(g.width, 1);
  g.height = std::max(g.height, 1);
  g.data.assign(static_cast<size_t>(g.width) * g.height, -1);
  const double z_lo = config.floor_z_m + config.min_obstacle_height_m;
  const double z_hi = config.floor_z_m + config.max_obstacle_height_m;
  std::vector<uint8_t> occ(g.data.size(), 0), fre(g.data.size(), 0);
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    const double half = 0.5 * it.getSize();
    const double cz = it.getZ();
    if (cz + half <= z_lo || cz - half >= z_hi) continue;
    const bool occupied = it->getOccupancy() > config.occupied_threshold;
    // A pruned leaf may cover several grid cells.
    const int x0 = static_cast<int>(std::floor((it.getX() - half - g.origin_x_m) / res + 1e-6));
    const int y0 = static_cast<int>(std::floor((it.getY() - half - g.origin_y_m) / res + 1e-6));
    const int n = std::max(1, static_cast<int>(std::lround(it.getSize() / res)));
    for (int dy = 0; dy < n; ++dy) {
      for (int dx = 0; dx < n; ++dx) {
        const int x = x0 + dx, y = y0 + dy;
        if (x < 0 || y < 0 || x >= g.width || y >= g.height) continue;
        const size_t i = static_cast<size_t>(y) * g.width + x;
        if (occupied) {
          occ[i] = 1;
        } else {
          fre[i] = 1;
        }
      }
    }
  }
  for (size_t i = 0; i < g.data.size(); ++i) g.data[i] = occ[i] ? 100 : (fre[i] ? 0 : -1);
  return g;
}

void writeMapServerFiles(const OccupancyGrid2D& grid, const std::string& basename) {
  if (grid.width <= 0 || grid.height <= 0) {
    throw std::runtime_error(basename + ": the occupancy grid is empty, nothing to write");
  }
  std::ostringstream pgm(std::ios::binary);
  pgm << "P5\n# groundfusion occupancy grid, " << grid.resolution_m << " m/cell\n"
      << grid.width << " " << grid.height << "\n255\n";
  for (int y = grid.height - 1; y >= 0; --y) {  // image top row = max y
    for (int x = 0; x < grid.width; ++x) {
      const int8_t v = grid.at(x, y);
      const unsigned char px = v < 0 ? 205 : (v >= 65 ? 0 : 254);
      pgm.put(static_cast<char>(px));
    }
  }
  const std::string slash_base = basename.substr(basename.find_last_of('/') + 1);
  std::ostringstream yaml;
  yaml << std::setprecision(10);
  yaml << "image: " << slash_base << ".pgm\n"
       << "resolution: " << grid.resolution_m << "\n"
       << "origin: [" << grid.origin_x_m << ", " << grid.origin_y_m << ", 0.0]\n"
       << "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n";
  writeFileAtomically(basename + ".pgm", pgm.str());
  writeFileAtomically(basename + ".yaml", yaml.str());
}

}  // namespace groundfusion
