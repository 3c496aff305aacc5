// Robot: speed and acceleration limits, collisions and the bumper, and the
// odometry drift statistics against their settings.
#include "groundfusion_sim/robot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace groundfusion {
namespace sim {
namespace {

Robot::Config perfect(std::uint64_t seed = 1) {
  Robot::Config c;
  c.seed = seed;
  return c;
}

void run(Robot* r, double seconds) {
  const long n = std::lround(seconds / r->dt());
  for (long i = 0; i < n; ++i) r->tick();
}

Robot::Config withFault(BaseFault f) {
  Robot::Config c = perfect();
  c.faults.push_back(f);
  return c;
}

BaseFault fault(BaseFault::Type type, double start_s, double duration_s) {
  BaseFault f;
  f.type = type;
  f.start_s = start_s;
  f.duration_s = duration_s;
  return f;
}

TEST(RobotFaultTest, AStuckBaseStandsWhileItsWheelsReportTheCommand) {
  Robot r(withFault(fault(BaseFault::Type::kStuck, 1.0, 2.0)), {}, nullptr);
  r.setCommand(0.2, 0.0);
  run(&r, 1.0);
  const double x0 = r.x(), o0 = r.odometry().x_m, yaw0 = r.odometry().yaw_rad;
  run(&r, 2.0);
  EXPECT_NEAR(r.x(), x0, 1e-12);                     // held
  EXPECT_NEAR(r.odometry().x_m - o0, 0.4, 0.01);      // the wheels turned 2 s at 0.2 m/s
  EXPECT_NEAR(r.odometry().yaw_rad, yaw0, 1e-12);     // the gyro saw no turn
  EXPECT_EQ(r.activeFaults(), std::vector<BaseFault::Type>{});  // over at 3 s
  run(&r, 1.0);
  EXPECT_NEAR(r.x() - x0, 0.2, 0.01);                 // free again
}

TEST(RobotFaultTest, SlippingWheelsReportFactorTimesTheDistance) {
  BaseFault slip = fault(BaseFault::Type::kSlip, 0.0, 10.0);
  slip.factor = 1.5;
  Robot r(withFault(slip), {}, nullptr);
  r.setCommand(0.2, 0.2);
  run(&r, 5.0);
  const double true_path = 0.2 * 5.0 - 0.5 * 0.2 * 0.2;  // the 0.2 s ramp
  EXPECT_NEAR(std::hypot(r.x(), r.y()), true_path * std::sin(0.5) / 0.5, 0.02);
  EXPECT_NEAR(std::hypot(r.odometry().x_m, r.odometry().y_m), 1.5 * std::hypot(r.x(), r.y()), 0.02);
  EXPECT_NEAR(r.odometry().yaw_rad, r.yaw(), 1e-6);  // the gyro sees the true turn
}

TEST(RobotFaultTest, ALiftedBaseIsCarriedWithItsWheelsStoppedAndTheGyroTurning) {
  BaseFault lift = fault(BaseFault::Type::kLift, 1.0, 2.0);
  lift.dx_m = -0.5;
  lift.dyaw_rad = 0.35;
  Robot r(withFault(lift), {}, nullptr);
  r.setCommand(0.2, 0.0);
  run(&r, 1.0 - 10 * r.dt());
  EXPECT_FALSE(r.cameraCovered());
  run(&r, 10 * r.dt());
  const double x0 = r.x(), o0 = r.odometry().x_m;
  run(&r, 1.0);
  EXPECT_TRUE(r.cameraCovered());
  EXPECT_NEAR(r.v(), 0.0, 1e-12);  // the commands are ignored
  run(&r, 1.0);
  EXPECT_FALSE(r.cameraCovered());
  EXPECT_NEAR(r.x() - x0, -0.5, 0.01);            // carried back
  EXPECT_NEAR(r.yaw(), 0.35, 1e-3);               // and turned
  EXPECT_NEAR(r.odometry().x_m, o0, 1e-9);        // the wheels did not turn
  EXPECT_NEAR(r.odometry().yaw_rad, r.yaw(), 1e-3);  // the gyro saw the turn
}

TEST(RobotFaultTest, AGyroBiasStepAndABumpShowInTheHeading) {
  BaseFault step;
  step.type = BaseFault::Type::kGyroBiasStep;
  step.start_s = 1.0;
  step.bias_radps = 0.01;
  Robot r(withFault(step), {}, nullptr);
  run(&r, 3.0);
  EXPECT_NEAR(r.odometry().yaw_rad, 0.02, 1e-3);  // 2 s at 0.01 rad/s, standing
  EXPECT_NEAR(r.gyroBias(), 0.01, 1e-12);
  BaseFault bump = fault(BaseFault::Type::kBump, 1.0, 0.1);
  bump.rate_radps = 2.0;
  Robot b(withFault(bump), {}, nullptr);
  run(&b, 2.0);
  EXPECT_NEAR(b.odometry().yaw_rad, 0.2, 0.01);  // 0.1 s at 2 rad/s
  EXPECT_NEAR(b.yaw(), 0.0, 1e-12);
}

TEST(RobotTest, SpeedAndAccelerationLimits) {
  Robot r(perfect(), {}, nullptr);
  r.setCommand(2.0, 10.0);  // clamped to 0.7 m/s, 3.14 rad/s
  run(&r, 0.1);
  EXPECT_NEAR(r.v(), 0.1, 1e-9);  // 1.0 m/s^2
  EXPECT_NEAR(r.w(), 0.3, 1e-9);  // 3.0 rad/s^2
  run(&r, 2.0);
  EXPECT_NEAR(r.v(), 0.7, 1e-12);
  EXPECT_NEAR(r.w(), 3.14, 1e-12);
  r.setCommand(0.0, 0.0);
  run(&r, 0.5);
  EXPECT_NEAR(r.v(), 0.2, 1e-9);
  EXPECT_THROW(r.setCommand(NAN, 0.0), std::invalid_argument);
}

TEST(RobotTest, StraightDriveWithRamp) {
  Robot r(perfect(), {}, nullptr);
  r.setCommand(0.5, 0.0);
  run(&r, 2.0);
  // 0.5 s ramp (0.125 m) + 1.5 s at 0.5 m/s; v is updated before each move.
  const double dt = r.dt();
  EXPECT_NEAR(r.x(), 0.125 + 0.75 + 0.5 * dt * 1.0 * 0.5, 1e-3);
  EXPECT_NEAR(r.y(), 0.0, 1e-12);
  // With perfect sensors odometry follows the truth.
  EXPECT_NEAR(r.odometry().x_m, r.x(), 1e-9);
  EXPECT_NEAR(r.odometry().v_mps, 0.5, 1e-9);
}

TEST(RobotTest, ArcMatchesOdometryWithPerfectSensors) {
  Robot r(perfect(), {}, nullptr);
  r.setCommand(0.2, 0.4);
  run(&r, 10.0);
  const OdometryReading& o = r.odometry();
  EXPECT_NEAR(o.x_m, r.x(), 1e-5);
  EXPECT_NEAR(o.y_m, r.y(), 1e-5);
  EXPECT_NEAR(o.yaw_rad, r.yaw(), 1e-9);
}

TEST(RobotTest, StopsAtAWallAndPressesTheBumper) {
  Solid wall;
  wall.center = Eigen::Vector3d(1.1, 0.0, 1.0);
  wall.half = Eigen::Vector3d(0.1, 2.0, 1.0);
  Robot r(perfect(), {wall}, nullptr);
  r.setCommand(0.3, 0.0);
  run(&r, 6.0);
  const double radius = 0.177;
  EXPECT_LE(r.x(), 1.0 - radius + 1e-9);
  EXPECT_GT(r.x(), 1.0 - radius - 0.003);
  EXPECT_TRUE(r.bumper());
  EXPECT_LT(r.v(), 0.01);
  r.setCommand(-0.2, 0.0);
  run(&r, 1.0);
  EXPECT_FALSE(r.bumper());
  EXPECT_LT(r.x(), 1.0 - radius - 0.05);
  // Turning in place at the wall is allowed.
  r.setCommand(0.0, 1.0);
  run(&r, 1.0);
  EXPECT_FALSE(r.bumper());
}

TEST(RobotTest, RejectsStartInsideObstacle) {
  Solid box;
  box.center = Eigen::Vector3d(0.1, 0.0, 0.5);
  box.half = Eigen::Vector3d(0.2, 0.2, 0.5);
  EXPECT_THROW(Robot(perfect(), {box}, nullptr), std::invalid_argument);
  // An obstacle above the robot's height does not count.
  box.center.z() = 2.5;
  EXPECT_NO_THROW(Robot(perfect(), {box}, nullptr));
}

TEST(RobotTest, OdometryLatchedAt50Hz) {
  Robot r(perfect(), {}, nullptr);
  run(&r, 1.0);
  EXPECT_EQ(r.odometrySamples(), 51);
  EXPECT_NEAR(r.odometry().t_s, 1.0, 1e-12);
  r.tick();
  EXPECT_NEAR(r.odometry().t_s, 1.0, 1e-12);  // held between samples
}

TEST(RobotTest, GyroBiasGivesLinearYawDrift) {
  Robot::Config c = perfect();
  c.odometry.gyro_bias_radps = 0.001;
  Robot r(c, {}, nullptr);
  run(&r, 100.0);
  EXPECT_NEAR(r.odometry().yaw_rad, 0.1, 1e-9);
  EXPECT_NEAR(r.yaw(), 0.0, 1e-12);
}

// Standard deviation over seeds of f(robot after `seconds` standing still or driving).
template <typename Setup, typename Measure>
double spreadOverSeeds(int seeds, double seconds, Setup setup, Measure measure) {
  double s = 0, s2 = 0;
  for (int k = 0; k < seeds; ++k) {
    Robot::Config c = perfect(1000 + k);
    setup(&c);
    Robot r(c, {}, nullptr);
    measure(&r, -1.0);  // let the measure set commands
    run(&r, seconds);
    const double e = measure(&r, seconds);
    s += e;
    s2 += e * e;
  }
  return std::sqrt(s2 / seeds - (s / seeds) * (s / seeds));
}

TEST(RobotTest, GyroWhiteNoiseIsAnAngleRandomWalk) {
  const double sigma = 0.01, T = 20.0;
  const double sd = spreadOverSeeds(
      300, T, [&](Robot::Config* c) { c->odometry.gyro_noise_radps_sqrt_hz = sigma; },
      [](Robot* r, double t) { return t < 0 ? 0.0 : r->odometry().yaw_rad; });
  EXPECT_NEAR(sd / (sigma * std::sqrt(T)), 1.0, 0.15) << sd;
}

TEST(RobotTest, GyroBiasRandomWalkGrowsWithTimeToThe1Point5) {
  const double sigma = 0.001, T = 20.0;
  const double sd = spreadOverSeeds(
      300, T, [&](Robot::Config* c) { c->odometry.gyro_bias_walk_radps_sqrt_s = sigma; },
      [](Robot* r, double t) { return t < 0 ? 0.0 : r->odometry().yaw_rad; });
  EXPECT_NEAR(sd / (sigma * std::pow(T, 1.5) / std::sqrt(3.0)), 1.0, 0.15) << sd;
}

TEST(RobotTest, WheelSlipNoiseGrowsWithSqrtDistance) {
  const double sigma = 0.01, T = 6.0;
  double true_distance = 0.0;
  const double sd = spreadOverSeeds(
      300, T, [&](Robot::Config* c) { c->odometry.slip_sigma_sqrt_m = sigma; },
      [&](Robot* r, double t) {
        if (t < 0) {
          r->setCommand(0.5, 0.0);
          return 0.0;
        }
        true_distance = r->x();
        return r->odometry().x_m - r->x();
      });
  // Mean of two independent wheels: sigma * sqrt(D) / sqrt(2).
  EXPECT_NEAR(sd / (sigma * std::sqrt(true_distance / 2.0)), 1.0, 0.15) << sd;
}

TEST(RobotTest, WheelScaleErrors) {
  Robot::Config c = perfect();
  c.odometry.left_scale_error = 0.02;
  c.odometry.right_scale_error = 0.02;
  Robot r(c, {}, nullptr);
  r.setCommand(0.5, 0.0);
  run(&r, 4.0);
  EXPECT_NEAR(r.odometry().x_m, 1.02 * r.x(), 1e-9);
  // Unequal scales with encoder heading: yaw error (sr - sl) D / b.
  c.odometry.left_scale_error = 0.01;
  c.odometry.right_scale_error = -0.01;
  c.odometry.heading_source = "encoders";
  Robot e(c, {}, nullptr);
  e.setCommand(0.5, 0.0);
  run(&e, 4.0);
  EXPECT_NEAR(e.odometry().yaw_rad, -0.02 * e.x() / 0.230, 1e-9);
  EXPECT_NEAR(e.yaw(), 0.0, 1e-12);
}

TEST(RobotTest, NoiseIsReproducible) {
  Robot::Config c = perfect(42);
  c.odometry.gyro_noise_radps_sqrt_hz = 0.01;
  c.odometry.slip_sigma_sqrt_m = 0.01;
  Robot a(c, {}, nullptr), b(c, {}, nullptr);
  a.setCommand(0.3, 0.2);
  b.setCommand(0.3, 0.2);
  run(&a, 5.0);
  run(&b, 5.0);
  EXPECT_EQ(a.odometry().x_m, b.odometry().x_m);
  EXPECT_EQ(a.odometry().yaw_rad, b.odometry().yaw_rad);
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
