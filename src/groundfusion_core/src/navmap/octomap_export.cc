#include "groundfusion_core/navmap/octomap_export.h"

#include <octomap/octomap.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "groundfusion_core/io/atomic_file.h"

namespace groundfusion {
namespace {

// Counts per OctoMap key (three 16-bit indices packed in 48 bits) in an
// open-addressing table with linear probing: the build's inner loop touches a
// voxel key per ray step, and std::unordered_map's node per entry made that
// pointer chasing the cost of the build. Iteration order is deterministic.
class KeyCounter {
 public:
  static std::uint64_t pack(const octomap::OcTreeKey& k) {
    return static_cast<std::uint64_t>(k[0]) | static_cast<std::uint64_t>(k[1]) << 16 |
           static_cast<std::uint64_t>(k[2]) << 32;
  }
  static octomap::OcTreeKey unpack(std::uint64_t p) {
    return octomap::OcTreeKey(p & 0xffff, (p >> 16) & 0xffff, (p >> 32) & 0xffff);
  }
  explicit KeyCounter(size_t capacity = 1 << 16) { allocate(capacity); }
  /// Adds `n` to the key's count; true if the key was not there.
  bool add(std::uint64_t key, int n = 1) {
    if (2 * (size_ + 1) > keys_.size()) allocate(2 * keys_.size());
    size_t i = slot(key);
    while (keys_[i] != kEmpty && keys_[i] != key) i = (i + 1) & mask_;
    const bool fresh = keys_[i] == kEmpty;
    if (fresh) {
      keys_[i] = key;
      ++size_;
    }
    counts_[i] += n;
    return fresh;
  }
  /// The key's count, 0 if absent.
  int count(std::uint64_t key) const {
    for (size_t i = slot(key);; i = (i + 1) & mask_) {
      if (keys_[i] == key) return counts_[i];
      if (keys_[i] == kEmpty) return 0;
    }
  }
  /// Empties the table, keeping its capacity.
  void clear() {
    if (size_ == 0) return;
    std::fill(keys_.begin(), keys_.end(), kEmpty);
    std::fill(counts_.begin(), counts_.end(), 0);
    size_ = 0;
  }
  size_t size() const { return size_; }
  template <typename F>
  void forEach(F&& f) const {
    for (size_t i = 0; i < keys_.size(); ++i) {
      if (keys_[i] != kEmpty) f(keys_[i], counts_[i]);
    }
  }

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t(0);
  size_t slot(std::uint64_t key) const { return (key * 0x9E3779B97F4A7C15ULL) >> shift_; }
  void allocate(size_t capacity) {  // capacity: a power of two
    std::vector<std::uint64_t> old_keys = std::move(keys_);
    std::vector<int> old_counts = std::move(counts_);
    keys_.assign(capacity, kEmpty);
    counts_.assign(capacity, 0);
    mask_ = capacity - 1;
    shift_ = 64;
    for (size_t c = capacity; c > 1; c >>= 1) --shift_;
    size_ = 0;
    for (size_t i = 0; i < old_keys.size(); ++i) {
      if (old_keys[i] != kEmpty) add(old_keys[i], old_counts[i]);
    }
  }
  std::vector<std::uint64_t> keys_;
  std::vector<int> counts_;
  size_t size_ = 0, mask_ = 0;
  int shift_ = 64;
};

}  // namespace

void OctoMapConfig::validate() const {
  auto fail = [](const std::string& w) { throw std::invalid_argument("OctoMapConfig: " + w); };
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m)) fail("resolution_m must be > 0");
  if (min_surfels_per_voxel < 1) fail("min_surfels_per_voxel must be >= 1");
  if (!(max_range_m > 0.0)) fail("max_range_m must be > 0");
  if (max_range_m > 256.0 * resolution_m) {
    fail("max_range_m (" + std::to_string(max_range_m) + ") must be at most 256 voxels (resolution_m " +
         std::to_string(resolution_m) + ")");
  }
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

VoxelOccupancy classifyVoxels(const std::vector<Eigen::Vector3f>& surfels_W,
                              const std::vector<KeyframeDepth>& keyframes, const SE3& T_out_W,
                              const OctoMapConfig& config, OctoMapStats* stats) {
  config.validate();
  // An empty tree for the key <-> coordinate conversions.
  const auto tree = std::make_unique<octomap::OcTree>(config.resolution_m);
  OctoMapStats st;

  // Occupied voxels first, as a key set, so free carving can skip them.
  KeyCounter surfel_count(1 << 20);
  const Eigen::Matrix3f R = T_out_W.rotation().cast<float>();
  const Eigen::Vector3f t = T_out_W.translation().cast<float>();
  for (const Eigen::Vector3f& p_W : surfels_W) {
    if (!p_W.allFinite()) continue;
    const Eigen::Vector3f p = R * p_W + t;
    octomap::OcTreeKey key;
    if (!tree->coordToKeyChecked(octomap::point3d(p.x(), p.y(), p.z()), key)) continue;
    surfel_count.add(KeyCounter::pack(key));
    ++st.surfels_used;
  }

  // Free space by ray casting from each keyframe, counted per voxel: a voxel
  // crossed by the rays of k keyframes gets k misses (OctoMap's
  // insertPointCloud semantics: one update per voxel and scan), applied once
  // at the end as k * logodds(prob_miss), clamped, which equals k successive
  // clamped updates. Rays whose end points fall into the same voxel are cast
  // once, to that voxel's centre (insertPointCloud's `discretize`): nearby
  // pixels cross the same voxels, and on the office_loop drive this cuts the
  // rays ~5x and the build ~15x (bench/results/octomap_build.md).
  KeyCounter free_count(1 << 20);
  // The voxels one keyframe's rays cross, once each: a bitmap of the cube of
  // voxels the rays can reach around the camera (cache-friendly, as steps along
  // a ray are neighbours), and the list of the voxels set, to count and reset.
  const int reach = static_cast<int>(std::ceil(config.max_range_m / config.resolution_m)) + 2;
  const int side = 2 * reach + 1;
  std::vector<std::uint64_t> seen((static_cast<size_t>(side) * side * side + 63) / 64, 0);
  std::vector<std::uint64_t> crossed;
  octomap::KeySet surface_ends, cut_ends;
  octomap::KeyRay ray;
  for (size_t k = 0; k < keyframes.size(); ++k) {
    const KeyframeDepth& kf = keyframes[k];
    if (kf.depth_m.empty() || kf.depth_m.type() != CV_32FC1) continue;
    const SE3 T_out_C = T_out_W * kf.T_W_C;
    const Eigen::Vector3d o = T_out_C.translation();
    const octomap::point3d origin(o.x(), o.y(), o.z());
    surface_ends.clear();
    cut_ends.clear();
    crossed.clear();
    const octomap::OcTreeKey ok = tree->coordToKey(origin);
    auto bit = [&](const octomap::OcTreeKey& key) {
      return (static_cast<size_t>(key[2] - ok[2] + reach) * side + (key[1] - ok[1] + reach)) * side +
             (key[0] - ok[0] + reach);
    };
    for (int v = 0; v < kf.depth_m.rows; v += config.ray_step_px) {
      const float* row = kf.depth_m.ptr<float>(v);
      for (int u = 0; u < kf.depth_m.cols; u += config.ray_step_px) {
        double z = row[u];
        if (!(z > 0.0) || !std::isfinite(z)) continue;
        Eigen::Vector3d dir = kf.camera.backProject(u, v, 1.0);
        const double range = z * dir.norm();
        bool cut = false;
        if (range > config.max_range_m) {
          z *= config.max_range_m / range;
          cut = true;
        }
        const Eigen::Vector3d e = T_out_C * kf.camera.backProject(u, v, z);
        octomap::OcTreeKey end_key;
        if (!tree->coordToKeyChecked(octomap::point3d(e.x(), e.y(), e.z()), end_key)) continue;
        if (!(cut ? cut_ends : surface_ends).insert(end_key).second) continue;  // voxel already cast
        if (!tree->computeRayKeys(origin, tree->keyToCoord(end_key), ray)) continue;
        ++st.rays_cast;
        size_t n = ray.size();
        // computeRayKeys excludes the end voxel; also spare the voxel before the
        // surface (depth noise) unless the ray was cut at max range.
        if (!cut && n > 0) --n;
        size_t i = 0;
        for (auto it = ray.begin(); it != ray.end() && i < n; ++it, ++i) {
          const size_t b = bit(*it);
          std::uint64_t& word = seen[b >> 6];
          const std::uint64_t mask = std::uint64_t(1) << (b & 63);
          if (word & mask) continue;
          word |= mask;
          crossed.push_back(KeyCounter::pack(*it));
        }
      }
    }
    for (const std::uint64_t key : crossed) {
      free_count.add(key);  // one miss per keyframe
      const size_t b = bit(KeyCounter::unpack(key));
      seen[b >> 6] &= ~(std::uint64_t(1) << (b & 63));
    }
  }
  VoxelOccupancy out;
  out.resolution_m = config.resolution_m;
  out.voxels.reserve(free_count.size() + surfel_count.size());
  auto add = [&](std::uint64_t packed, float log_odds) {
    const octomap::OcTreeKey key = KeyCounter::unpack(packed);
    out.voxels.push_back({key, log_odds, tree->keyToCoord(key[0]), tree->keyToCoord(key[1]),
                          tree->keyToCoord(key[2])});
  };
  const float miss_logodds = octomap::logodds(config.prob_miss);
  const float free_logodds_min = octomap::logodds(config.clamping_min);
  free_count.forEach([&](std::uint64_t key, int keyframes_seen) {
    if (surfel_count.count(key) > 0) return;  // occupied wins: no free update where a surfel lies
    add(key, std::max(free_logodds_min, keyframes_seen * miss_logodds));
    ++st.free_leaves;
  });
  const float occupied_logodds = octomap::logodds(config.clamping_max);
  surfel_count.forEach([&](std::uint64_t key, int count) {
    if (count < config.min_surfels_per_voxel) return;
    add(key, occupied_logodds);
    ++st.occupied_leaves;
  });
  if (stats) *stats = st;
  return out;
}

std::unique_ptr<octomap::OcTree> buildOctoMap(const VoxelOccupancy& voxels, const OctoMapConfig& config,
                                              OctoMapStats* stats) {
  config.validate();
  auto tree = std::make_unique<octomap::OcTree>(config.resolution_m);
  tree->setProbMiss(config.prob_miss);
  tree->setClampingThresMin(config.clamping_min);
  tree->setClampingThresMax(config.clamping_max);
  for (const VoxelOccupancy::Voxel& v : voxels.voxels) tree->setNodeValue(v.key, v.log_odds, true);
  tree->updateInnerOccupancy();
  if (stats) {
    stats->occupied_leaves = stats->free_leaves = 0;
    for (auto it = tree->begin_leafs(); it != tree->end_leafs(); ++it) {
      if (tree->isNodeOccupied(*it)) {
        ++stats->occupied_leaves;
      } else {
        ++stats->free_leaves;
      }
    }
  }
  return tree;
}

std::unique_ptr<octomap::OcTree> buildOctoMap(const std::vector<Eigen::Vector3f>& surfels_W,
                                              const std::vector<KeyframeDepth>& keyframes,
                                              const SE3& T_out_W, const OctoMapConfig& config,
                                              OctoMapStats* stats) {
  OctoMapStats st;
  const VoxelOccupancy voxels = classifyVoxels(surfels_W, keyframes, T_out_W, config, &st);
  auto tree = buildOctoMap(voxels, config, &st);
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

namespace {

// Calls f(key, occupied) for every finest-level voxel of the tree's leaves.
template <typename F>
void forEachVoxel(const octomap::OcTree& tree, F f) {
  const unsigned max_depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const bool occupied = tree.isNodeOccupied(*it);
    const octomap::OcTreeKey k = it.getKey();
    const unsigned span = 1u << (max_depth - it.getDepth());
    // The leaf's key is its centre; its voxels start half a span below.
    const unsigned half = span / 2;
    for (unsigned x = 0; x < span; ++x) {
      for (unsigned y = 0; y < span; ++y) {
        for (unsigned z = 0; z < span; ++z) {
          f(octomap::OcTreeKey(k[0] - half + x, k[1] - half + y, k[2] - half + z), occupied);
        }
      }
    }
  }
}

// -1 unknown, 0 free, 1 occupied.
int stateAt(const octomap::OcTree& tree, const octomap::OcTreeKey& key) {
  const octomap::OcTreeNode* n = tree.search(key);
  if (n == nullptr) return -1;
  return tree.isNodeOccupied(n) ? 1 : 0;
}

// An occupied voxel of `tree` within one voxel of `key`.
bool occupiedNear(const octomap::OcTree& tree, const octomap::OcTreeKey& key) {
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        const octomap::OcTreeKey k(key[0] + dx, key[1] + dy, key[2] + dz);
        if (stateAt(tree, k) == 1) return true;
      }
    }
  }
  return false;
}

}  // namespace

OctoMapComparison compareOctoMaps(const octomap::OcTree& a, const octomap::OcTree& b) {
  if (std::abs(a.getResolution() - b.getResolution()) > 1e-9) {
    throw std::invalid_argument("compareOctoMaps: the resolutions differ (" + std::to_string(a.getResolution()) +
                                " and " + std::to_string(b.getResolution()) + " m)");
  }
  OctoMapComparison c;
  forEachVoxel(a, [&](const octomap::OcTreeKey& k, bool occ) {
    ++c.known_a;
    c.occupied_a += occ;
    const int sb = stateAt(b, k);
    if (occ && sb != 1 && !occupiedNear(b, k)) ++c.occupied_a_far_from_b;
    if (sb < 0) {
      ++c.known_a_unknown_b;
    } else if (occ && sb == 1) {
      ++c.occupied_both;
    } else if (!occ && sb == 0) {
      ++c.free_both;
    } else if (occ) {
      ++c.occupied_a_free_b;
    } else {
      ++c.free_a_occupied_b;
    }
  });
  forEachVoxel(b, [&](const octomap::OcTreeKey& k, bool occ) {
    ++c.known_b;
    c.occupied_b += occ;
    const int sa = stateAt(a, k);
    if (sa < 0) ++c.unknown_a_known_b;
    if (occ && sa != 1 && !occupiedNear(a, k)) ++c.occupied_b_far_from_a;
  });
  return c;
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

namespace {

// The grid from cells (centre x y z, edge size, occupancy probability) listed
// by `forEach(f)`, over the box [min, max] in x and y.
template <typename ForEach>
OccupancyGrid2D gridFromCells(double res, double minx, double miny, double maxx, double maxy,
                              const OccupancyGridConfig& config, ForEach&& forEach) {
  OccupancyGrid2D g;
  g.resolution_m = res;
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
  forEach([&](double x, double y, double z, double size, double occupancy) {
    const double half = 0.5 * size;
    if (z + half <= z_lo || z - half >= z_hi) return;
    const bool occupied = occupancy > config.occupied_threshold;
    // A pruned leaf may cover several grid cells.
    const int x0 = static_cast<int>(std::floor((x - half - g.origin_x_m) / res + 1e-6));
    const int y0 = static_cast<int>(std::floor((y - half - g.origin_y_m) / res + 1e-6));
    const int n = std::max(1, static_cast<int>(std::lround(size / res)));
    for (int dy = 0; dy < n; ++dy) {
      for (int dx = 0; dx < n; ++dx) {
        const int cx = x0 + dx, cy = y0 + dy;
        if (cx < 0 || cy < 0 || cx >= g.width || cy >= g.height) continue;
        const size_t i = static_cast<size_t>(cy) * g.width + cx;
        if (occupied) {
          occ[i] = 1;
        } else {
          fre[i] = 1;
        }
      }
    }
  });
  for (size_t i = 0; i < g.data.size(); ++i) g.data[i] = occ[i] ? 100 : (fre[i] ? 0 : -1);
  return g;
}

}  // namespace

OccupancyGrid2D projectToGrid(const octomap::OcTree& tree, const OccupancyGridConfig& config) {
  config.validate();
  if (tree.size() == 0) {
    OccupancyGrid2D g;
    g.resolution_m = tree.getResolution();
    return g;
  }
  double minx, miny, minz, maxx, maxy, maxz;
  tree.getMetricMin(minx, miny, minz);
  tree.getMetricMax(maxx, maxy, maxz);
  return gridFromCells(tree.getResolution(), minx, miny, maxx, maxy, config, [&](auto&& cell) {
    for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
      cell(it.getX(), it.getY(), it.getZ(), it.getSize(), it->getOccupancy());
    }
  });
}

OccupancyGrid2D projectToGrid(const VoxelOccupancy& voxels, const OccupancyGridConfig& config) {
  config.validate();
  if (voxels.voxels.empty()) {
    OccupancyGrid2D g;
    g.resolution_m = voxels.resolution_m;
    return g;
  }
  const double half = 0.5 * voxels.resolution_m;
  double minx = 1e300, miny = 1e300, maxx = -1e300, maxy = -1e300;
  for (const VoxelOccupancy::Voxel& v : voxels.voxels) {
    minx = std::min(minx, v.x - half);
    miny = std::min(miny, v.y - half);
    maxx = std::max(maxx, v.x + half);
    maxy = std::max(maxy, v.y + half);
  }
  return gridFromCells(voxels.resolution_m, minx, miny, maxx, maxy, config, [&](auto&& cell) {
    for (const VoxelOccupancy::Voxel& v : voxels.voxels) {
      cell(v.x, v.y, v.z, voxels.resolution_m, octomap::probability(v.log_odds));
    }
  });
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

MapFloorFit fitMapFloor(const std::vector<Eigen::Vector3f>& positions_W,
                        const std::vector<Eigen::Vector3f>& normals_W, const SE3& T_map_W,
                        double floor_z_m) {
  if (positions_W.size() != normals_W.size()) {
    throw std::invalid_argument("fitMapFloor: " + std::to_string(positions_W.size()) +
                                " positions but " + std::to_string(normals_W.size()) + " normals");
  }
  MapFloorFit fit;
  const Eigen::Matrix3d R = T_map_W.rotation();
  const Eigen::Vector3d t = T_map_W.translation();
  const double kMinCos = std::cos(15.0 * M_PI / 180.0);
  std::vector<Eigen::Vector3d> pts;
  for (size_t i = 0; i < positions_W.size(); ++i) {
    const Eigen::Vector3d n = R * normals_W[i].cast<double>();
    if (n.z() < kMinCos) continue;
    const Eigen::Vector3d p = R * positions_W[i].cast<double>() + t;
    if (std::abs(p.z() - floor_z_m) < 0.2) pts.push_back(p);
  }
  // z = a x + b y + c, refitted on the inliers of the previous plane.
  Eigen::Vector3d abc(0.0, 0.0, floor_z_m);
  double gate = 0.2;
  std::vector<Eigen::Vector3d> used;
  for (int iter = 0; iter < 3; ++iter) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    used.clear();
    for (const Eigen::Vector3d& p : pts) {
      if (std::abs(p.z() - (abc[0] * p.x() + abc[1] * p.y() + abc[2])) > gate) continue;
      const Eigen::Vector3d r(p.x(), p.y(), 1.0);
      A += r * r.transpose();
      b += r * p.z();
      used.push_back(p);
    }
    if (used.size() < 500) return fit;
    abc = A.ldlt().solve(b);
    gate = 0.03;
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : used) centroid += p;
  centroid /= static_cast<double>(used.size());
  const Eigen::Vector3d n = Eigen::Vector3d(-abc[0], -abc[1], 1.0).normalized();
  fit.points = used.size();
  fit.tilt_deg = std::acos(std::clamp(n.z(), -1.0, 1.0)) * 180.0 / M_PI;
  fit.height_m = abc[0] * centroid.x() + abc[1] * centroid.y() + abc[2];
  const Eigen::Matrix3d Rl = Eigen::Quaterniond::FromTwoVectors(n, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  // Rotate about the floor centroid, then put the floor at floor_z_m.
  const Eigen::Vector3d c_on_plane(centroid.x(), centroid.y(), fit.height_m);
  Eigen::Vector3d tl = c_on_plane - Rl * c_on_plane;
  tl.z() += floor_z_m - fit.height_m;
  fit.T_level_map = SE3(Rl, tl);
  fit.ok = fit.tilt_deg < 5.0;
  return fit;
}

}  // namespace groundfusion
