// Scene mesh: boxes, cylinders, rooms with doorways, solids and footprints,
// and the ground-truth visibility flags of room walls.
#include "groundfusion_sim/scene_mesh.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sim_test_util.h"

namespace groundfusion {
namespace sim {
namespace {

using test::TempDir;

TEST(SceneMeshTest, BoxHasSixOutwardFacesAndASolid) {
  SceneMesh mesh;
  Material m;
  m.name = "m";
  mesh.addMaterial(m);
  const int mats[6] = {0, 0, 0, 0, 0, 0};
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d c(1, 2, 0.5);
  addBox(&mesh, c, R, Eigen::Vector3d(0.5, 0.25, 0.5), mats, true, false, "b");
  ASSERT_EQ(mesh.faces.size(), 6u);
  ASSERT_EQ(mesh.triangles.size(), 12u);
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f centroid = (t.v[0] + t.v[1] + t.v[2]) / 3.0f;
    EXPECT_GT(t.normal.dot(centroid - c.cast<float>()), 0.0f);  // outward
    const Eigen::Vector3f geo = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).normalized();
    EXPECT_NEAR(std::abs(geo.dot(t.normal)), 1.0f, 1e-5f);  // normal of the plane
  }
  ASSERT_EQ(mesh.solids.size(), 1u);
  EXPECT_TRUE(mesh.solids[0].contains(c));
  EXPECT_FALSE(mesh.solids[0].contains(c + R * Eigen::Vector3d(0, 0.3, 0)));
  EXPECT_EQ(mesh.solids[0].footprint().size(), 4u);
  EXPECT_NEAR(mesh.solids[0].zMin(), 0.0, 1e-12);
  EXPECT_NEAR(mesh.solids[0].zMax(), 1.0, 1e-12);
}

TEST(SceneMeshTest, RoomWallsDoorwaysAndVisibility) {
  TempDir tmp;
  const World w = loadWorld(tmp.write(
      "w.yaml", test::simpleWorldYaml("    doorways: [{wall: south, center_m: 2.0, width_m: 1.0, height_m: 2.0}]\n"
                                      "cylinders:\n  - {position_m: [3, 3], radius_m: 0.2, height_m: 1, material: wood, segments: 24}\n")));
  const SceneMesh mesh = buildStaticScene(w);
  // The doorway: no obstacle at its centre, wall on either side, lintel above.
  bool blocked_door = false, blocked_wall = false, lintel = false;
  for (const auto& s : mesh.solids) {
    if (!s.obstacle) continue;
    blocked_door |= s.contains(Eigen::Vector3d(2.0, -0.05, 1.0));
    blocked_wall |= s.contains(Eigen::Vector3d(0.8, -0.05, 1.0));
    lintel |= s.contains(Eigen::Vector3d(2.0, -0.05, 2.2));
  }
  EXPECT_FALSE(blocked_door);
  EXPECT_TRUE(blocked_wall);
  EXPECT_TRUE(lintel);
  // Wall faces facing into the room are ground truth; faces with the whole
  // room behind them (the outsides of the walls) are not.
  int inner = 0, outer = 0;
  for (const auto& t : mesh.triangles) {
    const Face& f = mesh.faces[t.face];
    if (f.cylinder || std::abs(f.normal.z()) > 0.5f) continue;
    const Eigen::Vector3f c = (t.v[0] + t.v[1] + t.v[2]) / 3.0f;
    const Eigen::Vector3f front = c + 0.01f * f.normal;
    const bool faces_interior = front.x() > 0 && front.x() < 5 && front.y() > 0 && front.y() < 4;
    float best = -1e9f;
    for (float x : {0.0f, 5.0f}) {
      for (float y : {0.0f, 4.0f}) best = std::max(best, f.normal.dot(Eigen::Vector3f(x, y, c.z()) - c));
    }
    if (faces_interior && std::abs(c.x() - 3.0f) > 0.3f) {
      EXPECT_TRUE(f.truth_visible) << c.transpose();
      ++inner;
    } else if (best <= 0.0f) {
      EXPECT_FALSE(f.truth_visible) << c.transpose();
      ++outer;
    }
  }
  EXPECT_GE(outer, 8);
  EXPECT_GE(inner, 8);
  // The cylinder: 24 facets of 2 triangles plus 24 top and 24 bottom triangles.
  int cyl = 0;
  for (const auto& t : mesh.triangles) cyl += mesh.faces[t.face].cylinder;
  EXPECT_EQ(cyl, 48);
}

TEST(SceneMeshTest, PedestriansAreDynamicAndMove) {
  TempDir tmp;
  const World w = loadWorld(tmp.write(
      "w.yaml", test::simpleWorldYaml("pedestrians:\n  - {name: p, path_m: [[1, 1], [4, 1]], speed_mps: 1.0}\n")));
  SceneMesh a = buildStaticScene(w), b = a;
  const size_t n_static = a.triangles.size();
  addPedestrians(w, 0.0, &a);
  addPedestrians(w, 2.0, &b);
  ASSERT_GT(a.triangles.size(), n_static);
  EXPECT_EQ(a.static_triangles, static_cast<int>(n_static));
  Eigen::Vector3f ca = Eigen::Vector3f::Zero(), cb = Eigen::Vector3f::Zero();
  for (size_t i = n_static; i < a.triangles.size(); ++i) {
    EXPECT_TRUE(a.faces[a.triangles[i].face].dynamic);
    ca += a.triangles[i].v[0];
    cb += b.triangles[i].v[0];
  }
  const float k = 1.0f / (a.triangles.size() - n_static);
  EXPECT_NEAR((cb * k - ca * k).x(), 2.0f, 0.15f);  // walked 2 m along +x
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
