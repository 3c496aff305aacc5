// Dataset writer: the simulate_dataset command writes the TUM layout with all
// files, identical seeds give byte-identical datasets, other seeds differ, and
// an existing output folder is refused.
#include "groundfusion_sim/dataset_writer.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "groundfusion_sim/scenario.h"
#include "sim_test_util.h"

#ifndef GF_SIMULATE_DATASET_BIN
#define GF_SIMULATE_DATASET_BIN "simulate_dataset"
#endif

namespace groundfusion {
namespace sim {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

int runTool(const std::string& args, std::string* output = nullptr) {
  const std::string cmd = std::string(GF_SIMULATE_DATASET_BIN) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (p && fgets(buf, sizeof(buf), p)) out += buf;
  const int status = p ? pclose(p) : -1;
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string readAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<std::string> filesUnder(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) out.push_back(fs::relative(e.path(), dir).string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::string> dataLines(const std::string& path) {
  std::vector<std::string> out;
  std::ifstream f(path);
  std::string l;
  while (std::getline(f, l)) {
    if (!l.empty() && l[0] != '#') out.push_back(l);
  }
  return out;
}

const char* kArgs = " --frames 12 --point-spacing 0.05 --occupancy-resolution 0.1 --no-progress";

TEST(DatasetWriterTest, WritesTheTumLayout) {
  TempDir tmp;
  const std::string scenario = test::configDir() + "/scenarios/frame_drops.yaml";
  const std::string out = tmp.file("ds");
  std::string log;
  ASSERT_EQ(runTool(scenario + " " + out + " --frames 40 --point-spacing 0.05 --occupancy-resolution 0.1 --no-progress", &log), 0) << log;
  EXPECT_FALSE(fs::exists(out + ".tmp"));
  for (const char* f : {"rgb.txt", "depth.txt", "groundtruth.txt", "groundtruth_base.txt", "odometry.txt",
                        "intrinsics.txt", "extrinsics.yaml", "frames.txt", "scenario.yaml", "world.yaml",
                        "world_points.ply", "world_occupancy.bt"}) {
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;
  }
  const auto rgb = dataLines(out + "/rgb.txt"), depth = dataLines(out + "/depth.txt");
  const auto gt = dataLines(out + "/groundtruth.txt"), dropped = dataLines(out + "/frames.txt");
  EXPECT_EQ(gt.size(), 40u);  // every camera instant
  EXPECT_EQ(rgb.size() + dropped.size(), 40u);
  EXPECT_EQ(rgb.size(), depth.size());
  EXPECT_GT(dropped.size(), 0u);  // 3 % random drops and runs: some in 40 frames with this seed
  // Timestamps at 30 Hz; odometry at 50 Hz.
  double t0, t1;
  std::istringstream(gt[0]) >> t0;
  std::istringstream(gt[1]) >> t1;
  EXPECT_NEAR(t1 - t0, 1.0 / 30.0, 1e-6);
  const auto odo = dataLines(out + "/odometry.txt");
  ASSERT_GT(odo.size(), 10u);
  std::istringstream(odo[0]) >> t0;
  std::istringstream(odo[1]) >> t1;
  EXPECT_NEAR(t1 - t0, 0.02, 1e-6);
  {
    std::istringstream l(odo[3]);
    double t, x, y, yaw;
    ASSERT_TRUE(static_cast<bool>(l >> t >> x >> y >> yaw));
  }
  // Depth PNG: 16 bit, 5000 per metre, values within the Kinect's range.
  std::istringstream dl(depth[0]);
  double ts;
  std::string file;
  dl >> ts >> file;
  const cv::Mat d = cv::imread(out + "/" + file, cv::IMREAD_ANYDEPTH);
  ASSERT_EQ(d.type(), CV_16UC1);
  double mn, mx;
  cv::minMaxLoc(d, &mn, &mx, nullptr, nullptr, d > 0);
  EXPECT_GE(mn, 0.5 * 5000 - 1);
  EXPECT_LE(mx, 4.5 * 5000 + 1);
  const cv::Mat c = cv::imread(out + "/" + dataLines(out + "/rgb.txt")[0].substr(dataLines(out + "/rgb.txt")[0].find(' ') + 1));
  EXPECT_EQ(c.size(), cv::Size(640, 480));
  // Intrinsics in the shared-data format; the effective scenario loads.
  const auto intr = dataLines(out + "/intrinsics.txt");
  ASSERT_EQ(intr.size(), 1u);
  EXPECT_EQ(intr[0], "640 480 525 525 319.5 239.5 5000");
  const Scenario back = loadScenario(out + "/scenario.yaml");
  EXPECT_EQ(back.name, "frame_drops");
  EXPECT_EQ(back.world.name, "small_office");
  EXPECT_NE(readAll(out + "/extrinsics.yaml").find("true_T_B_C"), std::string::npos);
  // An existing folder is refused.
  ASSERT_EQ(runTool(scenario + " " + out + kArgs, &log), 1);
  EXPECT_NE(log.find("exists"), std::string::npos) << log;
  EXPECT_EQ(runTool(scenario + " " + out + " --frames x", &log), 2);
}

TEST(DatasetWriterTest, SameSeedGivesByteIdenticalDatasets) {
  TempDir tmp;
  const std::string scenario = test::configDir() + "/scenarios/pedestrians.yaml";
  const std::string a = tmp.file("a"), b = tmp.file("b"), c = tmp.file("c");
  ASSERT_EQ(runTool(scenario + " " + a + kArgs + " --seed 5"), 0);
  ASSERT_EQ(runTool(scenario + " " + b + kArgs + " --seed 5"), 0);
  ASSERT_EQ(runTool(scenario + " " + c + kArgs + " --seed 6"), 0);
  const auto fa = filesUnder(a), fb = filesUnder(b);
  ASSERT_EQ(fa, fb);
  ASSERT_GT(fa.size(), 20u);
  for (const auto& f : fa) EXPECT_TRUE(readAll(a + "/" + f) == readAll(b + "/" + f)) << f << " differs";
  // Another seed: different noise in the images and the odometry.
  const std::string first = dataLines(a + "/rgb.txt")[0];
  const std::string img = first.substr(first.find(' ') + 1);
  EXPECT_NE(readAll(a + "/" + img), readAll(c + "/" + img));
  EXPECT_NE(readAll(a + "/odometry.txt"), readAll(c + "/odometry.txt"));
  EXPECT_EQ(readAll(a + "/world_points.ply"), readAll(c + "/world_points.ply"));  // same world
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
