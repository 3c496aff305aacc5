// Worlds: every shipped world loads and builds; malformed files give errors
// naming the file, the key and what was expected; pedestrians and boards.
#include "groundfusion_sim/world.h"

#include <gtest/gtest.h>

#include <cmath>

#include "groundfusion_sim/scene_mesh.h"
#include "sim_test_util.h"

namespace groundfusion {
namespace sim {
namespace {

using test::TempDir;

TEST(WorldTest, LoadsEveryShippedWorld) {
  const auto files = test::yamlFilesIn(test::configDir() + "/worlds");
  ASSERT_GE(files.size(), 4u) << "expected small_office, long_office, corridor, empty_hall";
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    const World w = loadWorld(f);
    EXPECT_FALSE(w.name.empty());
    EXPECT_FALSE(w.rooms.empty());
    const SceneMesh mesh = buildStaticScene(w);
    EXPECT_GT(mesh.triangles.size(), 12u);
    EXPECT_FALSE(mesh.solids.empty());
  }
}

TEST(WorldTest, ShippedWorldsHaveTheRequiredContent) {
  const World office = loadWorld(test::configDir() + "/worlds/small_office.yaml");
  const Room& r = office.rooms.at(0);
  EXPECT_NEAR(r.max_m.x() - r.min_m.x(), 5.0, 1e-9);
  EXPECT_NEAR(r.max_m.y() - r.min_m.y(), 6.0, 1e-9);
  bool desk = false;
  for (const auto& t : office.tables) {
    if (t.name == "desk") {
      desk = true;
      EXPECT_DOUBLE_EQ(t.height_m, 0.75);
      EXPECT_LE(t.top_thickness_m, 0.03);
    }
  }
  EXPECT_TRUE(desk);
  EXPECT_FALSE(office.checkerboards.empty());
  EXPECT_FALSE(office.posters.empty());

  const World lo = loadWorld(test::configDir() + "/worlds/long_office.yaml");
  EXPECT_NEAR(lo.rooms.at(0).max_m.x() - lo.rooms.at(0).min_m.x(), 20.0, 1e-9);
  EXPECT_NEAR(lo.rooms.at(0).max_m.y() - lo.rooms.at(0).min_m.y(), 10.0, 1e-9);
  EXPECT_FALSE(lo.pedestrians.empty());

  const World hall = loadWorld(test::configDir() + "/worlds/empty_hall.yaml");
  // Walls more than 5 m from the centre region (|x - 8|, |y - 8| <= 1).
  const Room& h = hall.rooms.at(0);
  EXPECT_GT(std::min(h.max_m.x() - 9.0, 7.0 - h.min_m.x()), 5.0);
  EXPECT_GT(std::min(h.max_m.y() - 9.0, 7.0 - h.min_m.y()), 5.0);
  EXPECT_TRUE(hall.boxes.empty() && hall.tables.empty() && hall.cylinders.empty());
}

struct BadCase {
  const char* name;
  std::string yaml;
  const char* key;       // expected in the message
  const char* expected;  // expected in the message
};

TEST(WorldTest, MalformedFilesNameFileKeyAndExpectation) {
  const std::string rooms_ok =
      "rooms:\n  - {min_m: [0, 0], max_m: [4, 4], wall_material: grey, floor_material: grey}\n";
  const std::string mats = "materials:\n  grey: {type: paint}\n";
  const std::vector<BadCase> cases = {
      {"missing_name", mats + rooms_ok, "name", "a string (required key is missing)"},
      {"missing_room_key", "name: w\n" + mats + "rooms:\n  - {min_m: [0, 0], wall_material: grey, floor_material: grey}\n",
       "rooms[0].max_m", "2 numbers"},
      {"wrong_type", "name: w\n" + mats + rooms_ok + "boxes:\n  - {position_m: [1, 1], size_m: big, material: grey}\n",
       "boxes[0].size_m", "3 positive numbers"},
      {"negative_size", "name: w\n" + mats + rooms_ok + "boxes:\n  - {position_m: [1, 1], size_m: [1, -2, 1], material: grey}\n",
       "boxes[0].size_m", "3 positive numbers"},
      {"unknown_material", "name: w\n" + mats + rooms_ok + "cylinders:\n  - {position_m: [1, 1], radius_m: 0.2, height_m: 1, material: marble}\n",
       "cylinders[0].material", "a material defined under 'materials'"},
      {"unknown_material_type", "name: w\nmaterials:\n  grey: {type: marble}\n" + rooms_ok,
       "materials.grey.type", "one of paint"},
      {"misspelt_key", "name: w\n" + mats + rooms_ok + "tables:\n  - {position_m: [1, 1], size_m: [1, 1], material: grey, heigth_m: 0.7}\n",
       "tables[0].heigth_m", "a known key"},
      {"negative_radius", "name: w\n" + mats + rooms_ok + "cylinders:\n  - {position_m: [1, 1], radius_m: -0.2, height_m: 1, material: grey}\n",
       "cylinders[0].radius_m", "a positive number"},
      {"door_outside_wall", "name: w\n" + mats +
       "rooms:\n  - {min_m: [0, 0], max_m: [4, 4], wall_material: grey, floor_material: grey,\n"
       "     doorways: [{wall: north, center_m: 3.9, width_m: 0.9}]}\n",
       "rooms[0].doorways[0].center_m", "a doorway inside the wall"},
      {"bad_colour", "name: w\nmaterials:\n  grey: {type: paint, color: [0.5, 2.0, 0.5]}\n" + rooms_ok,
       "materials.grey.color", "entries in [0, 1]"},
      {"short_path", "name: w\n" + mats + rooms_ok + "pedestrians:\n  - {path_m: [[1, 1]]}\n",
       "pedestrians[0].path_m", "at least 2 points"},
      {"bad_yaml", "name: w\nmaterials: [unclosed\n", "line", "valid YAML"},
  };
  TempDir tmp;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = tmp.write(std::string(c.name) + ".yaml", c.yaml);
    try {
      loadWorld(path);
      ADD_FAILURE() << "no error for " << c.name;
    } catch (const ConfigError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(path), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.key), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.expected), std::string::npos) << msg;
    }
  }
  EXPECT_THROW(loadWorld(tmp.file("does_not_exist.yaml")), ConfigError);
}

TEST(WorldTest, PedestrianWalksBackAndForthLoopsOrOnce) {
  Pedestrian p;
  p.path_m = {Eigen::Vector2d(0, 0), Eigen::Vector2d(4, 0)};
  p.speed_mps = 1.0;
  p.start_time_s = 1.0;
  Eigen::Vector2d pos;
  double heading, walked;
  pedestrianState(p, 0.5, &pos, &heading, &walked);
  EXPECT_NEAR(pos.x(), 0.0, 1e-12);  // waits at the start
  pedestrianState(p, 3.0, &pos, &heading, &walked);
  EXPECT_NEAR(pos.x(), 2.0, 1e-12);
  EXPECT_NEAR(heading, 0.0, 1e-12);
  pedestrianState(p, 7.0, &pos, &heading, &walked);  // 6 m: 2 m back from the end
  EXPECT_NEAR(pos.x(), 2.0, 1e-12);
  EXPECT_NEAR(std::abs(heading), M_PI, 1e-12);
  p.once = true;
  pedestrianState(p, 7.0, &pos, &heading, &walked);
  EXPECT_NEAR(pos.x(), 4.0, 1e-12);
  EXPECT_NEAR(walked, 4.0, 1e-12);
  p.once = false;
  p.loop = true;
  p.path_m.push_back(Eigen::Vector2d(4, 3));  // closed: 4 + 3 + 5 = 12 m
  pedestrianState(p, 1.0 + 12.0 + 1.0, &pos, &heading, &walked);
  EXPECT_NEAR(pos.x(), 1.0, 1e-12);
  EXPECT_NEAR(pos.y(), 0.0, 1e-12);
}

TEST(WorldTest, CheckerboardCornersAreOnTheBoardPlane) {
  TempDir tmp;
  const std::string path = tmp.write(
      "w.yaml", test::simpleWorldYaml(
                    "checkerboards:\n"
                    "  - {name: b, cols: 7, rows: 5, square_size_m: 0.04, center_m: [2.0, 3.99, 1.0], yaw_deg: -90}\n"));
  const World w = loadWorld(path);
  ASSERT_EQ(w.checkerboards.size(), 1u);
  const Checkerboard& b = w.checkerboards[0];
  const auto corners = checkerboardCornersWorld(b);
  ASSERT_EQ(corners.size(), 35u);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& c : corners) {
    EXPECT_NEAR(c.y(), 3.99, 1e-9);  // on the front plane, facing -y
    mean += c;
  }
  mean /= corners.size();
  EXPECT_NEAR(mean.x(), 2.0, 1e-9);
  EXPECT_NEAR(mean.z(), 1.0, 1e-9);
  EXPECT_NEAR((corners[1] - corners[0]).norm(), 0.04, 1e-12);
  EXPECT_NEAR((corners[7] - corners[0]).norm(), 0.04, 1e-12);
  // Board z axis points into the board (+y here); x to the right seen from the front.
  EXPECT_NEAR(b.T_W_board.rotation().col(2).y(), 1.0, 1e-9);
  EXPECT_NEAR(b.T_W_board.rotation().col(1).z(), -1.0, 1e-9);  // y down
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
