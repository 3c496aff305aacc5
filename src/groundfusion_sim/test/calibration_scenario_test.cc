// The camera-to-base calibration end to end on the simulated robot: the
// calibration scenario (config/scenarios/calibration.yaml) driven in memory,
// the views picked as calibrate_extrinsic and the calibration node pick them,
// the mount error found by both methods.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "groundfusion_core/calibration/extrinsic_calibration.h"
#include "groundfusion_core/odometry/odometry_buffer.h"
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/simulator.h"
#include "sim_test_util.h"

namespace groundfusion {
namespace sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct Drive {
  std::vector<BoardView> views;
  SE3 true_T_B_C, nominal_T_B_C, T_B0_board;
  PinholeCamera camera;
  int stops = 0;
};

Drive driveCalibrationScenario() {
  const Scenario sc = loadScenario(test::configDir() + "/scenarios/calibration.yaml");
  Simulator sim(sc);
  Drive d;
  d.true_T_B_C = sim.cameraToBase();
  d.nominal_T_B_C = sim.nominalCameraToBase();
  d.camera = sim.camera();
  // The board's pose in the base frame at the start: what a user measures.
  EXPECT_EQ(sim.world().checkerboards.size(), 1u);
  d.T_B0_board = sim.groundTruthBasePose().inverse() * sim.world().checkerboards.at(0).T_W_board;
  OdometryBufferConfig oc;
  oc.buffer_length_s = 1e6;
  OdometryBuffer odo(oc);
  CalibrationViewSelector selector;
  const CheckerboardSpec board;
  const double period = 1.0 / sc.camera.rate_hz, tick = 1.0 / sc.robot.physics_rate_hz;
  double last_odom_t = -1.0;
  double finished_t = -1.0;
  long frame = 0;
  while (sim.timeS() < 60.0) {
    const double t = sim.timeS();
    const OdometryReading r = sim.odometry();
    if (r.t_s != last_odom_t) {
      last_odom_t = r.t_s;
      odo.insert({r.t_s, r.x_m, r.y_m, r.yaw_rad});
      const auto cmd = sim.scriptedCommand();
      sim.setVelocityCommand(cmd.first, cmd.second);
      if (sim.scriptFinished() && finished_t < 0.0) finished_t = t;
    }
    if (finished_t >= 0.0 && t > finished_t + 0.5) break;
    if (t >= frame * period - 0.5 * tick) {
      SE3 T_O_B;
      const int stop = selector.consider(frame, t, odo, &T_O_B);
      if (stop >= 0) {  // only the frames used are rendered
        const RenderedFrame f = sim.renderFrame();
        cv::Mat bgr;
        cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
        BoardView v;
        std::string why;
        if (makeBoardView(bgr, f.depth_m, f.t_s, T_O_B, stop, board, d.camera, d.nominal_T_B_C, &v,
                          &why)) {
          d.views.push_back(v);
          selector.accepted(frame);
        } else {
          ADD_FAILURE() << "no board at t = " << t << ": " << why;
        }
      }
      ++frame;
    }
    sim.step(tick);
  }
  d.stops = selector.stops();
  return d;
}

void expectWithinSigmas(const ExtrinsicCalibrationResult& r, const SE3& truth, double k) {
  const Eigen::Matrix<double, 6, 1> e = extrinsicError(r.T_B_C, truth);
  for (int i = 0; i < 6; ++i) EXPECT_LT(std::abs(e[i]), k * r.sigma[i]) << "degree of freedom " << i;
}

TEST(CalibrationScenarioTest, BothMethodsFindTheMountErrorOnTheSimulatedDrive) {
  const Drive d = driveCalibrationScenario();
  EXPECT_EQ(d.stops, 7);
  ASSERT_EQ(d.views.size(), 35u);  // five views at each of the seven stops
  double dt0, da0;
  extrinsicDifference(d.true_T_B_C, d.nominal_T_B_C, &dt0, &da0);
  EXPECT_GT(dt0, 0.010);  // office_loop's mount error: 10 mm, 0.78 deg
  EXPECT_GT(da0, 0.7 * kDeg);

  // Hand-eye over the seven stops, the floor supplying height, roll and pitch.
  ExtrinsicCalibrationConfig c;
  c.T_B_C_initial = d.nominal_T_B_C;
  const ExtrinsicCalibrationResult he = calibrateExtrinsic(d.views, CheckerboardSpec(), d.camera, c);
  ASSERT_TRUE(he.ok) << he.message;
  EXPECT_TRUE(he.unobserved.empty()) << he.message;
  EXPECT_GE(he.floor_views, 5);
  double dt, da;
  extrinsicDifference(d.true_T_B_C, he.T_B_C, &dt, &da);
  EXPECT_LT(dt, 0.003) << he.message;  // 1.4 mm, 0.08 deg when written
  EXPECT_LT(da, 0.2 * kDeg) << he.message;
  expectWithinSigmas(he, d.true_T_B_C, 4.0);

  // The paper's method at the first stop, the board's pose measured.
  std::vector<BoardView> first;
  for (const BoardView& v : d.views) {
    if (v.stop == 0) first.push_back(v);
  }
  ASSERT_EQ(first.size(), 5u);
  c.method = CalibrationMethod::kKnownBoard;
  c.T_B_board = d.T_B0_board;
  const ExtrinsicCalibrationResult kb = calibrateExtrinsic(first, CheckerboardSpec(), d.camera, c);
  ASSERT_TRUE(kb.ok) << kb.message;
  extrinsicDifference(d.true_T_B_C, kb.T_B_C, &dt, &da);
  EXPECT_LT(dt, 0.005) << kb.message;
  EXPECT_LT(da, 0.2 * kDeg) << kb.message;
  expectWithinSigmas(kb, d.true_T_B_C, 4.0);
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
