#include "groundfusion_core/navmap/octomap_export.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace groundfusion {
namespace {

// A closed room [-2, 2] x [-1.5, 1.5] x [0, 2.5] (z up, output frame = world).
constexpr double kX = 2.0, kY = 1.5, kZ = 2.5;

double rayToRoom(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double best = std::numeric_limits<double>::infinity();
  const double lo[3] = {-kX, -kY, 0.0}, hi[3] = {kX, kY, kZ};
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) continue;
    for (double plane : {lo[a], hi[a]}) {
      const double t = (plane - o[a]) / d[a];
      if (t > 1e-9) best = std::min(best, t);
    }
  }
  return best;
}

// A camera at (0, 0, 1.2) looking along `yaw`, pitched 25 degrees down.
KeyframeDepth renderKeyframe(double yaw) {
  KeyframeDepth kf;
  kf.camera.width = 160;
  kf.camera.height = 120;
  kf.camera.fx = kf.camera.fy = 131.25;
  kf.camera.cx = 79.5;
  kf.camera.cy = 59.5;
  Eigen::Matrix3d R_link_opt;
  R_link_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                            Eigen::AngleAxisd(25.0 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                            R_link_opt;
  kf.T_W_C = SE3(R, Eigen::Vector3d(0, 0, 1.2));
  kf.depth_m = cv::Mat(kf.camera.height, kf.camera.width, CV_32FC1);
  for (int v = 0; v < kf.camera.height; ++v) {
    for (int u = 0; u < kf.camera.width; ++u) {
      const Eigen::Vector3d ray_C = kf.camera.backProject(u, v, 1.0);
      const double t = rayToRoom(kf.T_W_C.translation(), R * ray_C);
      kf.depth_m.at<float>(v, u) = static_cast<float>(t);  // depth = t since ray_C.z = 1
    }
  }
  return kf;
}

std::vector<Eigen::Vector3f> roomSurfels(double spacing) {
  std::vector<Eigen::Vector3f> pts;
  for (double a = -kX; a <= kX + 1e-9; a += spacing) {
    for (double z = 0.0; z <= kZ + 1e-9; z += spacing) {
      pts.emplace_back(a, -kY, z);
      pts.emplace_back(a, kY, z);
    }
  }
  for (double b = -kY; b <= kY + 1e-9; b += spacing) {
    for (double z = 0.0; z <= kZ + 1e-9; z += spacing) {
      pts.emplace_back(-kX, b, z);
      pts.emplace_back(kX, b, z);
    }
    for (double a = -kX; a <= kX + 1e-9; a += spacing) pts.emplace_back(a, b, 0.0);  // floor
  }
  return pts;
}

std::string tempDir() {
  const std::string d = "/tmp/gf_octomap_test_" + std::to_string(getpid());
  mkdir(d.c_str(), 0755);
  return d;
}

class OctoMapExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int k = 0; k < 8; ++k) keyframes_.push_back(renderKeyframe(k * M_PI / 4));
    tree_ = buildOctoMap(roomSurfels(0.02), keyframes_, SE3(), config_, &stats_);
  }
  bool occupiedAt(const octomap::OcTree& t, double x, double y, double z) {
    const octomap::OcTreeNode* n = t.search(x, y, z);
    return n && t.isNodeOccupied(n);
  }
  bool freeAt(const octomap::OcTree& t, double x, double y, double z) {
    const octomap::OcTreeNode* n = t.search(x, y, z);
    return n && !t.isNodeOccupied(n);
  }
  OctoMapConfig config_;
  std::vector<KeyframeDepth> keyframes_;
  std::unique_ptr<octomap::OcTree> tree_;
  OctoMapStats stats_;
};

TEST_F(OctoMapExportTest, WallsOccupiedInteriorFree) {
  EXPECT_GT(stats_.occupied_leaves, 1000u);
  EXPECT_GT(stats_.rays_cast, 5000u);
  EXPECT_TRUE(occupiedAt(*tree_, 2.01, 0.3, 1.0));
  EXPECT_TRUE(occupiedAt(*tree_, -0.5, -1.49, 0.5));
  EXPECT_TRUE(occupiedAt(*tree_, 0.7, 0.7, 0.01));  // floor
  EXPECT_TRUE(freeAt(*tree_, 1.0, 0.0, 0.8));
  EXPECT_TRUE(freeAt(*tree_, -1.2, 0.8, 0.3));
  EXPECT_EQ(tree_->search(3.0, 0.0, 1.0), nullptr);  // outside: unknown
}

TEST_F(OctoMapExportTest, BinaryRoundTripIsEqual) {
  const std::string path = tempDir() + "/map.bt";
  writeOctoMapBinary(*tree_, path);
  const auto back = readOctoMapBinary(path);
  EXPECT_EQ(back->getResolution(), tree_->getResolution());
  EXPECT_EQ(back->getNumLeafNodes(), tree_->getNumLeafNodes());
  size_t mismatches = 0;
  for (auto it = tree_->begin_leafs(); it != tree_->end_leafs(); ++it) {
    const octomap::OcTreeNode* n = back->search(it.getKey());
    if (!n || back->isNodeOccupied(n) != tree_->isNodeOccupied(*it)) ++mismatches;
  }
  EXPECT_EQ(mismatches, 0u);
  std::ofstream(path) << "garbage";
  EXPECT_THROW(readOctoMapBinary(path), std::runtime_error);
  EXPECT_THROW(readOctoMapBinary(path + ".missing"), std::runtime_error);
}

TEST_F(OctoMapExportTest, GridProjectsTheHeightBand) {
  OccupancyGridConfig gc;
  const OccupancyGrid2D g = projectToGrid(*tree_, gc);
  ASSERT_GT(g.width, 70);
  ASSERT_GT(g.height, 50);
  int cx, cy;
  ASSERT_TRUE(g.cellOf(2.01, 0.2, &cx, &cy));
  EXPECT_EQ(g.at(cx, cy), 100);  // wall
  ASSERT_TRUE(g.cellOf(0.9, 0.3, &cx, &cy));
  EXPECT_EQ(g.at(cx, cy), 0);    // free floor space (the floor itself is below the band)
  EXPECT_GT(g.count(0), g.count(100));
  // The floor alone is not an obstacle: a grid whose band starts below the floor
  // marks everything the floor covers as occupied.
  OccupancyGridConfig low = gc;
  low.floor_z_m = -0.1;
  const OccupancyGrid2D g2 = projectToGrid(*tree_, low);
  ASSERT_TRUE(g2.cellOf(0.9, 0.3, &cx, &cy));
  EXPECT_EQ(g2.at(cx, cy), 100);
}

TEST_F(OctoMapExportTest, GridFromVoxelsEqualsGridFromTree) {
  // The nodelet's periodic /map skips the tree: the same grid, cell for cell.
  const VoxelOccupancy voxels = classifyVoxels(roomSurfels(0.02), keyframes_, SE3(), config_);
  const auto tree = buildOctoMap(voxels, config_);
  EXPECT_EQ(tree->getNumLeafNodes(), tree_->getNumLeafNodes());
  for (double floor_z : {0.0, -0.1}) {
    OccupancyGridConfig gc;
    gc.floor_z_m = floor_z;
    const OccupancyGrid2D a = projectToGrid(*tree, gc), b = projectToGrid(voxels, gc);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    EXPECT_DOUBLE_EQ(a.origin_x_m, b.origin_x_m);
    EXPECT_DOUBLE_EQ(a.origin_y_m, b.origin_y_m);
    EXPECT_TRUE(a.data == b.data) << "floor " << floor_z;
    EXPECT_GT(b.count(100), 100u);
    if (floor_z == 0.0) {
      EXPECT_GT(b.count(0), 100u);  // (below the floor, the floor fills the band)
    }
  }
  EXPECT_EQ(projectToGrid(VoxelOccupancy(), OccupancyGridConfig()).width, 0);
}

TEST_F(OctoMapExportTest, MapServerFiles) {
  const OccupancyGrid2D g = projectToGrid(*tree_, OccupancyGridConfig());
  const std::string base = tempDir() + "/map";
  writeMapServerFiles(g, base);
  std::ifstream pgm(base + ".pgm", std::ios::binary);
  std::string magic, comment;
  int w, h, maxval;
  pgm >> magic;
  pgm.ignore();
  std::getline(pgm, comment);
  pgm >> w >> h >> maxval;
  pgm.ignore();
  EXPECT_EQ(magic, "P5");
  EXPECT_EQ(w, g.width);
  EXPECT_EQ(h, g.height);
  std::vector<unsigned char> px(static_cast<size_t>(w) * h);
  pgm.read(reinterpret_cast<char*>(px.data()), px.size());
  EXPECT_EQ(pgm.gcount(), static_cast<std::streamsize>(px.size()));
  // Top-left pixel of the image is cell (0, height - 1).
  const int8_t v = g.at(0, g.height - 1);
  EXPECT_EQ(px[0], v < 0 ? 205 : (v >= 65 ? 0 : 254));
  std::ifstream yaml(base + ".yaml");
  std::stringstream ss;
  ss << yaml.rdbuf();
  EXPECT_NE(ss.str().find("image: map.pgm"), std::string::npos);
  EXPECT_NE(ss.str().find("resolution: 0.05"), std::string::npos);
  EXPECT_THROW(writeMapServerFiles(g, "/nonexistent_dir/map"), std::runtime_error);
  EXPECT_THROW(writeMapServerFiles(OccupancyGrid2D(), base), std::runtime_error);
}

// The plain carving the build approximates: every ray cast to its own end
// point, every voxel it crosses updated once per ray (OctoMap updateNode).
std::unique_ptr<octomap::OcTree> perRayReference(const std::vector<Eigen::Vector3f>& surfels,
                                                 const std::vector<KeyframeDepth>& keyframes,
                                                 const OctoMapConfig& c) {
  auto tree = std::make_unique<octomap::OcTree>(c.resolution_m);
  tree->setProbMiss(c.prob_miss);
  tree->setClampingThresMin(c.clamping_min);
  tree->setClampingThresMax(c.clamping_max);
  octomap::KeySet occupied;
  for (const Eigen::Vector3f& p : surfels) occupied.insert(tree->coordToKey(p.x(), p.y(), p.z()));
  octomap::KeyRay ray;
  for (const KeyframeDepth& kf : keyframes) {
    const Eigen::Vector3d o = kf.T_W_C.translation();
    for (int v = 0; v < kf.depth_m.rows; v += c.ray_step_px) {
      for (int u = 0; u < kf.depth_m.cols; u += c.ray_step_px) {
        double z = kf.depth_m.at<float>(v, u);
        const double range = z * kf.camera.backProject(u, v, 1.0).norm();
        const bool cut = range > c.max_range_m;
        if (cut) z *= c.max_range_m / range;
        const Eigen::Vector3d e = kf.T_W_C * kf.camera.backProject(u, v, z);
        if (!tree->computeRayKeys(octomap::point3d(o.x(), o.y(), o.z()), octomap::point3d(e.x(), e.y(), e.z()),
                                  ray)) {
          continue;
        }
        size_t n = ray.size() - (cut || ray.size() == 0 ? 0 : 1), i = 0;
        for (auto it = ray.begin(); it != ray.end() && i < n; ++it, ++i) {
          if (!occupied.count(*it)) tree->updateNode(*it, false, true);
        }
      }
    }
  }
  for (const octomap::OcTreeKey& k : occupied) tree->setNodeValue(k, octomap::logodds(c.clamping_max), true);
  tree->updateInnerOccupancy();
  return tree;
}

TEST_F(OctoMapExportTest, AgreesWithPerRayCarving) {
  // One ray per end voxel instead of one per pixel: the same occupied cells;
  // free cells only inside the room, covering about as much of it as the
  // plain per-ray carving (both sample the free space along sparse rays).
  const auto ref = perRayReference(roomSurfels(0.02), keyframes_, config_);
  size_t ref_free = 0, ref_occ = 0, occ_missing = 0, free = 0, free_outside = 0;
  for (auto it = ref->begin_leafs(); it != ref->end_leafs(); ++it) {
    if (!ref->isNodeOccupied(*it)) {
      ++ref_free;
      continue;
    }
    ++ref_occ;
    const octomap::OcTreeNode* n = tree_->search(it.getKey());
    if (!n || !tree_->isNodeOccupied(n)) ++occ_missing;
  }
  const double half = 0.5 * config_.resolution_m;
  for (auto it = tree_->begin_leafs(); it != tree_->end_leafs(); ++it) {
    if (tree_->isNodeOccupied(*it)) continue;
    ++free;
    if (std::abs(it.getX()) > kX + half || std::abs(it.getY()) > kY + half || it.getZ() < -half ||
        it.getZ() > kZ + half) {
      ++free_outside;
    }
  }
  EXPECT_GT(ref_free, 1000u);
  EXPECT_EQ(occ_missing, 0u) << "of " << ref_occ;
  EXPECT_EQ(free_outside, 0u) << "of " << free;
  EXPECT_GT(free, ref_free * 9 / 10) << "reference " << ref_free;
  EXPECT_LT(free, ref_free * 11 / 10) << "reference " << ref_free;
  // Fewer rays than pixels: nearby pixels end in the same voxel.
  size_t pixels = 0;
  for (const KeyframeDepth& kf : keyframes_) {
    pixels += static_cast<size_t>((kf.depth_m.rows + config_.ray_step_px - 1) / config_.ray_step_px) *
              ((kf.depth_m.cols + config_.ray_step_px - 1) / config_.ray_step_px);
  }
  EXPECT_LT(stats_.rays_cast, pixels);
}

TEST_F(OctoMapExportTest, FreeLogOddsCountKeyframes) {
  // A voxel in front of the camera, crossed by many rays of one keyframe, gets
  // one miss per keyframe (as OctoMap's insertPointCloud), clamped.
  const octomap::point3d p(0.5, 0.0, 1.1);  // 0.5 m ahead of the camera looking along +x
  for (int copies : {1, 2, 3, 8}) {
    const std::vector<KeyframeDepth> kfs(copies, keyframes_[0]);
    const auto tree = buildOctoMap(roomSurfels(0.02), kfs, SE3(), config_);
    const octomap::OcTreeNode* n = tree->search(p);
    ASSERT_NE(n, nullptr) << copies;
    const float expected = std::max(octomap::logodds(config_.clamping_min),
                                    copies * octomap::logodds(config_.prob_miss));
    EXPECT_NEAR(n->getLogOdds(), expected, 1e-5) << copies << " keyframes";
  }
}

TEST(OctoMapConfigTest, Validation) {
  OctoMapConfig c;
  c.resolution_m = 0.0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  OccupancyGridConfig g;
  g.max_obstacle_height_m = 0.01;
  EXPECT_THROW(g.validate(), std::invalid_argument);
}

TEST(OctoMapComparisonTest, CountsEveryVoxelOfPrunedLeaves) {
  octomap::OcTree a(0.1), b(0.1);
  // A 0.8 m cube of free space (pruned into one leaf of 8^3 voxels) and an
  // occupied voxel; b has the same, with one voxel of the cube occupied and
  // one more voxel known elsewhere.
  for (double x = 0.05; x < 0.8; x += 0.1) {
    for (double y = 0.05; y < 0.8; y += 0.1) {
      for (double z = 0.05; z < 0.8; z += 0.1) {
        a.updateNode(x, y, z, false);
        b.updateNode(x, y, z, false);
      }
    }
  }
  a.updateNode(2.05, 0.05, 0.05, true);
  b.updateNode(2.05, 0.05, 0.05, true);
  a.prune();
  b.prune();
  OctoMapComparison same = compareOctoMaps(a, b);
  EXPECT_TRUE(same.identical());
  EXPECT_EQ(same.known_a, 513u);
  EXPECT_EQ(same.free_both, 512u);
  EXPECT_EQ(same.occupied_both, 1u);
  b.setNodeValue(0.35, 0.35, 0.35, b.getClampingThresMaxLog());
  b.updateNode(-1.05, 0.05, 0.05, false);
  const OctoMapComparison c = compareOctoMaps(a, b);
  EXPECT_FALSE(c.identical());
  EXPECT_EQ(c.free_a_occupied_b, 1u);
  EXPECT_EQ(c.unknown_a_known_b, 1u);
  EXPECT_EQ(c.known_b, 514u);
  EXPECT_EQ(c.occupied_b, 2u);
  EXPECT_EQ(c.occupied_b_far_from_a, 1u);  // inside a's free cube, no occupied voxel of a near
  EXPECT_EQ(c.occupied_a_far_from_b, 0u);
  octomap::OcTree coarse(0.2);
  EXPECT_THROW(compareOctoMaps(a, coarse), std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion

namespace groundfusion {
namespace {

// The map's floor, fitted in the output frame: a floor 1 deg tilted in W,
// placed 0.3 m lower by T_map_W, is found at its height and tilt; a table top
// 0.7 m above it is not floor; mismatched inputs are refused.
TEST(MapFloorFitTest, FindsTheFloorInTheOutputFrame) {
  std::vector<Eigen::Vector3f> pos, nrm;
  size_t floor_points = 0;
  const double a = 1.0 * M_PI / 180.0;
  const Eigen::Vector3f n = Eigen::Vector3d(-std::tan(a), 0.0, 1.0).normalized().cast<float>();
  for (double x = -2.0; x <= 2.0; x += 0.05) {
    for (double y = -2.0; y <= 2.0; y += 0.05) {
      pos.emplace_back(x, y, 0.3 + std::tan(a) * x);
      nrm.push_back(n);
      ++floor_points;
      if (std::abs(x) < 0.4 && std::abs(y) < 0.4) {
        pos.emplace_back(x, y, 1.0);
        nrm.emplace_back(0.0f, 0.0f, 1.0f);
      }
    }
  }
  const SE3 T_map_W = SE3::fromTranslation(Eigen::Vector3d(0.0, 0.0, -0.3));
  const MapFloorFit fit = fitMapFloor(pos, nrm, T_map_W, 0.0);
  ASSERT_TRUE(fit.ok);
  EXPECT_NEAR(fit.tilt_deg, 1.0, 1e-3);
  EXPECT_NEAR(fit.height_m, 0.0, 1e-3);  // at the floor points' centroid (x = 0)
  EXPECT_EQ(fit.points, floor_points);  // the table top is not floor
  const Eigen::Vector3d far_W(2.0, 1.0, 0.3 + std::tan(a) * 2.0);
  EXPECT_NEAR((fit.T_level_map * T_map_W * far_W).z(), 0.0, 1e-6);
  // The floor expected 0.5 m higher: nothing within 0.2 m of it.
  EXPECT_FALSE(fitMapFloor(pos, nrm, T_map_W, 0.5).ok);
  nrm.pop_back();
  EXPECT_THROW(fitMapFloor(pos, nrm, T_map_W, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion
