// Runs the run_dataset tool (the offline runner behind the benchmarks and the
// fusion study) on a synthetic TUM-layout dataset written here: a room
// rendered along a base path, with ground truth, 50 Hz odometry, an
// extrinsic, and two dropped frames. Checks its outputs, the per-frame
// fusion columns, and its exit status and messages on bad input.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "groundfusion_core/io/trajectory_io.h"
#include "groundfusion_core/odometry/camera_odometry.h"
#include "run_tool.h"
#include "synthetic_drive.h"
#include "synthetic_scene.h"

#ifndef GF_RUN_DATASET_BIN
#error "GF_RUN_DATASET_BIN must name the run_dataset executable"
#endif

namespace groundfusion {
namespace {

namespace fs = std::filesystem;

using RunResult = test::ToolResult;

RunResult runTool(const std::string& args) { return test::runTool(GF_RUN_DATASET_BIN, args); }

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, sep)) out.push_back(field);
  return out;
}

// The number after "key": in summary.json (NaN if absent).
double jsonNumber(const std::string& json, const std::string& key) {
  const size_t k = json.find("\"" + key + "\":");
  if (k == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + k + key.size() + 3, nullptr);
}

// The drive of the system-level tests (synthetic_drive.h).
using test::basePose;
using test::extrinsic;
using test::groundTruthCamera;

constexpr int kFrames = 30;
bool dropped(int i) { return i == 12 || i == 13; }  // frame 14 comes three periods after 11

class RunDatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string templ = (fs::temp_directory_path() / "gf_run_dataset_test_XXXXXX").string();
    ASSERT_NE(mkdtemp(templ.data()), nullptr);
    dir_ = templ;
    ds_ = dir_ + "/dataset";
    fs::create_directories(ds_ + "/rgb");
    fs::create_directories(ds_ + "/depth");
    const PinholeCamera cam = test::halfKinectCamera();
    const test::SyntheticScene room = test::SyntheticScene::room();
    std::ofstream rgb_txt(ds_ + "/rgb.txt"), depth_txt(ds_ + "/depth.txt");
    rgb_txt << "# timestamp filename\n";
    depth_txt << "# timestamp filename\n";
    std::vector<StampedPose> gt;
    for (int i = 0; i < kFrames; ++i) {
      if (dropped(i)) continue;
      const double t = i / 30.0;
      const RgbdFrame f = room.render(cam, groundTruthCamera(t), t, 0.001, 0.0015, 1000 * i + 1);
      cv::Mat bgr, raw;
      cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
      f.depth.convertTo(raw, CV_16UC1, 5000.0);
      char name[64];
      std::snprintf(name, sizeof(name), "%.6f.png", t);
      ASSERT_TRUE(cv::imwrite(ds_ + "/rgb/" + name, bgr));
      ASSERT_TRUE(cv::imwrite(ds_ + "/depth/" + name, raw));
      rgb_txt << std::fixed << t << " rgb/" << name << "\n";
      depth_txt << std::fixed << t << " depth/" << name << "\n";
      gt.push_back({t, groundTruthCamera(t)});
    }
    writeTrajectoryTum(ds_ + "/groundtruth.txt", gt);
    std::ofstream(ds_ + "/intrinsics.txt")
        << "# width height fx fy cx cy depth_scale\n"
        << cam.width << " " << cam.height << " " << cam.fx << " " << cam.fy << " " << cam.cx << " "
        << cam.cy << " 5000\n";
    std::ofstream odo(ds_ + "/odometry.txt");
    odo << "# timestamp x y yaw\n";
    for (int k = 0; k * 0.02 <= kFrames / 30.0 + 0.1; ++k) {
      const SE3 T = basePose(k * 0.02);
      odo.precision(12);
      odo << k * 0.02 << " " << T.translation().x() << " " << T.translation().y() << " "
          << so3Log(T.rotation()).z() << "\n";
    }
    Extrinsic ex;
    ex.T_parent_child = extrinsic();
    ex.source = "run_dataset_test";
    extrinsic_ = dir_ + "/camera_to_base.yaml";
    writeExtrinsicYaml(extrinsic_, ex);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string dir_, ds_, extrinsic_;
};

TEST_F(RunDatasetTest, AdaptiveRunWritesItsOutputsAndCountsTheDroppedFrames) {
  const std::string out = dir_ + "/out";
  const RunResult r =
      runTool(ds_ + " " + out + " --mode adaptive --extrinsic " + extrinsic_ + " --no-progress");
  ASSERT_EQ(r.status, 0) << r.output;
  // The robot's set of maps.
  for (const char* f : {"trajectory.txt", "frames.csv", "summary.json", "map.ply", "map.bt", "map.pgm",
                        "map.yaml"}) {
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  }
  const std::vector<StampedPose> traj = readTrajectoryTum(out + "/trajectory.txt");
  ASSERT_EQ(traj.size(), static_cast<size_t>(kFrames - 2));
  // In the map frame: the odometry frame at the first frame (z up).
  EXPECT_LT(translationDistance(traj[0].T, basePose(0.0) * extrinsic()), 1e-6);
  EXPECT_LT(translationDistance(traj.back().T, basePose(traj.back().t) * extrinsic()), 0.01);
  const std::string summary = slurp(out + "/summary.json");
  EXPECT_EQ(jsonNumber(summary, "frames"), kFrames - 2) << summary;
  EXPECT_EQ(jsonNumber(summary, "tracking_failures"), 0) << summary;
  EXPECT_LT(jsonNumber(summary, "ate_rmse_m"), 0.005) << summary;

  // frames.csv: one row per frame; the frame after the gap spans three camera
  // periods and takes less odometry than the frames around it.
  std::ifstream csv(out + "/frames.csv");
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  const std::vector<std::string> header = split(line, ',');
  auto column = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : static_cast<int>(it - header.begin());
  };
  const int c_state = column("state"), c_weight = column("fusion_weight"),
            c_periods = column("fusion_interval_periods"), c_time = column("timestamp");
  ASSERT_GE(c_state, 0);
  ASSERT_GE(c_weight, 0);
  ASSERT_GE(c_periods, 0) << line;
  ASSERT_GE(c_time, 0);
  std::vector<std::vector<std::string>> rows;
  while (std::getline(csv, line)) {
    rows.push_back(split(line, ','));
    ASSERT_EQ(rows.back().size(), header.size()) << line;
  }
  ASSERT_EQ(rows.size(), static_cast<size_t>(kFrames - 2));
  const size_t after_gap = 12;  // frames 0-11, then frame 14
  EXPECT_NEAR(std::stod(rows[after_gap][c_time]), 14 / 30.0, 1e-5);
  EXPECT_EQ(std::stod(rows[after_gap][c_periods]), 3.0);
  EXPECT_EQ(std::stod(rows[after_gap - 1][c_periods]), 1.0);
  EXPECT_EQ(std::stod(rows[after_gap + 1][c_periods]), 1.0);
  EXPECT_LT(std::stod(rows[after_gap][c_weight]), std::stod(rows[after_gap - 1][c_weight]));
  for (const auto& row : rows) EXPECT_EQ(row[c_state], "tracking");
}

TEST_F(RunDatasetTest, VisualRunWithoutModeNeedsNoOdometry) {
  fs::remove(ds_ + "/odometry.txt");
  const std::string out = dir_ + "/out";
  const RunResult r = runTool(ds_ + " " + out + " --no-progress --max-frames 10");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(readTrajectoryTum(out + "/trajectory.txt").size(), 10u);
  // No extrinsic (none given, none in the dataset): the map frame is the
  // first camera's, which has no up direction for a grid.
  EXPECT_TRUE(fs::exists(out + "/map.bt"));
  EXPECT_FALSE(fs::exists(out + "/map.pgm"));
  EXPECT_NE(r.output.find("no grid"), std::string::npos) << r.output;
  // A fused mode without odometry.txt is refused by name.
  const RunResult fused = runTool(ds_ + " " + dir_ + "/out2 --mode fixed --extrinsic " + extrinsic_);
  EXPECT_EQ(fused.status, 1) << fused.output;
  EXPECT_NE(fused.output.find("needs odometry.txt"), std::string::npos) << fused.output;
}

// Bad images mid-sequence (garbage, empty, truncated, 8-bit depth, wrong
// size): each frame is skipped, named on stderr and in frames.csv, and the run
// goes on to write its maps (fault: the first bad image stopped the run, lost
// every frame before it and left an empty folder). --strict stops at the first.
TEST_F(RunDatasetTest, BadImagesAreSkippedAndNamedAndTheRunGoesOn) {
  auto name = [](int i) {
    char n[64];
    std::snprintf(n, sizeof(n), "%.6f.png", i / 30.0);
    return std::string(n);
  };
  std::ofstream(ds_ + "/rgb/" + name(5), std::ios::trunc) << "this is not a PNG";
  std::ofstream(ds_ + "/depth/" + name(8), std::ios::trunc);  // empty
  {
    const std::string png = slurp(ds_ + "/rgb/" + name(10));
    std::ofstream(ds_ + "/rgb/" + name(10), std::ios::trunc | std::ios::binary) << png.substr(0, png.size() / 3);
  }
  ASSERT_TRUE(cv::imwrite(ds_ + "/depth/" + name(16), cv::Mat(240, 320, CV_8UC1, cv::Scalar(100))));
  ASSERT_TRUE(cv::imwrite(ds_ + "/rgb/" + name(20), cv::Mat(120, 160, CV_8UC3, cv::Scalar(1, 2, 3))));
  const std::string out = dir_ + "/out";
  RunResult r = runTool(ds_ + " " + out + " --extrinsic " + extrinsic_ + " --no-progress");
  EXPECT_EQ(r.status, 0) << r.output;
  for (int i : {5, 8, 10, 16, 20}) EXPECT_NE(r.output.find(name(i)), std::string::npos) << i << ": " << r.output;
  const std::string csv = slurp(out + "/frames.csv");
  std::map<std::string, int> statuses;
  std::stringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  int rows = 0;
  while (std::getline(lines, line)) {
    ++rows;
    ++statuses[split(line, ',')[2]];
  }
  EXPECT_EQ(rows, kFrames - 2);
  EXPECT_EQ(statuses["invalid_colour"], 2) << csv;  // garbage, truncated
  EXPECT_EQ(statuses["invalid_depth"], 2) << csv;   // empty, 8-bit
  EXPECT_EQ(statuses["size_mismatch"], 1) << csv;
  EXPECT_EQ(statuses["ok"], kFrames - 2 - 5) << csv;
  EXPECT_TRUE(fs::exists(out + "/map.ply"));
  EXPECT_TRUE(fs::exists(out + "/trajectory.txt"));
  EXPECT_EQ(jsonNumber(slurp(out + "/summary.json"), "unreadable_frames"), 5.0);
  // --strict: the first bad image stops the run, exit 1, no output folder.
  const std::string strict_out = dir_ + "/strict";
  r = runTool(ds_ + " " + strict_out + " --extrinsic " + extrinsic_ + " --no-progress --strict");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find(name(5)), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(strict_out + "/map.ply"));
}

// A camera with lens distortion (k1 = 0.2, in intrinsics.txt): --undistort
// rectifies the images (and says so, in the output and summary.json); without
// it the run says the distortion is not applied.
TEST_F(RunDatasetTest, UndistortRectifiesWithTheIntrinsicsDistortion) {
  const PinholeCamera cam = test::halfKinectCamera();
  const LensDistortion k1{"plumb_bob", {0.2, 0.0, 0.0, 0.0, 0.0}};
  const test::SyntheticScene room = test::SyntheticScene::room();
  constexpr int kUsed = 10;
  for (int i = 0; i < kUsed; ++i) {
    const double t = i / 30.0;
    const RgbdFrame f = room.renderDistorted(cam, k1, groundTruthCamera(t), t);
    cv::Mat bgr, raw;
    cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
    f.depth.convertTo(raw, CV_16UC1, 5000.0);
    char name[64];
    std::snprintf(name, sizeof(name), "%.6f.png", t);
    ASSERT_TRUE(cv::imwrite(ds_ + "/rgb/" + name, bgr));
    ASSERT_TRUE(cv::imwrite(ds_ + "/depth/" + name, raw));
  }
  std::ofstream(ds_ + "/intrinsics.txt", std::ios::trunc)
      << "# width height fx fy cx cy depth_scale k1 k2 p1 p2 k3\n"
      << cam.width << " " << cam.height << " " << cam.fx << " " << cam.fy << " " << cam.cx << " "
      << cam.cy << " 5000 0.2 0 0 0 0\n";
  const std::string args = " --no-progress --max-frames " + std::to_string(kUsed) + " --no-ply --no-octomap";
  const RunResult fixed = runTool(ds_ + " " + dir_ + "/fixed" + args + " --undistort");
  ASSERT_EQ(fixed.status, 0) << fixed.output;
  EXPECT_NE(fixed.output.find("images rectified (plumb_bob [0.2, 0, 0, 0, 0])"), std::string::npos)
      << fixed.output;
  EXPECT_NE(slurp(dir_ + "/fixed/summary.json").find("\"undistorted\": true"), std::string::npos);
  const RunResult as_is = runTool(ds_ + " " + dir_ + "/as_is" + args);
  ASSERT_EQ(as_is.status, 0) << as_is.output;
  EXPECT_NE(as_is.output.find("lists a lens distortion, not applied"), std::string::npos) << as_is.output;
  const double ate_fixed = jsonNumber(slurp(dir_ + "/fixed/summary.json"), "ate_rmse_m");
  const double ate_as_is = jsonNumber(slurp(dir_ + "/as_is/summary.json"), "ate_rmse_m");
  // Measured 0.8 mm rectified, 1.2 mm as it is: frame-to-model tracking of
  // distorted frames is consistent with itself over a short drive (the
  // single-frame comparison is undistorter_test's).
  std::printf("k1 = 0.2, %d frames: ATE %.2f mm rectified, %.2f mm as it is\n", kUsed, 1e3 * ate_fixed,
              1e3 * ate_as_is);
  EXPECT_LT(ate_fixed, 0.002);
  // A coefficient count that is no model: refused by name.
  std::ofstream(ds_ + "/intrinsics.txt", std::ios::trunc)
      << cam.width << " " << cam.height << " " << cam.fx << " " << cam.fy << " " << cam.cx << " "
      << cam.cy << " 5000 0.2 0 0\n";
  const RunResult three = runTool(ds_ + " " + dir_ + "/three" + args + " --undistort");
  EXPECT_EQ(three.status, 1) << three.output;
  EXPECT_NE(three.output.find("3 distortion coefficients"), std::string::npos) << three.output;
}

TEST_F(RunDatasetTest, BadInputIsNamedAndLeavesNoOutputFolder) {
  const std::string out = dir_ + "/out";
  // A contradictory fusion parameter: exit 1, the key named, nothing created.
  const std::string bad = dir_ + "/bad_fusion.yaml";
  std::ofstream(bad) << "fusion:\n  interval_power: 9\n";
  RunResult r = runTool(ds_ + " " + out + " --mode adaptive --extrinsic " + extrinsic_ +
                        " --fusion-config " + bad);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("interval_power"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out)) << "an output folder was left behind";
  // A missing extrinsic: named.
  r = runTool(ds_ + " " + out + " --mode adaptive --extrinsic " + dir_ + "/nope.yaml");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("nope.yaml"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  // A dataset that is not one.
  r = runTool(dir_ + "/no_such_dataset " + out);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("no_such_dataset"), std::string::npos) << r.output;
  // Usage errors: exit 2.
  r = runTool(ds_ + " " + out + " --track-only two");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--track-only expects a non-negative integer, got 'two'"), std::string::npos)
      << r.output;
  r = runTool(ds_ + " " + out + " --mode sideways");
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("sideways"), std::string::npos) << r.output;
  r = runTool(ds_);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace groundfusion
