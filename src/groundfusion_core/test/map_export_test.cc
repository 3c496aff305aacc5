// The map exporters on a synthetic snapshot: a wall of surfels seen by two
// keyframes. The OctoMap's occupied and free space, the grid, the floor fit
// that levels it, the all-or-nothing save, and the PLY's frame.
#include "groundfusion_core/mapper/map_export.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

#include "groundfusion_core/eval/map_accuracy.h"

namespace groundfusion {
namespace {

namespace fs = std::filesystem;

void addSurfel(MapSnapshot* s, const Eigen::Vector3d& p_W, const Eigen::Vector3d& n_W) {
  s->surfels.positions_W.push_back(p_W.cast<float>());
  s->surfels.normals_W.push_back(n_W.cast<float>());
  s->surfels.colours.push_back({200, 100, 50});
  s->surfels.radii_m.push_back(0.01f);
  s->surfels.confidences.push_back(5.0f);
}

// Camera optical frame looking along +x of the map (z forward, x right, y down),
// 1 m above the floor; a wall at x = 2 m from y = -1..1, z = 0..1.5.
MapSnapshot makeSnapshot() {
  MapSnapshot s;
  // W is the map turned and shifted: exercises T_map_W.
  s.T_map_W = SE3::fromXYYaw(0.5, -0.25, 0.3);
  s.map_frame_is_level = true;
  const SE3 T_W_map = s.T_map_W.inverse();
  for (double y = -1.0; y <= 1.0; y += 0.02) {
    for (double z = 0.0; z <= 1.5; z += 0.02) {
      addSurfel(&s, T_W_map * Eigen::Vector3d(2.0, y, z), T_W_map.rotation() * Eigen::Vector3d(-1, 0, 0));
    }
  }
  PinholeCamera cam;
  cam.width = 160;
  cam.height = 120;
  cam.fx = cam.fy = 130.0;
  cam.cx = 79.5;
  cam.cy = 59.5;
  Eigen::Matrix3d R_map_C;
  R_map_C << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  for (double y0 : {-0.2, 0.2}) {
    KeyframeDepth kf;
    const SE3 T_map_C(R_map_C, Eigen::Vector3d(0.0, y0, 1.0));
    kf.T_W_C = T_W_map * T_map_C;
    kf.camera = cam;
    kf.depth_m = cv::Mat(cam.height, cam.width, CV_32FC1, cv::Scalar(0.0f));
    for (int v = 0; v < cam.height; ++v) {
      for (int u = 0; u < cam.width; ++u) {
        const double zc = 2.0;  // the wall plane x = 2 is at optical depth 2
        const double z_map = 1.0 - (v - cam.cy) / cam.fy * zc;
        const double y_map = y0 - (u - cam.cx) / cam.fx * zc;
        if (z_map >= 0.0 && z_map <= 1.5 && std::abs(y_map) <= 1.0) kf.depth_m.at<float>(v, u) = 2.0f;
      }
    }
    s.keyframes.push_back(kf);
    s.trajectory_map.push_back({10.0 + y0, T_map_C});
  }
  s.surfels_total = s.surfels.size();
  return s;
}

std::string makeTempDir() {
  std::string t = (fs::temp_directory_path() / "map_export_test.XXXXXX").string();
  EXPECT_NE(mkdtemp(t.data()), nullptr);
  return t;
}

TEST(MapExportTest, OctoMapAndGridOfAWall) {
  const MapSnapshot s = makeSnapshot();
  OctoMapStats stats;
  const auto tree = buildMapOctoMap(s, MapExportConfig().octomap, &stats);
  ASSERT_GT(stats.occupied_leaves, 100u);
  ASSERT_GT(stats.free_leaves, 100u);
  const octomap::OcTreeNode* wall = tree->search(2.01, 0.0, 0.7);
  ASSERT_NE(wall, nullptr);
  EXPECT_TRUE(tree->isNodeOccupied(wall));
  const octomap::OcTreeNode* air = tree->search(1.0, 0.0, 1.0);
  ASSERT_NE(air, nullptr);
  EXPECT_FALSE(tree->isNodeOccupied(air));
  // Too little floor to level on: the grid is in the map frame as it is.
  const NavigationMaps nav = buildNavigationMaps(s, MapExportConfig(), true);
  EXPECT_FALSE(nav.floor.ok);
  ASSERT_NE(nav.tree, nullptr);
  int cx, cy;
  ASSERT_TRUE(nav.grid.cellOf(2.01, 0.0, &cx, &cy));
  EXPECT_EQ(nav.grid.at(cx, cy), 100);
  ASSERT_TRUE(nav.grid.cellOf(1.2, 0.0, &cx, &cy));
  EXPECT_EQ(nav.grid.at(cx, cy), 0);
}

TEST(MapExportTest, SaveWritesEveryFileAndTheExtras) {
  const MapSnapshot s = makeSnapshot();
  const std::string base = makeTempDir();
  const std::string dir = base + "/new/maps";  // created on save
  const SaveResult r = saveMap(dir, s, MapExportConfig(), {{"summary.json", "{}\n"}});
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.files.size(), 6u);
  for (const char* f : {"map.ply", "map.bt", "map.pgm", "map.yaml", "trajectory.txt", "summary.json"}) {
    EXPECT_TRUE(fs::is_regular_file(fs::path(dir) / f)) << f;
    EXPECT_GT(fs::file_size(fs::path(dir) / f), 0u) << f;
  }
  size_t entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.exists();
  EXPECT_EQ(entries, 6u) << "the temporary folder was left behind";
  const auto tree = readOctoMapBinary(dir + "/map.bt");
  EXPECT_TRUE(tree->isNodeOccupied(tree->search(2.01, 0.0, 0.7)));
  // map.ply is in the map frame: the wall at x = 2.
  const std::vector<Eigen::Vector3f> points = readPlyPoints(dir + "/map.ply");
  ASSERT_EQ(points.size(), s.surfels.size());
  for (size_t i = 0; i < points.size(); i += 97) EXPECT_NEAR(points[i].x(), 2.0f, 1e-5f);
  const std::vector<StampedPose> traj = readTrajectoryTum(dir + "/trajectory.txt");
  ASSERT_EQ(traj.size(), 2u);
  EXPECT_NEAR(traj[0].T.translation().z(), 1.0, 1e-9);
  fs::remove_all(base);
}

TEST(MapExportTest, AFailedSaveLeavesNothing) {
  const MapSnapshot s = makeSnapshot();
  const std::string base = makeTempDir();
  // A regular file where a folder is expected: unwritable even for root.
  std::ofstream(base + "/not_a_dir") << "x";
  SaveResult r = saveMap(base + "/not_a_dir/maps", s, MapExportConfig());
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.message.find("not_a_dir"), std::string::npos) << r.message;
  EXPECT_TRUE(r.files.empty());
  // A bad extra file name fails after the maps were written: none of them stays.
  r = saveMap(base + "/maps", s, MapExportConfig(), {{"../escape.json", "{}"}});
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.message.find("escape.json"), std::string::npos) << r.message;
  size_t entries = 0;
  for (const auto& e : fs::recursive_directory_iterator(base)) entries += e.is_regular_file();
  EXPECT_EQ(entries, 1u) << "only the file the test made may remain";
  EXPECT_FALSE(saveMap("", s, MapExportConfig()).success);
  // An empty map writes no map file; the trajectory and extras alone are fine.
  MapSnapshot empty = s;
  empty.surfels = SurfelCloud();
  r = saveMap(base + "/empty", empty, MapExportConfig());
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.message.find("empty"), std::string::npos);
  MapExportConfig only_trajectory;
  only_trajectory.write_ply = only_trajectory.write_octomap = only_trajectory.write_grid = false;
  r = saveMap(base + "/empty", empty, only_trajectory, {{"summary.json", "{}"}});
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.files.size(), 2u);
  fs::remove_all(base);
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A save that fails after some of its files replaced the previous save's
// leaves the previous set as it was (fault: the rollback used to delete the
// map.ply and map.bt it had just put in place, losing the old ones too).
TEST(MapExportTest, AFailedSaveOverAPreviousOneKeepsThePreviousSet) {
  const MapSnapshot s = makeSnapshot();
  const std::string dir = makeTempDir();
  ASSERT_TRUE(saveMap(dir, s, MapExportConfig(), {{"summary.json", "{\"run\": 1}"}}).success);
  const std::vector<std::string> names = {"map.ply", "map.bt", "map.pgm", "trajectory.txt", "summary.json"};
  std::map<std::string, std::string> before;
  for (const std::string& n : names) before[n] = readFile(dir + "/" + n);
  // The next save's map.yaml cannot replace the previous one (a folder stands
  // there), after map.ply and map.bt were moved into place.
  fs::remove(dir + "/map.yaml");
  fs::create_directory(dir + "/map.yaml");
  std::ofstream(dir + "/map.yaml/keep") << "x";
  MapSnapshot moved = s;
  moved.T_map_W = SE3::fromXYYaw(1.0, 2.0, 0.5);  // other contents in every file
  moved.trajectory_map.push_back({20.0, SE3::fromXYYaw(1.0, 1.0, 0.0)});
  const SaveResult r = saveMap(dir, moved, MapExportConfig(), {{"summary.json", "{\"run\": 2}"}});
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.message.find("map.yaml"), std::string::npos) << r.message;
  EXPECT_TRUE(r.files.empty());
  for (const std::string& n : names) {
    ASSERT_TRUE(fs::exists(dir + "/" + n)) << n << " of the previous save was lost";
    EXPECT_EQ(readFile(dir + "/" + n), before[n]) << n << " is not the previous save's";
  }
  EXPECT_TRUE(fs::exists(dir + "/map.yaml/keep"));
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().rfind(".groundfusion_save", 0), std::string::npos)
        << "temporary folder left: " << e.path();
  }
  fs::remove_all(dir);
}

TEST(MapExportTest, NoGridWithoutALevelMapFrame) {
  MapSnapshot s = makeSnapshot();
  s.map_frame_is_level = false;
  const std::string base = makeTempDir();
  const SaveResult r = saveMap(base, s, MapExportConfig());
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_FALSE(fs::exists(base + "/map.pgm"));
  EXPECT_NE(r.message.find("no grid"), std::string::npos) << r.message;
  fs::remove_all(base);
}

TEST(MapExportTest, FloorFitLevelsATiltedFloor) {
  // A floor tilted by 0.8 deg about x and 0.5 deg about y, 1 cm high, with a
  // table top at 0.7 m that must not be taken for floor.
  MapSnapshot s;
  const double ax = 0.8 * M_PI / 180.0, ay = 0.5 * M_PI / 180.0;
  const Eigen::Vector3d n = Eigen::Vector3d(-std::tan(ay), std::tan(ax), 1.0).normalized();
  for (double x = -2.0; x <= 2.0; x += 0.05) {
    for (double y = -2.0; y <= 2.0; y += 0.05) {
      addSurfel(&s, Eigen::Vector3d(x, y, 0.01 + std::tan(ay) * x - std::tan(ax) * y), n);
      if (std::abs(x) < 0.5 && std::abs(y) < 0.5) addSurfel(&s, Eigen::Vector3d(x, y, 0.7), Eigen::Vector3d::UnitZ());
    }
  }
  const MapFloorFit fit = fitFloor(s, 0.0);
  ASSERT_TRUE(fit.ok);
  EXPECT_NEAR(fit.tilt_deg, std::acos(n.z()) * 180.0 / M_PI, 1e-3);
  EXPECT_GT(fit.points, 6000u);
  const NavigationMaps nav = buildNavigationMaps(s, MapExportConfig(), false);
  ASSERT_TRUE(nav.floor.ok);
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(-2.0, -2.0, 0.01 - 2 * std::tan(ay) + 2 * std::tan(ax)),
                                  Eigen::Vector3d(2.0, 2.0, 0.01 + 2 * std::tan(ay) - 2 * std::tan(ax))}) {
    EXPECT_NEAR((nav.T_out_W * p).z(), 0.0, 1e-6);
  }
  s.surfels.positions_W.resize(100);
  s.surfels.normals_W.resize(100);
  EXPECT_FALSE(fitFloor(s, 0.0).ok);
}

}  // namespace
}  // namespace groundfusion
