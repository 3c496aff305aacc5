// Movement patterns: the segments of Patterns 1 and 2, driven to the end by
// the executor on a simulated unicycle within its limits; pauses for an
// obstacle, stops and resumes; the obstacle check on synthetic depth; bad
// configurations.
#include "groundfusion_core/motion/movement_patterns.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <limits>

namespace groundfusion {
namespace {

constexpr double kDeg = M_PI / 180.0;

// A unicycle that follows the command exactly (the executor's own limits are
// what is tested), stepped at 50 Hz.
struct Unicycle {
  DrivePose2 pose;
  void step(double v, double w, double dt) {
    pose.x += v * std::cos(pose.yaw) * dt;
    pose.y += v * std::sin(pose.yaw) * dt;
    pose.yaw += w * dt;
  }
};

struct RunLog {
  double t_end = 0.0;
  double max_v = 0.0, max_w = 0.0;
  double max_dv = 0.0, max_dw = 0.0;        // speeding up (m/s^2, rad/s^2)
  double max_brake_v = 0.0, max_brake_w = 0.0;  // slowing down
  DrivePose2 pose;
};

// obstacle(t) says whether an obstacle is ahead at t; event(t, executor) may stop / resume.
RunLog drive(PatternExecutor* ex, double max_t,
             const std::function<bool(double)>& obstacle = [](double) { return false; },
             const std::function<void(double, PatternExecutor*)>& event = nullptr) {
  Unicycle u;
  RunLog log;
  const double dt = 0.02;
  ex->start(0.0, u.pose);
  double v0 = 0.0, w0 = 0.0;
  double t = 0.0;
  for (; t < max_t && ex->state() != PatternState::kDone; t += dt) {
    if (event) event(t, ex);
    const auto cmd = ex->update(t, u.pose, obstacle(t));
    log.max_v = std::max(log.max_v, std::abs(cmd.first));
    log.max_w = std::max(log.max_w, std::abs(cmd.second));
    const double dv = std::abs(cmd.first - v0) / dt, dw = std::abs(cmd.second - w0) / dt;
    double& rv = std::abs(cmd.first) > std::abs(v0) ? log.max_dv : log.max_brake_v;
    double& rw = std::abs(cmd.second) > std::abs(w0) ? log.max_dw : log.max_brake_w;
    rv = std::max(rv, dv);
    rw = std::max(rw, dw);
    v0 = cmd.first;
    w0 = cmd.second;
    u.step(cmd.first, cmd.second, dt);
  }
  log.t_end = t;
  log.pose = u.pose;
  return log;
}

PatternExecutorConfig limits() {
  PatternExecutorConfig c;
  c.max_v_mps = 0.3;
  c.max_w_radps = 1.0;
  c.max_accel_mps2 = 0.5;
  c.max_alpha_radps2 = 1.5;
  c.max_decel_mps2 = 1.0;
  c.max_decel_alpha_radps2 = 3.0;
  return c;
}

TEST(MovementPatternsTest, Pattern1CirclesAtEachSpot) {
  Pattern1Config p;
  p.spots = 3;
  p.spacing_m = 1.0;
  const std::vector<DriveSegment> s = pattern1Segments(p);
  ASSERT_EQ(s.size(), 8u);  // turn, wait, forward, turn, wait, forward, turn, wait
  EXPECT_EQ(s[0].type, DriveSegment::Type::kTurn);
  EXPECT_NEAR(s[0].angle_rad, 2 * M_PI, 1e-12);
  EXPECT_EQ(s[2].type, DriveSegment::Type::kForward);
  EXPECT_EQ(s.back().type, DriveSegment::Type::kWait);
  PatternExecutor ex(s, limits());
  const RunLog log = drive(&ex, 200.0);
  ASSERT_EQ(ex.state(), PatternState::kDone) << ex.progress();
  EXPECT_NEAR(log.pose.x, 2.0, 0.03);
  EXPECT_NEAR(log.pose.y, 0.0, 0.03);
  EXPECT_NEAR(log.pose.yaw, 3 * 2 * M_PI, 1.0 * kDeg);  // three full circles
  // Within the speed and acceleration limits (one step of rounding).
  EXPECT_LE(log.max_v, 0.3 + 1e-9);
  EXPECT_LE(log.max_w, 1.0 + 1e-9);
  EXPECT_LE(log.max_dv, 0.5 + 1e-6);
  EXPECT_LE(log.max_dw, 1.5 + 1e-6);
  EXPECT_LE(log.max_brake_v, 1.0 + 1e-6);
  EXPECT_LE(log.max_brake_w, 3.0 + 1e-6);
  // The paper's speeds: 0.4 rad/s turns take ~15.7 s each.
  EXPECT_GT(log.t_end, 3 * 2 * M_PI / 0.4 + 2 * 1.0 / 0.2);
}

TEST(MovementPatternsTest, Pattern2LoopsCloseAndGrow) {
  Pattern2Config p;
  p.loops = 3;
  p.length_m = 1.5;
  p.width_m = 1.0;
  p.growth_m = 0.5;
  const std::vector<DriveSegment> s = pattern2Segments(p);
  ASSERT_EQ(s.size(), 3u * 9u);
  // Every loop ends where it started (planned), each larger than the last.
  DriveFollower f(s, DriveFollowerConfig(), DrivePose2());
  const std::vector<DrivePose2> planned = f.plannedPoses();
  for (int k = 0; k < 3; ++k) {
    const DrivePose2& end = planned[static_cast<size_t>(9 * k + 8)];
    EXPECT_NEAR(end.x, 0.0, 1e-9);
    EXPECT_NEAR(end.y, 0.0, 1e-9);
    EXPECT_NEAR(end.yaw, 2 * M_PI * (k + 1), 1e-9);
    EXPECT_NEAR(planned[static_cast<size_t>(9 * k)].x, 1.5 + 0.5 * k, 1e-9);  // its first side
  }
  PatternExecutor ex(s, limits());
  const RunLog log = drive(&ex, 400.0);
  ASSERT_EQ(ex.state(), PatternState::kDone) << ex.progress();
  EXPECT_NEAR(log.pose.x, 0.0, 0.03);
  EXPECT_NEAR(log.pose.y, 0.0, 0.03);
  EXPECT_NEAR(log.pose.yaw, 6 * M_PI, 1.0 * kDeg);
  // Clockwise mirrors it.
  p.clockwise = true;
  EXPECT_LT(pattern2Segments(p)[1].angle_rad, 0.0);
}

TEST(MovementPatternsTest, AnObstaclePausesWithinTheLimitsAndTheWayClearResumes) {
  Pattern1Config p;
  p.spots = 2;
  p.spacing_m = 1.0;
  p.settle_s = 0.0;
  PatternExecutor ex(pattern1Segments(p), limits());
  // The first circle takes ~16 s; the obstacle stands in the way 18-25 s.
  std::vector<std::pair<double, double>> v_at;
  double paused_at = -1.0, stood_until = -1.0;
  const RunLog log = drive(&ex, 200.0, [](double t) { return t >= 18.0 && t < 25.0; },
                           [&](double t, PatternExecutor* e) {
                             if (e->state() == PatternState::kPaused && paused_at < 0) paused_at = t;
                             if (e->state() == PatternState::kPaused) stood_until = t;
                           });
  ASSERT_EQ(ex.state(), PatternState::kDone) << ex.progress();
  EXPECT_NEAR(paused_at, 18.0, 0.05);
  EXPECT_NEAR(stood_until, 26.0, 0.05);  // clear at 25 s, then obstacle_clear_s
  EXPECT_LE(log.max_dv, 0.5 + 1e-6);     // sped up again within the limits,
  EXPECT_LE(log.max_brake_v, 1.0 + 1e-6);  // braked within the deceleration limit
  EXPECT_GT(log.max_brake_v, 0.5 + 1e-6);  // and harder than it accelerates
  EXPECT_NEAR(log.pose.x, 1.0, 0.03);    // and still ended on the plan
  EXPECT_NEAR(log.pose.yaw, 4 * M_PI, 1.0 * kDeg);
}

TEST(MovementPatternsTest, StopIsImmediateAndResumeKeepsTheWaits) {
  Pattern1Config p;
  p.spots = 1;
  p.settle_s = 3.0;
  const std::vector<DriveSegment> s = pattern1Segments(p);
  PatternExecutor plain(s, limits());
  const double t_plain = drive(&plain, 100.0).t_end;
  PatternExecutor ex(s, limits());
  bool was_stopped = false;
  std::pair<double, double> after_stop{1, 1};
  Unicycle dummy;
  const RunLog log = drive(&ex, 100.0, [](double) { return false; }, [&](double t, PatternExecutor* e) {
    if (std::abs(t - 5.0) < 0.01) {
      e->stop("bumper pressed");
      was_stopped = true;
      after_stop = e->update(t, dummy.pose, false);
      EXPECT_NE(e->progress().find("stopped: bumper pressed"), std::string::npos) << e->progress();
    }
    if (std::abs(t - 17.0) < 0.01) e->stop("command");  // during the settling wait
    if (std::abs(t - 9.0) < 0.01 || std::abs(t - 21.0) < 0.01) e->resume();
  });
  ASSERT_TRUE(was_stopped);
  EXPECT_EQ(after_stop.first, 0.0);
  EXPECT_EQ(after_stop.second, 0.0);  // no ramp: zero at once
  ASSERT_EQ(ex.state(), PatternState::kDone) << ex.progress();
  EXPECT_NEAR(log.pose.yaw, 2 * M_PI, 1.0 * kDeg);
  // 4 s stopped twice: the pattern took 8 s longer, the wait was not cut short.
  EXPECT_NEAR(log.t_end - t_plain, 8.0, 0.5);
}

TEST(MovementPatternsTest, AHoldPausesAlsoInATurn) {
  // The odometry (or the depth) stops arriving during the first circle.
  Pattern1Config p;
  p.spots = 1;
  p.settle_s = 0.0;
  PatternExecutor ex(pattern1Segments(p), limits());
  Unicycle u;
  ex.start(0.0, u.pose);
  double t = 0.0, w_at_hold_end = 1.0;
  bool saw_reason = false;
  for (; t < 100.0 && ex.state() != PatternState::kDone; t += 0.02) {
    const bool held = t >= 5.0 && t < 8.0;
    const auto cmd = ex.update(t, u.pose, false, held ? "no odometry for 0.5 s" : "");
    if (held && t > 7.0) {
      w_at_hold_end = cmd.second;
      saw_reason = saw_reason || ex.progress().find("paused: no odometry") != std::string::npos;
    }
    u.step(cmd.first, cmd.second, 0.02);
  }
  EXPECT_TRUE(saw_reason) << ex.progress();
  EXPECT_EQ(w_at_hold_end, 0.0);  // braked to a stand within the hold
  ASSERT_EQ(ex.state(), PatternState::kDone);
  EXPECT_NEAR(u.pose.yaw, 2 * M_PI, 1.0 * kDeg);
}

// Depth of the floor and of a wall `wall_x_m` ahead (0: none) through the mount.
cv::Mat syntheticDepth(const PinholeCamera& cam, const SE3& T_B_C, double wall_x_m) {
  cv::Mat d(cam.height, cam.width, CV_32FC1, cv::Scalar(0.0f));
  const Eigen::Matrix3d R = T_B_C.rotation();
  const Eigen::Vector3d t = T_B_C.translation();
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d r((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      const Eigen::Vector3d rb = R * r;
      double lam = std::numeric_limits<double>::infinity();
      if (rb.z() < 0) lam = std::min(lam, -t.z() / rb.z());
      if (wall_x_m > 0 && rb.x() > 0) lam = std::min(lam, (wall_x_m - t.x()) / rb.x());
      if (std::isfinite(lam) && lam > 0.5 && lam < 4.5) d.at<float>(v, u) = static_cast<float>(lam);
    }
  }
  return d;
}

SE3 paperMount() {
  Eigen::Matrix3d R_link_opt;
  R_link_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return SE3(Eigen::AngleAxisd(25 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() * R_link_opt,
             Eigen::Vector3d(0, 0, 1.6));
}

TEST(MovementPatternsTest, ObstaclesFromDepth) {
  const PinholeCamera cam;
  const SE3 T_B_C = paperMount();
  const ObstacleConfig c;
  const ObstacleCheck wall = checkObstacles(syntheticDepth(cam, T_B_C, 0.5), cam, T_B_C, c);
  ASSERT_TRUE(wall.ok) << wall.message;
  EXPECT_TRUE(wall.blocked);
  EXPECT_NEAR(wall.nearest_m, 0.5, 0.01);
  EXPECT_FALSE(checkObstacles(syntheticDepth(cam, T_B_C, 1.0), cam, T_B_C, c).blocked);  // beyond 0.6 m
  const ObstacleCheck floor = checkObstacles(syntheticDepth(cam, T_B_C, 0.0), cam, T_B_C, c);
  EXPECT_FALSE(floor.blocked);
  EXPECT_EQ(floor.points, 0);  // the floor is below min_height_m
  // Invalid depth (zeros, NaN) is no obstacle; a wrong image is an error.
  cv::Mat nan(cam.height, cam.width, CV_32FC1, cv::Scalar(std::nanf("")));
  EXPECT_FALSE(checkObstacles(nan, cam, T_B_C, c).blocked);
  const ObstacleCheck wrong = checkObstacles(cv::Mat(240, 320, CV_32FC1, cv::Scalar(1.0f)), cam, T_B_C, c);
  EXPECT_FALSE(wrong.ok);
  EXPECT_NE(wrong.message.find("640x480"), std::string::npos);
}

TEST(MovementPatternsTest, BadConfigurationsAreNamed) {
  auto expectNamed = [](const std::function<void()>& f, const std::string& name) {
    try {
      f();
      ADD_FAILURE() << "no exception for " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  Pattern1Config p1;
  p1.spots = 0;
  expectNamed([&] { pattern1Segments(p1); }, "spots");
  Pattern2Config p2;
  p2.width_m = -1;
  expectNamed([&] { pattern2Segments(p2); }, "width_m");
  PatternExecutorConfig e = limits();
  e.follower.linear_speed_mps = 0.5;  // above max_v_mps 0.3
  expectNamed([&] { PatternExecutor(pattern1Segments(Pattern1Config()), e); }, "linear_speed_mps");
  expectNamed([&] { PatternExecutor({}, limits()); }, "at least one segment");
  ObstacleConfig o;
  o.max_height_m = 0.0;
  expectNamed([&] { o.validate(); }, "max_height_m");
}

}  // namespace
}  // namespace groundfusion
