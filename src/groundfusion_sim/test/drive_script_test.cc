// Scripted drive: closed-loop segments reach their goals, loops close, waits
// wait, and the control law corrects towards the plan.
#include "groundfusion_sim/drive_script.h"

#include <gtest/gtest.h>

#include <cmath>

#include "groundfusion_sim/simulator.h"
#include "sim_test_util.h"

namespace groundfusion {
namespace sim {
namespace {

using test::TempDir;

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// Runs a scenario's script to the end (commands at 50 Hz); returns the time.
double runScript(Simulator* sim, double max_s = 200.0) {
  while (!sim->scriptFinished() && sim->timeS() < max_s) {
    const auto cmd = sim->scriptedCommand();
    sim->setVelocityCommand(cmd.first, cmd.second);
    sim->step(0.02);
  }
  sim->setVelocityCommand(0.0, 0.0);
  sim->step(1.0);
  return sim->timeS();
}

Scenario scenarioWith(const TempDir& tmp, const std::string& drive, double x = 1.5, double y = 1.0,
                      double yaw_deg = 0.0) {
  tmp.write("worlds/w.yaml", test::simpleWorldYaml());
  return loadScenario(
      tmp.write("scenarios/s.yaml", test::simpleScenarioYaml("w.yaml", x, y, yaw_deg, drive)));
}

TEST(DriveScriptTest, SquareLoopClosesOnGroundTruth) {
  TempDir tmp;
  const Scenario sc = scenarioWith(tmp,
                                   "drive:\n  feedback: ground_truth\n  segments:\n"
                                   "    - forward: 2.0\n    - turn: 90 deg\n"
                                   "    - forward: 2.0\n    - turn: 90 deg\n"
                                   "    - forward: 2.0\n    - turn: 90 deg\n"
                                   "    - forward: 2.0\n    - turn: 90 deg\n");
  Simulator sim(sc);
  const SE3 start = sim.groundTruthBasePose();
  const double t = runScript(&sim);
  EXPECT_TRUE(sim.scriptFinished());
  // 8 m at 0.2 m/s and 4 x 90 deg at 0.4 rad/s, plus ramps: ~56 s.
  EXPECT_GT(t, 55.0);
  EXPECT_LT(t, 75.0);
  EXPECT_LT(translationDistance(start, sim.groundTruthBasePose()), 0.03);
  EXPECT_LT(rotationDistance(start, sim.groundTruthBasePose()), 1.0 * M_PI / 180.0);
}

TEST(DriveScriptTest, OdometryFeedbackFollowsOdometry) {
  // With a gyro bias the robot follows its odometry, so the truth drifts.
  TempDir tmp;
  const Scenario sc = scenarioWith(tmp,
                                   "odometry: {gyro_bias_radps: 0.005}\n"
                                   "drive:\n  feedback: odometry\n  segments:\n"
                                   "    - forward: 2.0\n    - turn: 180 deg\n    - forward: 2.0\n");
  Simulator sim(sc);
  runScript(&sim);
  const OdometryReading o = sim.odometry();
  EXPECT_NEAR(o.x_m, 0.0, 0.03);  // back at the odom origin by its own account
  EXPECT_NEAR(o.y_m, 0.0, 0.03);
  EXPECT_NEAR(wrap(o.yaw_rad - M_PI), 0.0, 1.0 * M_PI / 180.0);
  // The true heading lags by the integrated bias (~0.005 rad/s x ~30 s).
  EXPECT_GT(std::abs(wrap(sim.groundTruthBasePose().log()[5] - M_PI)), 0.05);
}

TEST(DriveScriptTest, ArcWaitAndGoto) {
  TempDir tmp;
  const Scenario sc = scenarioWith(tmp,
                                   "drive:\n  feedback: ground_truth\n  segments:\n"
                                   "    - wait: 2 s\n"
                                   "    - {arc: {radius_m: 1.0, angle_deg: 90}}\n"
                                   "    - goto: [1.5, 1.0]\n",
                                   1.5, 1.0, 0.0);
  Simulator sim(sc);
  for (int i = 0; i < 95; ++i) {  // 1.9 s: still waiting
    const auto cmd = sim.scriptedCommand();
    EXPECT_EQ(cmd.first, 0.0);
    EXPECT_EQ(cmd.second, 0.0);
    sim.step(0.02);
  }
  // Run until the arc is done: it ends at (2.5, 2.0) heading +90 deg.
  while (sim.scriptSegmentIndex() < 2 && sim.timeS() < 60) {
    const auto cmd = sim.scriptedCommand();
    sim.setVelocityCommand(cmd.first, cmd.second);
    sim.step(0.02);
  }
  const SE3 T = sim.groundTruthBasePose();
  EXPECT_NEAR(T.translation().x(), 2.5, 0.05);
  EXPECT_NEAR(T.translation().y(), 2.0, 0.05);
  runScript(&sim);
  EXPECT_NEAR(sim.groundTruthBasePose().translation().x(), 1.5, 0.03);
  EXPECT_NEAR(sim.groundTruthBasePose().translation().y(), 1.0, 0.03);
}

TEST(DriveScriptTest, CorrectsTowardsThePlannedLine) {
  DriveConfig d;
  DriveSegment s;
  s.type = DriveSegment::Type::kForward;
  s.distance_m = 3.0;
  d.segments = {s};
  RobotConfig rc;
  DriveScript script(d, rc, DriveScript::Pose2());
  DriveScript::Pose2 left;
  left.x = 1.0;
  left.y = 0.2;  // left of the line y = 0
  const auto cmd = script.command(0.0, left);
  EXPECT_GT(cmd.first, 0.0);
  EXPECT_LT(cmd.second, 0.0);  // turn right, towards the line
  DriveScript::Pose2 past;
  past.x = 3.1;
  script.command(1.0, past);
  EXPECT_TRUE(script.finished());
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
