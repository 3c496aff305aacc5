#include "groundfusion_core/eval/map_accuracy.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>
#include <string>

#include "groundfusion_core/io/dataset_error.h"

namespace groundfusion {
namespace {

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/gf_map_accuracy_XXXXXX";
    path_ = mkdtemp(tmpl);
  }
  ~TempDir() { std::system(("rm -rf '" + path_ + "'").c_str()); }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Binary PLY with the layout of formatSurfelPly (mapper/map_export.h) (x y z first, then other properties).
void writeBinaryPly(const std::string& path, const std::vector<Eigen::Vector3f>& pts,
                    size_t truncate_bytes = 0) {
  std::ofstream f(path, std::ios::binary);
  f << "ply\nformat binary_little_endian 1.0\ncomment test\nelement vertex " << pts.size()
    << "\nproperty uchar red\nproperty float x\nproperty float y\nproperty float z\n"
    << "property double confidence\nend_header\n";
  std::string data;
  for (const auto& p : pts) {
    const uint8_t r = 7;
    const double c = 1.5;
    data.append(reinterpret_cast<const char*>(&r), 1);
    data.append(reinterpret_cast<const char*>(p.data()), 12);
    data.append(reinterpret_cast<const char*>(&c), 8);
  }
  data.resize(data.size() - truncate_bytes);
  f << data;
}

TEST(MapAccuracyTest, ReadsBinaryAndAsciiPly) {
  TempDir dir;
  const std::vector<Eigen::Vector3f> pts = {{1, 2, 3}, {-4.5f, 0.25f, 7}, {0, 0, -1}};
  writeBinaryPly(dir.file("b.ply"), pts);
  const auto b = readPlyPoints(dir.file("b.ply"));
  ASSERT_EQ(b.size(), pts.size());
  for (size_t i = 0; i < pts.size(); ++i) EXPECT_EQ(b[i], pts[i]);

  std::ofstream(dir.file("a.ply"))
      << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float nx\nproperty float x\n"
      << "property float y\nproperty float z\nelement face 0\n"
      << "property list uchar int vertex_indices\nend_header\n9 1 2 3\n9 4 5 6\n";
  const auto a = readPlyPoints(dir.file("a.ply"));
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[1], Eigen::Vector3f(4, 5, 6));
}

TEST(MapAccuracyTest, BadPlyFilesNameTheProblem) {
  TempDir dir;
  auto expectError = [&](const std::string& name, const std::string& needle) {
    try {
      readPlyPoints(dir.file(name));
      ADD_FAILURE() << name << ": no error";
    } catch (const DatasetError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  expectError("missing.ply", "cannot open");
  std::ofstream(dir.file("text.ply")) << "hello\n";
  expectError("text.ply", "not a PLY");
  writeBinaryPly(dir.file("short.ply"), {{1, 2, 3}, {4, 5, 6}}, 5);
  expectError("short.ply", "truncated");
  std::ofstream(dir.file("noz.ply"))
      << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      << "end_header\n1 2\n";
  expectError("noz.ply", "lacks x, y or z");
  std::ofstream(dir.file("big.ply"))
      << "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nend_header\n";
  expectError("big.ply", "binary_big_endian");
}

TEST(MapAccuracyTest, NearestPointIndexMatchesBruteForce) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Eigen::Vector3f> pts(3000);
  for (auto& p : pts) p = Eigen::Vector3f(u(rng), u(rng), u(rng));
  const float cell = 0.08f;
  const NearestPointIndex index(pts, cell);
  for (int k = 0; k < 500; ++k) {
    const Eigen::Vector3f q(1.2f * u(rng), 1.2f * u(rng), 1.2f * u(rng));
    float best = std::numeric_limits<float>::infinity();
    for (const auto& p : pts) best = std::min(best, (p - q).norm());
    const float got = index.nearestDistance(q);
    if (best <= cell) {
      EXPECT_FLOAT_EQ(got, best) << "query " << k;
    } else {
      EXPECT_TRUE(std::isinf(got)) << "query " << k << " best " << best;
    }
  }
}

TEST(MapAccuracyTest, DistancesToAPlaneAndOutliers) {
  // Truth: the plane z = 0 sampled every 5 mm; map: points 4 mm above it, plus
  // 10 outliers 0.5 m away.
  std::vector<Eigen::Vector3f> truth;
  for (int i = 0; i <= 200; ++i) {
    for (int j = 0; j <= 200; ++j) truth.emplace_back(i * 0.005f, j * 0.005f, 0.0f);
  }
  std::vector<Eigen::Vector3f> map;
  for (int i = 10; i < 190; i += 3) {
    for (int j = 10; j < 190; j += 3) map.emplace_back(i * 0.005f, j * 0.005f, 0.004f);
  }
  for (int k = 0; k < 10; ++k) map.emplace_back(0.5f, 0.5f, 0.5f);
  const NearestPointIndex index(truth, 0.1f);
  const MapAccuracy a = evaluateMapAccuracy(map, index, 0.1);
  EXPECT_EQ(a.points, map.size());
  EXPECT_EQ(a.beyond, 10u);
  EXPECT_NEAR(a.mean_m, 0.004, 1e-6);
  EXPECT_NEAR(a.p90_m, 0.004, 1e-6);
  EXPECT_NEAR(a.median_m, 0.004, 1e-6);
  EXPECT_THROW(evaluateMapAccuracy(map, index, 0.2), std::invalid_argument);
  EXPECT_THROW(evaluateMapAccuracy(map, index, 0.0), std::invalid_argument);
}

TEST(MapAccuracyTest, SurfaceDistanceRemovesTheSamplingFloorButNotEdges) {
  // Truth: the plane z = 0 on [0, 1]^2 sampled every 10 mm with normals +z.
  // Map: points at random positions over it, 3 mm above; plus points 5 cm
  // beyond its edge (x = 1.05) on the plane's height.
  const float s = 0.01f;
  std::vector<Eigen::Vector3f> truth, normals;
  for (int i = 0; i <= 100; ++i) {
    for (int j = 0; j <= 100; ++j) {
      truth.emplace_back(i * s, j * s, 0.0f);
      normals.emplace_back(0.0f, 0.0f, 1.0f);
    }
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.05f, 0.95f);
  std::vector<Eigen::Vector3f> on, off;
  for (int k = 0; k < 2000; ++k) on.emplace_back(u(rng), u(rng), 0.003f);
  for (int k = 0; k < 100; ++k) off.emplace_back(1.05f, u(rng), 0.0f);
  const NearestPointIndex index(truth, 0.1f);
  // Point to nearest sample: the lattice adds ~0.38 s in the plane.
  const MapAccuracy pts = evaluateMapAccuracy(on, index, 0.1);
  EXPECT_GT(pts.mean_m, 0.004);
  // Point to surface: exactly the 3 mm.
  const MapAccuracy surf = evaluateMapAccuracy(on, index, 0.1, &normals, s);
  EXPECT_NEAR(surf.mean_m, 0.003, 1e-6);
  EXPECT_NEAR(surf.p90_m, 0.003, 1e-6);
  // Past the edge the distance to the last sample is kept (5 cm, not 0).
  const MapAccuracy edge = evaluateMapAccuracy(off, index, 0.1, &normals, s);
  EXPECT_NEAR(edge.mean_m, 0.05, 0.002);
  // Mismatched normals / spacing are refused.
  normals.pop_back();
  EXPECT_THROW(evaluateMapAccuracy(on, index, 0.1, &normals, s), std::invalid_argument);
  normals.emplace_back(0.0f, 0.0f, 1.0f);
  EXPECT_THROW(evaluateMapAccuracy(on, index, 0.1, &normals, 0.0), std::invalid_argument);
}

TEST(MapAccuracyTest, ReadsNormalsAndNamesTheirAbsence) {
  TempDir dir;
  std::ofstream(dir.file("n.ply"))
      << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
      << "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
      << "end_header\n1 2 3 0 0 1\n4 5 6 1 0 0\n";
  std::vector<Eigen::Vector3f> n;
  const auto p = readPlyPoints(dir.file("n.ply"), &n);
  ASSERT_EQ(n.size(), 2u);
  EXPECT_EQ(p[1], Eigen::Vector3f(4, 5, 6));
  EXPECT_EQ(n[1], Eigen::Vector3f(1, 0, 0));
  writeBinaryPly(dir.file("b.ply"), {{1, 2, 3}});
  try {
    readPlyPoints(dir.file("b.ply"), &n);
    ADD_FAILURE() << "no error for a PLY without normals";
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("nx, ny or nz"), std::string::npos) << e.what();
  }
}

TEST(MapAccuracyTest, TableTopThicknessOfANoisyTop) {
  // A 1.6 x 0.8 m top at 0.74 m, yawed 30 deg; heights with sigma 1 cm: the
  // 5-95 % spread of a Gaussian is 3.29 sigma. Points off the top (floor,
  // beside it, above the band) must not count.
  TableTop t;
  t.name = "desk";
  t.center_m = {2.0, -1.0};
  t.size_m = {1.6, 0.8};
  t.yaw_rad = 30.0 * M_PI / 180.0;
  t.height_m = 0.74;
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  const float c = std::cos(float(t.yaw_rad)), s = std::sin(float(t.yaw_rad));
  std::vector<Eigen::Vector3f> pts;
  for (int k = 0; k < 20000; ++k) {
    const float lx = 1.5f * u(rng), ly = 0.7f * u(rng);  // inside the shrunk top
    pts.emplace_back(2.0f + c * lx - s * ly, -1.0f + s * lx + c * ly, 0.74f + noise(rng));
  }
  for (int k = 0; k < 5000; ++k) {
    pts.emplace_back(2.0f + 3.0f * u(rng), -1.0f + 3.0f * u(rng), 0.0f);  // floor
    pts.emplace_back(2.0f + 1.2f, -1.0f + 1.2f, 0.74f);                   // beside it
  }
  const TableThickness th = tableTopThickness(pts, t);
  EXPECT_EQ(th.points, 20000u);
  EXPECT_NEAR(th.spread_m, 3.29 * 0.01, 0.002);
  EXPECT_NEAR(th.std_m, 0.01, 0.0005);
  EXPECT_NEAR(th.mean_z_m, 0.74, 0.0005);
  // Too few points: nothing measured.
  const TableThickness none = tableTopThickness({{2.0f, -1.0f, 0.74f}}, t);
  EXPECT_EQ(none.points, 1u);
  EXPECT_EQ(none.spread_m, 0.0);
}

}  // namespace
}  // namespace groundfusion
