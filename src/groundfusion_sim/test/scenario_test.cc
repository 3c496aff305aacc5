// Scenarios: every shipped scenario loads and runs; malformed files give
// errors naming the file, the key and what was expected; the effective
// scenario written by scenarioToYaml() loads back to the same scenario.
#include "groundfusion_sim/scenario.h"

#include <gtest/gtest.h>

#include <cmath>

#include "groundfusion_sim/simulator.h"
#include "sim_test_util.h"

namespace groundfusion {
namespace sim {
namespace {

using test::TempDir;

TEST(ScenarioTest, LoadsAndStartsEveryShippedScenario) {
  const auto files = test::yamlFilesIn(test::configDir() + "/scenarios");
  const std::vector<std::string> required = {"office_loop", "corridor_out_of_range", "pedestrians",
                                             "frame_drops", "empty_hall", "low_texture",
                                             "long_office", "fast_turns"};
  for (const auto& r : required) {
    bool found = false;
    for (const auto& f : files) found |= f.find("/" + r + ".yaml") != std::string::npos;
    EXPECT_TRUE(found) << "missing shipped scenario " << r;
  }
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    const Scenario sc = loadScenario(f);
    EXPECT_FALSE(sc.name.empty());
    EXPECT_FALSE(sc.drive.segments.empty());
    EXPECT_DOUBLE_EQ(sc.camera.rate_hz, 30.0);
    EXPECT_DOUBLE_EQ(sc.odometry.rate_hz, 50.0);
    Simulator sim(sc);  // throws if the start pose is inside an obstacle
    for (int i = 0; i < 50; ++i) {
      const auto cmd = sim.scriptedCommand();
      sim.setVelocityCommand(cmd.first, cmd.second);
      sim.step(0.02);
    }
    EXPECT_NEAR(sim.timeS(), 1.0, 1e-9);
    EXPECT_FALSE(sim.bumperPressed());
  }
}

TEST(ScenarioTest, EveryShippedDriveFinishesWithoutCollision) {
  for (const auto& f : test::yamlFilesIn(test::configDir() + "/scenarios")) {
    SCOPED_TRACE(f);
    const Scenario sc = loadScenario(f);
    Simulator sim(sc);
    bool bumped = false;
    while (!sim.scriptFinished() && sim.timeS() < 400.0) {
      const auto cmd = sim.scriptedCommand();
      sim.setVelocityCommand(cmd.first, cmd.second);
      sim.step(1.0 / sc.odometry.rate_hz);
      bumped |= sim.bumperPressed();
    }
    EXPECT_TRUE(sim.scriptFinished()) << "script not finished after " << sim.timeS() << " s";
    EXPECT_FALSE(bumped);
    // Duration of the shipped runs: between 15 s and 6 min (the longest,
    // long_office_laps, drives long_office's loop three times in 5.5 min).
    EXPECT_GT(sim.timeS(), 15.0);
    EXPECT_LT(sim.timeS(), 360.0);
    std::printf("%-28s script finished at %6.1f s\n", sc.name.c_str(), sim.timeS());
  }
}

TEST(ScenarioTest, ParsesSegmentsWithUnits) {
  TempDir tmp;
  tmp.write("worlds/w.yaml", test::simpleWorldYaml());
  const std::string path = tmp.write(
      "scenarios/s.yaml",
      test::simpleScenarioYaml("w.yaml", 1.0, 1.0, 0.0,
                               "drive:\n  segments:\n"
                               "    - forward: 150 cm\n"
                               "    - {turn: -0.5 rad, speed_radps: 0.8}\n"
                               "    - {arc: {radius_m: 1.0, angle_deg: 90}, speed_mps: 0.3}\n"
                               "    - wait: 2 s\n"
                               "    - goto: [2.0, 3.0]\n"
                               "  waypoints: [[1.0, 1.0]]\n"));
  const Scenario sc = loadScenario(path);
  EXPECT_EQ(sc.world.name, "test_room");
  ASSERT_EQ(sc.drive.segments.size(), 6u);
  EXPECT_NEAR(sc.drive.segments[0].distance_m, 1.5, 1e-12);
  EXPECT_NEAR(sc.drive.segments[1].angle_rad, -0.5, 1e-12);
  EXPECT_NEAR(sc.drive.segments[1].speed, 0.8, 1e-12);
  EXPECT_NEAR(sc.drive.segments[2].angle_rad, M_PI / 2, 1e-12);
  EXPECT_NEAR(sc.drive.segments[2].speed, 0.3, 1e-12);
  EXPECT_NEAR(sc.drive.segments[3].duration_s, 2.0, 1e-12);
  EXPECT_EQ(sc.drive.segments[4].type, DriveSegment::Type::kGoto);
  EXPECT_EQ(sc.drive.segments[5].type, DriveSegment::Type::kGoto);
}

TEST(ScenarioTest, WorldMayBeNamedWithoutExtension) {
  TempDir tmp;
  tmp.write("worlds/w.yaml", test::simpleWorldYaml());
  const std::string path = tmp.write("scenarios/s.yaml", test::simpleScenarioYaml("w", 1.0, 1.0, 0.0, "duration_s: 5\n"));
  const Scenario sc = loadScenario(path);
  EXPECT_EQ(sc.world.name, "test_room");
  EXPECT_EQ(sc.world_path.substr(sc.world_path.size() - 6), "w.yaml");
}

struct BadCase {
  const char* name;
  std::string yaml;
  const char* key;
  const char* expected;
};

TEST(ScenarioTest, MalformedFilesNameFileKeyAndExpectation) {
  TempDir tmp;
  tmp.write("worlds/w.yaml", test::simpleWorldYaml());
  const std::string base = test::simpleScenarioYaml("w.yaml", 1.0, 1.0, 0.0);
  const std::string drive = "drive:\n  segments:\n    - forward: 1.0\n";
  const std::vector<BadCase> cases = {
      {"missing_world", "name: s\n" + drive, "world", "a string (required key is missing)"},
      {"unknown_world", "name: s\nworld: nowhere.yaml\n" + drive, "world", "an existing world file"},
      {"no_duration_no_script", base, "duration_s", "a positive duration"},
      {"negative_duration", base + "duration_s: -3\n", "duration_s", "a number >= 0"},
      {"wrong_type", base + drive + "camera:\n  fx: fast\n", "camera.fx", "a number"},
      {"unknown_segment", base + "drive:\n  segments:\n    - jump: 1.0\n", "drive.segments[0]",
       "exactly one of forward, turn, arc, wait, goto"},
      {"bad_unit", base + "drive:\n  segments:\n    - forward: 2 furlongs\n", "drive.segments[0].forward",
       "unit m, cm, mm"},
      {"too_fast", base + "drive:\n  segments:\n    - {forward: 1.0, speed_mps: 2.0}\n",
       "drive.segments[0].speed", "a speed within the robot's limit"},
      {"bad_probability", base + drive + "frame_drops:\n  probability: 1.5\n", "frame_drops.probability",
       "a number in [0, 1]"},
      {"bad_feedback", base + "drive:\n  feedback: gps\n  segments:\n    - forward: 1.0\n", "drive.feedback",
       "one of odometry, ground_truth"},
      {"misspelt_key", base + drive + "odometry:\n  gyro_bias: 0.1\n", "odometry.gyro_bias", "a known key"},
      {"bad_seed", test::simpleScenarioYaml("w.yaml", 1.0, 1.0, 0.0).replace(
                       test::simpleScenarioYaml("w.yaml", 1.0, 1.0, 0.0).find("seed: 7"), 7, "seed: -4") + drive,
       "seed", "a non-negative integer"},
      {"bad_range", base + drive + "depth_noise:\n  min_range_m: 5.0\n", "depth_noise.max_range_m",
       "max_range_m > min_range_m"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = tmp.write(std::string("scenarios/") + c.name + ".yaml", c.yaml);
    try {
      loadScenario(path);
      ADD_FAILURE() << "no error for " << c.name;
    } catch (const ConfigError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(path), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.key), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.expected), std::string::npos) << msg;
    }
  }
}

TEST(ScenarioTest, StartInsideAnObstacleIsRejected) {
  TempDir tmp;
  tmp.write("worlds/w.yaml",
            test::simpleWorldYaml("boxes:\n  - {position_m: [2, 2], size_m: [1, 1, 1], material: grey}\n"));
  const std::string path = tmp.write(
      "scenarios/s.yaml", test::simpleScenarioYaml("w.yaml", 2.1, 2.0, 0.0, "duration_s: 1\n"));
  const Scenario sc = loadScenario(path);
  try {
    Simulator sim(sc);
    ADD_FAILURE() << "start inside a box accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("robot.start"), std::string::npos) << e.what();
  }
}

TEST(ScenarioTest, BaseFaultsAreParsedCheckedAndRoundTrip) {
  TempDir tmp;
  tmp.write("world.yaml", test::simpleWorldYaml());
  const std::string faults =
      "duration_s: 10\n"
      "base_faults:\n"
      "  - {type: lift, start_s: 5.0, duration_s: 2.0, carry: {dx_m: -0.5, dyaw_deg: 20}}\n"
      "  - {type: stuck, start_s: 1.0, duration_s: 2.0}\n"
      "  - {type: slip, start_s: 3.0, duration_s: 1.0, factor: 1.4}\n"
      "  - {type: gyro_bias_step, start_s: 2.0, bias_radps: 0.01}\n"
      "  - {type: bump, start_s: 8.0, duration_s: 0.1, rate_radps: 3.0}\n";
  const Scenario a = loadScenario(tmp.write("a.yaml", test::simpleScenarioYaml("world.yaml", 2, 2, 0, faults)));
  ASSERT_EQ(a.base_faults.size(), 5u);
  EXPECT_EQ(a.base_faults[0].type, BaseFault::Type::kStuck);  // in time order
  EXPECT_EQ(a.base_faults[3].type, BaseFault::Type::kLift);
  EXPECT_NEAR(a.base_faults[3].dyaw_rad, 20 * M_PI / 180, 1e-12);
  EXPECT_TRUE(a.base_faults[3].cover_camera);
  const std::string text = scenarioToYaml(a, "world.yaml");
  EXPECT_EQ(scenarioToYaml(loadScenario(tmp.write("b.yaml", text)), "world.yaml"), text);
  auto error = [&](const std::string& yaml) {
    try {
      loadScenario(tmp.write("bad.yaml", test::simpleScenarioYaml("world.yaml", 2, 2, 0, "duration_s: 10\n" + yaml)));
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(error("base_faults:\n  - {type: wobble, start_s: 1}\n").find("type"), std::string::npos);
  EXPECT_NE(error("base_faults:\n  - {start_s: 1}\n").find("type"), std::string::npos);
  EXPECT_NE(error("base_faults:\n  - {type: stuck, start_s: 1, duration_s: -2}\n").find("duration_s"),
            std::string::npos);
  EXPECT_NE(error("base_faults:\n  - {type: stuck, start_s: 1, factor: 2}\n").find("factor"), std::string::npos);
  const std::string overlap = error(
      "base_faults:\n  - {type: stuck, start_s: 1, duration_s: 2}\n  - {type: lift, start_s: 2, duration_s: 2}\n");
  EXPECT_NE(overlap.find("overlap"), std::string::npos) << overlap;
}

TEST(ScenarioTest, ACoveredCameraSeesNothingWhileTheBaseIsCarried) {
  TempDir tmp;
  tmp.write("world.yaml", test::simpleWorldYaml());
  Simulator sim(loadScenario(tmp.write(
      "a.yaml", test::simpleScenarioYaml("world.yaml", 2, 2, 0,
                                         "duration_s: 5\ncamera: {width: 160, height: 120, fx: 130, fy: 130, "
                                         "cx: 79.5, cy: 59.5}\nbase_faults:\n"
                                         "  - {type: lift, start_s: 1.0, duration_s: 1.0, carry: {dx_m: 0.3}}\n"))));
  EXPECT_GT(cv::countNonZero(sim.renderFrame().depth_m), 0);
  sim.step(1.5);
  const RenderedFrame covered = sim.renderFrame();
  EXPECT_EQ(cv::countNonZero(covered.depth_m), 0);
  EXPECT_LT(cv::mean(covered.rgb)[0], 20.0);
  sim.step(1.0);
  EXPECT_GT(cv::countNonZero(sim.renderFrame().depth_m), 0);
  EXPECT_NEAR(sim.groundTruthBasePose().translation().x(), 2.3, 1e-6);
}

TEST(ScenarioTest, EffectiveScenarioRoundTrips) {
  TempDir tmp;
  const Scenario a = loadScenario(test::configDir() + "/scenarios/pedestrians.yaml");
  std::filesystem::copy_file(a.world_path, tmp.file("world.yaml"));
  const std::string text = scenarioToYaml(a, "world.yaml");
  const std::string path = tmp.write("scenario.yaml", text);
  const Scenario b = loadScenario(path);
  EXPECT_EQ(scenarioToYaml(b, "world.yaml"), text);
  EXPECT_EQ(b.seed, a.seed);
  EXPECT_EQ(b.pedestrians.size(), a.pedestrians.size());
  EXPECT_EQ(b.drive.segments.size(), a.drive.segments.size());
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
