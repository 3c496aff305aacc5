// World ground truth: the point sampling covers exactly the visible static
// surfaces at the requested density; the occupancy grid round-trips as .bt.
#include "groundfusion_sim/world_truth.h"

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <memory>

#include "sim_test_util.h"

namespace groundfusion {
namespace sim {
namespace {

using test::TempDir;

World room(const TempDir& tmp, const std::string& extra = "") {
  return loadWorld(tmp.write("w.yaml", test::simpleWorldYaml(extra)));
}

TEST(WorldTruthTest, SamplesTheVisibleRoomSurfacesAtTheSpacing) {
  TempDir tmp;
  const SceneMesh mesh = buildStaticScene(room(tmp));
  const double s = 0.05;
  const auto pts = sampleWorldSurface(mesh, s);
  // Floor 20 + ceiling 20 + walls 2 (5 + 4) 2.5 = 85 m^2; outer faces excluded.
  const double expected = 85.0 / (s * s);
  EXPECT_NEAR(pts.size() / expected, 1.0, 0.02) << pts.size();
  for (const auto& p : pts) {
    const Eigen::Vector3f& q = p.position_m;
    ASSERT_GE(q.x(), -1e-4f);
    ASSERT_LE(q.x(), 5.0f + 1e-4f);
    ASSERT_GE(q.y(), -1e-4f);
    ASSERT_LE(q.y(), 4.0f + 1e-4f);
    ASSERT_GE(q.z(), -1e-4f);
    ASSERT_LE(q.z(), 2.5f + 1e-4f);
    const float d = std::min({std::abs(q.x()), std::abs(q.x() - 5.0f), std::abs(q.y()),
                              std::abs(q.y() - 4.0f), std::abs(q.z()), std::abs(q.z() - 2.5f)});
    ASSERT_LT(d, 1e-4f);
    // Normals face into the room.
    const Eigen::Vector3f inward = Eigen::Vector3f(2.5f, 2.0f, 1.25f) - q;
    ASSERT_GT(p.normal.dot(inward), 0.0f);
  }
}

TEST(WorldTruthTest, ContactFacesAreHidden) {
  TempDir tmp;
  const SceneMesh plain = buildStaticScene(room(tmp));
  const SceneMesh with_box = buildStaticScene(
      room(tmp, "boxes:\n  - {position_m: [2.5, 2.0], size_m: [1.0, 1.0, 1.0], material: grey}\n"));
  const double s = 0.05;
  const double n0 = sampleWorldSurface(plain, s).size();
  const auto pts = sampleWorldSurface(with_box, s);
  // + 4 sides + top (5 m^2), - the floor under the box (1 m^2), bottom hidden.
  EXPECT_NEAR((pts.size() - n0) * s * s, 4.0, 0.1);
  for (const auto& p : pts) {
    const Eigen::Vector3f& q = p.position_m;
    const bool under_box = std::abs(q.x() - 2.5f) < 0.499f && std::abs(q.y() - 2.0f) < 0.499f && q.z() < 0.01f;
    ASSERT_FALSE(under_box) << q.transpose();
  }
}

TEST(WorldTruthTest, ShelfBooksAndBoardsAreVisibleAndTheShelfIsOneObstacle) {
  // A shelf is one obstacle for the robot, but its front is open: the books'
  // spines and the boards' front edges are seen by the camera and must be in
  // the truth (they were once hidden by the shelf's bounding box).
  TempDir tmp;
  const SceneMesh mesh = buildStaticScene(room(
      tmp, "shelves:\n  - {name: sh, position_m: [2.5, 2.0], size_m: [1.2, 0.35, 1.6], levels: 4,"
           " material: grey, seed: 3}\n"));
  int obstacles = 0;
  for (const Solid& s : mesh.solids) obstacles += s.obstacle && s.name == "sh";
  EXPECT_EQ(obstacles, 1);
  const double sp = 0.01;
  const auto pts = sampleWorldSurface(mesh, sp);
  const float spine_y = 2.0f - 0.175f + 0.015f;  // books stand 1.5 cm behind the front
  size_t spines = 0;
  for (const auto& p : pts) {
    const Eigen::Vector3f& q = p.position_m;
    if (std::abs(q.x() - 2.5f) > 0.6f || q.z() > 1.6f) continue;
    if (std::abs(q.y() - spine_y) < 1e-3f && p.normal.y() < -0.99f) ++spines;
  }
  // 4 levels of books, ~0.17-0.32 m tall, over ~80 % of the 1.1 m inner width.
  const double spine_area = spines * sp * sp;
  EXPECT_GT(spine_area, 4 * 0.17 * 1.1 * 0.6) << spines;
  EXPECT_LT(spine_area, 4 * 0.35 * 1.2) << spines;
}

TEST(WorldTruthTest, OccupancyRoundTripsAndLiesOnSurfaces) {
  TempDir tmp;
  const SceneMesh mesh = buildStaticScene(room(tmp));
  size_t occupied = 0;
  std::unique_ptr<octomap::OcTree> tree(buildOccupancy(mesh, 0.1, &occupied));
  // Each wall / floor / ceiling layer is one voxel thick (surfaces on voxel
  // boundaries fall into one of the two neighbours).
  EXPECT_GT(occupied, 85.0 / 0.01 * 0.9);
  EXPECT_LT(occupied, 85.0 / 0.01 * 1.3);
  const std::string path = tmp.file("occ.bt");
  ASSERT_TRUE(tree->writeBinary(path));
  octomap::OcTree back(0.1);
  ASSERT_TRUE(back.readBinary(path));
  size_t n = 0;
  for (auto it = back.begin_leafs(); it != back.end_leafs(); ++it) {
    if (!back.isNodeOccupied(*it)) continue;
    const double size = it.getSize();
    n += static_cast<size_t>(std::lround(std::pow(size / 0.1, 3)));
    const octomap::point3d c = it.getCoordinate();
    const double x = c.x(), y = c.y(), z = c.z();
    const double d = std::min({std::abs(x), std::abs(x - 5.0), std::abs(y), std::abs(y - 4.0),
                               std::abs(z), std::abs(z - 2.5)});
    EXPECT_LT(d, size * 0.87 + 1e-6) << c;
  }
  EXPECT_EQ(n, occupied);
}

TEST(WorldTruthTest, PlyHeaderAndSize) {
  TempDir tmp;
  const SceneMesh mesh = buildStaticScene(room(tmp));
  const auto pts = sampleWorldSurface(mesh, 0.1);
  const std::string path = tmp.file("p.ply");
  writePly(path, pts);
  std::ifstream f(path, std::ios::binary);
  std::string line, header;
  while (std::getline(f, line)) {
    header += line + "\n";
    if (line == "end_header") break;
  }
  EXPECT_NE(header.find("element vertex " + std::to_string(pts.size())), std::string::npos);
  EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
  const auto body_start = f.tellg();
  f.seekg(0, std::ios::end);
  EXPECT_EQ(static_cast<size_t>(f.tellg() - body_start), pts.size() * 27);
  EXPECT_THROW(writePly("/nonexistent_dir/x.ply", pts), std::runtime_error);
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
