// Runs the evaluate_trajectory tool on synthetic files and checks its output
// and exit status.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "groundfusion_core/io/trajectory_io.h"
#include "run_tool.h"

#ifndef GF_EVALUATE_TRAJECTORY_BIN
#error "GF_EVALUATE_TRAJECTORY_BIN must name the evaluate_trajectory executable"
#endif

namespace groundfusion {
namespace {

namespace fs = std::filesystem;

using RunResult = test::ToolResult;

RunResult run(const std::string& args) { return test::runTool(GF_EVALUATE_TRAJECTORY_BIN, args); }

class EvaluateTrajectoryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string templ = (fs::temp_directory_path() / "gf_evaluate_trajectory_test_XXXXXX").string();
    ASSERT_NE(mkdtemp(templ.data()), nullptr);
    dir_ = templ;
    std::vector<StampedPose> gt, est;
    for (int i = 0; i < 50; ++i) {
      const double a = 0.1 * i;
      const SE3 T(so3Exp(Eigen::Vector3d(0.0, 0.1, a)),
                  Eigen::Vector3d(std::cos(a), std::sin(a), 0.01 * i));
      gt.push_back({1000.0 + i / 30.0, T});
      // 2 ms later, moved by (0.03, -0.04, 0.12): |t| = 0.13 m.
      est.push_back(
          {1000.002 + i / 30.0, SE3::fromTranslation(Eigen::Vector3d(0.03, -0.04, 0.12)) * T});
    }
    gt_ = (fs::path(dir_) / "gt.txt").string();
    est_ = (fs::path(dir_) / "est.txt").string();
    writeTrajectoryTum(gt_, gt);
    writeTrajectoryTum(est_, est);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string dir_, gt_, est_;
};

TEST_F(EvaluateTrajectoryTest, PrintsAteAndRpe) {
  const RunResult aligned = run(gt_ + " " + est_);
  ASSERT_EQ(aligned.status, 0) << aligned.output;
  EXPECT_NE(aligned.output.find("associated  50 poses"), std::string::npos) << aligned.output;
  // Zero up to the 9 significant digits of the files.
  EXPECT_NE(aligned.output.find("ATE translation      [m]     rmse 0.00000000"), std::string::npos)
      << aligned.output;
  EXPECT_NE(aligned.output.find("RPE pairs            49 (delta 1 frames"), std::string::npos)
      << aligned.output;

  const RunResult raw = run(gt_ + " " + est_ + " --no-align --rpe-delta 5");
  ASSERT_EQ(raw.status, 0) << raw.output;
  // Within the printed precision (the poses were written with %.9g).
  EXPECT_NE(raw.output.find("ATE translation      [m]     rmse 0.130000000  mean 0.130000000"),
            std::string::npos)
      << raw.output;
  EXPECT_NE(raw.output.find("ATE translation      [cm]    rmse 13.0000"), std::string::npos)
      << raw.output;
  EXPECT_NE(raw.output.find("RPE pairs            9 (delta 5 frames"), std::string::npos)
      << raw.output;

  const std::string aligned_path = (fs::path(dir_) / "aligned.txt").string();
  const RunResult saved = run(gt_ + " " + est_ + " --sim3 --save-aligned " + aligned_path);
  ASSERT_EQ(saved.status, 0) << saved.output;
  EXPECT_NE(saved.output.find("alignment   sim3: scale 1"), std::string::npos) << saved.output;
  const std::vector<StampedPose> back = readTrajectoryTum(aligned_path);
  const std::vector<StampedPose> gt = readTrajectoryTum(gt_);
  ASSERT_EQ(back.size(), 50u);
  EXPECT_LT(translationDistance(back[10].T, gt[10].T), 1e-7);
}

TEST_F(EvaluateTrajectoryTest, TimestampsTooFarApartFail) {
  const RunResult r = run(gt_ + " " + est_ + " --max-dt 0.001");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("no pose of " + est_ + " is within 0.001 s"), std::string::npos)
      << r.output;
  EXPECT_EQ(run(gt_ + " " + est_ + " --max-dt 0.001 --offset -0.002").status, 0);
}

TEST_F(EvaluateTrajectoryTest, BadFilesAndArgumentsGiveClearErrors) {
  const std::string bad = (fs::path(dir_) / "bad.txt").string();
  std::ofstream(bad) << "# t x y z qx qy qz qw\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 1\n";
  RunResult r = run(gt_ + " " + bad);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find(bad + ":3: expected 8 fields"), std::string::npos) << r.output;

  r = run(gt_ + " " + (fs::path(dir_) / "missing.txt").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("missing.txt: cannot open"), std::string::npos) << r.output;

  r = run(gt_);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("expected 2 trajectory files"), std::string::npos) << r.output;
  r = run(gt_ + " " + est_ + " --rpe-unit parsecs");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("unknown RPE delta unit 'parsecs'"), std::string::npos) << r.output;
  r = run(gt_ + " " + est_ + " --max-dt abc");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("--max-dt expects a number, got 'abc'"), std::string::npos) << r.output;
  EXPECT_EQ(run(gt_ + " " + est_ + " --no-align --sim3").status, 2);
  EXPECT_EQ(run(gt_ + " " + est_ + " --rpe-delta 2.5").status, 2);
  EXPECT_EQ(run(gt_ + " " + est_ + " --bogus").status, 2);
  // An RPE delta longer than the trajectory is a data error, not a crash.
  r = run(gt_ + " " + est_ + " --rpe-delta 100");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("gives no pose pair among 50 poses"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace groundfusion
