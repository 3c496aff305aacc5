// plan_pattern_scenario: a pattern planned over a world's free space becomes
// a scenario that the simulator reads, drives inside the free space, and an
// area that cannot hold the pattern or a bad argument is refused by name.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "groundfusion_core/motion/pattern_planner.h"
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/simulator.h"
#include "sim_test_util.h"

#ifndef GF_PLAN_PATTERN_BIN
#define GF_PLAN_PATTERN_BIN "plan_pattern_scenario"
#endif

namespace groundfusion {
namespace sim {
namespace {

using test::TempDir;

int runTool(const std::string& args, std::string* output) {
  const std::string cmd = std::string(GF_PLAN_PATTERN_BIN) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (p && fgets(buf, sizeof(buf), p)) out += buf;
  const int status = p ? pclose(p) : -1;
  *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string readAll(const std::string& path) {
  std::ifstream f(path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

const std::string kScenario = std::string(GF_SIM_CONFIG_DIR) + "/scenarios/long_office.yaml";
// The aisle west of the first column: 3.5 x 3.9 m between the partitions.
const std::string kArea = "--area 1.0 3.05 4.5 6.95 --start 1.6 4.0 0";

TEST(PlanPatternScenario, Pattern2BecomesAScenarioThatStaysInTheFreeSpace) {
  TempDir dir;
  const std::string out = dir.path() + "/p2.yaml", plan = dir.path() + "/p2.json";
  std::string log;
  ASSERT_EQ(runTool(kScenario + " " + out + " --pattern 2 " + kArea +
                        " --loop-length 2.0 --loop-width 2.0 --overlap 0.3 --seed 7 --camera-rate 15"
                        " --feedback ground_truth --plan-json " + plan + " --grid-pgm " + dir.path() + "/g.pgm",
                    &log),
            0)
      << log;
  const Scenario sc = loadScenario(out);
  EXPECT_EQ(sc.seed, 7u);
  EXPECT_DOUBLE_EQ(sc.camera.rate_hz, 15.0);
  EXPECT_EQ(sc.drive.feedback, "ground_truth");
  EXPECT_NEAR(sc.robot.start_x_m, 1.6, 1e-9);
  ASSERT_GE(sc.drive.segments.size(), 8u);  // at least one loop: 4 sides and 4 quarter turns
  const std::string json = readAll(plan);
  EXPECT_NE(json.find("\"pattern\": 2"), std::string::npos) << json;
  EXPECT_NE(json.find("\"waypoints_m\""), std::string::npos);
  // Driven in the simulator (true-pose feedback), the base never touches the
  // world: the bumper stays up and it reaches the plan's end near where the
  // plan says.
  Simulator sim(sc);
  bool bumped = false;
  for (int k = 0; k < 50 * 600 && !sim.scriptFinished(); ++k) {  // 50 Hz, at most 10 min
    const std::pair<double, double> cmd = sim.scriptedCommand();
    sim.setVelocityCommand(cmd.first, cmd.second);
    sim.step(0.02);
    bumped = bumped || sim.bumperPressed();
  }
  EXPECT_TRUE(sim.scriptFinished());
  EXPECT_FALSE(bumped);
  const DrivePose2 start{sc.robot.start_x_m, sc.robot.start_y_m, sc.robot.start_yaw_rad};
  const DrivePose2 end = chainSegments(sc.drive.segments, start).back();
  const Eigen::Vector3d p = sim.groundTruthBasePose().translation();
  EXPECT_LT(std::hypot(p.x() - end.x, p.y() - end.y), 0.05) << p.transpose();
}

TEST(PlanPatternScenario, AnAreaThatCannotHoldThePatternIsRefusedWithTheReason) {
  TempDir dir;
  std::string log;
  // Loops larger than the aisle.
  EXPECT_EQ(runTool(kScenario + " " + dir.path() + "/x.yaml --pattern 2 " + kArea +
                        " --loop-length 6.0 --loop-width 5.0",
                    &log),
            1);
  EXPECT_NE(log.find("does not fit"), std::string::npos) << log;
  EXPECT_FALSE(std::ifstream(dir.path() + "/x.yaml").good()) << "no scenario is written for a refused plan";
  // A start inside a column.
  EXPECT_EQ(runTool(kScenario + " " + dir.path() + "/x.yaml --pattern 1 --area 1.0 3.05 8.0 6.95 --start 5.0 5.0 0",
                    &log),
            1);
  EXPECT_NE(log.find("start pose"), std::string::npos) << log;
}

TEST(PlanPatternScenario, BadArgumentsAreNamed) {
  TempDir dir;
  std::string log;
  const std::string out = dir.path() + "/x.yaml";
  EXPECT_EQ(runTool(kScenario + " " + out + " --pattern 3 " + kArea, &log), 2);
  EXPECT_NE(log.find("--pattern"), std::string::npos) << log;
  EXPECT_EQ(runTool(kScenario + " " + out + " --pattern 1 --area 4 3 1 6", &log), 2);
  EXPECT_NE(log.find("--area"), std::string::npos) << log;
  EXPECT_EQ(runTool(kScenario + " " + out + " --pattern 1", &log), 2);
  EXPECT_NE(log.find("--area"), std::string::npos) << log;
  EXPECT_EQ(runTool(kScenario + " " + out + " --pattern 1 " + kArea + " --feedback gps", &log), 2);
  EXPECT_NE(log.find("--feedback"), std::string::npos) << log;
  EXPECT_EQ(runTool(dir.path() + "/missing.yaml " + out + " --pattern 1 " + kArea, &log), 1);
  EXPECT_NE(log.find("missing.yaml"), std::string::npos) << log;
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
