// Requests (the node's parameters, action goals) checked and turned into
// drive segments: fixed patterns, patterns planned over a rectangle or a
// grid, refusals that say why, and the estimate of what is left.
#include "groundfusion_patterns/pattern_request.h"

#include <gtest/gtest.h>

#include <cmath>

namespace gf = groundfusion;
namespace gp = groundfusion_patterns;

namespace {

gp::PatternRequest pattern2(double length_m, double width_m) {
  gp::PatternRequest r;
  r.pattern = 2;
  r.pattern2.loops = 2;
  r.pattern2.length_m = length_m;
  r.pattern2.width_m = width_m;
  r.pattern2.growth_m = 0.2;
  r.pattern2.settle_s = 0.5;
  return r;
}

gp::PatternRequest rectangleRequest(int pattern, double size_x_m, double size_y_m) {
  gp::PatternRequest r;
  r.pattern = pattern;
  r.area = gp::PatternArea::kRectangle;
  r.rectangle.origin_x_m = -1.0;
  r.rectangle.origin_y_m = -1.0;
  r.rectangle.size_x_m = size_x_m;
  r.rectangle.size_y_m = size_y_m;
  r.planner.loop_length_m = 1.0;
  r.planner.loop_width_m = 0.8;
  r.planner.spot_spacing_m = 1.0;
  return r;
}

const gp::CommandLimits kNodeLimits{0.3, 1.0, 0.5, 1.5};

}  // namespace

TEST(PatternRequestTest, FixedPattern2IsTheCoreSegments) {
  const gp::PatternRequest r = pattern2(1.0, 0.8);
  const gp::PlannedRequest p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  ASSERT_TRUE(p.ok) << p.message;
  EXPECT_EQ(p.segments.size(), gf::pattern2Segments(r.pattern2).size());
  EXPECT_EQ(p.description, "Pattern 2: 2 loops from 1.00 x 0.80 m, growing 0.20 m");
  EXPECT_NEAR(p.estimate.length_m, 2 * (1.0 + 0.8) + 2 * (1.2 + 1.0), 1e-9);
  EXPECT_NEAR(p.estimate.turned_rad, 8 * M_PI / 2, 1e-9);
  EXPECT_GT(p.estimate.duration_s, 8 * 0.8 / 0.2 + 8 * (M_PI / 2) / 0.4);
  EXPECT_EQ(p.coverage, -1.0);
}

TEST(PatternRequestTest, NegativeSizesAreRefusedNamingTheField) {
  gp::PatternRequest r = pattern2(-1.0, 0.8);
  gp::PlannedRequest p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.message.find("length_m must be > 0"), std::string::npos) << p.message;
  EXPECT_TRUE(p.segments.empty());
  r = pattern2(1.0, 0.8);
  r.pattern2.growth_m = -0.1;
  p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  EXPECT_NE(p.message.find("growth_m must be >= 0"), std::string::npos) << p.message;
  r = rectangleRequest(2, -3.0, 3.0);
  p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.message.find("size_x_m must be > 0"), std::string::npos) << p.message;
  r.pattern = 3;
  p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  EXPECT_EQ(p.message, "pattern must be 1 or 2, got 3");
}

TEST(PatternRequestTest, SpeedsAndLimitsAboveTheBaseOrTheNodeAreRefused) {
  gp::PatternRequest r = pattern2(1.0, 0.8);
  r.executor.follower.linear_speed_mps = 1.0;
  gp::PlannedRequest p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.message.find("linear_speed_mps = 1 m/s is above the base's limit base_max_v_mps = 0.7 m/s"),
            std::string::npos)
      << p.message;
  r = pattern2(1.0, 0.8);
  r.executor.max_v_mps = 0.5;  // within the base's, above the node's
  p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  EXPECT_NE(p.message.find("max_v_mps = 0.5 m/s is above the executor's limit ~max_v_mps = 0.3 m/s"),
            std::string::npos)
      << p.message;
  p = gp::planRequest(r, {}, nullptr, nullptr);  // the node's own parameters: only the base's
  EXPECT_TRUE(p.ok) << p.message;
  r = pattern2(1.0, 0.8);
  r.executor.max_alpha_radps2 = 4.0;
  p = gp::planRequest(r, {}, nullptr, nullptr);
  EXPECT_NE(p.message.find("max_alpha_radps2 = 4 rad/s^2 is above the base's limit"), std::string::npos)
      << p.message;
  r = pattern2(1.0, 0.8);
  r.executor.max_v_mps = 0.1;
  p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  EXPECT_NE(p.message.find("linear_speed_mps must be <= max_v_mps"), std::string::npos) << p.message;
  r = pattern2(1.0, 0.8);
  r.executor.follower.angular_speed_radps = -0.4;
  p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  EXPECT_EQ(p.message, "angular_speed_radps must be > 0, got -0.4");
}

TEST(PatternRequestTest, PlannedOverARectangle) {
  for (int pattern : {1, 2}) {
    const gp::PatternRequest r = rectangleRequest(pattern, 3.0, 2.6);
    const gp::PlannedRequest p = gp::planRequest(r, {0.0, 0.0, 0.0}, nullptr, &kNodeLimits);
    ASSERT_TRUE(p.ok) << p.message;
    EXPECT_FALSE(p.segments.empty());
    EXPECT_GT(p.coverage, 0.5);
    EXPECT_GT(p.estimate.duration_s, 0.0);
    EXPECT_NE(p.description.find("over the 3.00 x 2.60 m rectangle"), std::string::npos) << p.description;
    for (const gf::DriveSegment& s : p.segments) EXPECT_LE(s.speed, 0.4 + 1e-9);  // the request's speeds
  }
}

TEST(PatternRequestTest, AnAreaTooSmallForThePatternIsRefused) {
  const gp::PatternRequest r = rectangleRequest(2, 1.2, 1.0);  // a 1.0 x 0.8 loop with a 0.3 m margin
  const gp::PlannedRequest p = gp::planRequest(r, {-0.4, -0.5, 0.0}, nullptr, &kNodeLimits);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.message.find("too small"), std::string::npos) << p.message;
  gp::PatternRequest g = r;
  g.area = gp::PatternArea::kGrid;
  EXPECT_NE(gp::planRequest(g, {}, nullptr, &kNodeLimits).message.find("occupancy grid is needed"),
            std::string::npos);
  gf::PlanningGrid grid;
  grid.width = 20;
  grid.height = 20;
  grid.resolution_m = 0.05;
  grid.data.assign(400, 0);  // 1 x 1 m free
  const gp::PlannedRequest q = gp::planRequest(g, {0.5, 0.5, 0.0}, &grid, &kNodeLimits);
  EXPECT_FALSE(q.ok);
  EXPECT_NE(q.message.find("too small"), std::string::npos) << q.message;
}

TEST(PatternRequestTest, ProgressCountsDownAlongThePlan) {
  const gp::PatternRequest r = pattern2(1.0, 0.8);
  const gp::PlannedRequest p = gp::planRequest(r, {}, nullptr, &kNodeLimits);
  ASSERT_TRUE(p.ok);
  const gf::DrivePose2 start{1.0, 2.0, 0.5};
  const gp::PlanProgress progress(p.segments, start, {0.2, 0.4, 0.5, 1.5});
  EXPECT_NEAR(progress.distance_m(), p.estimate.length_m, 1e-9);
  EXPECT_NEAR(progress.duration_s(), p.estimate.duration_s, 1e-9);
  gp::PlanProgress::Left l = progress.left(0, start, 0.0);
  EXPECT_NEAR(l.distance_m, progress.distance_m(), 1e-9);
  EXPECT_NEAR(l.time_s, progress.duration_s(), 1e-9);
  EXPECT_NEAR(l.progress, 0.0, 1e-9);
  // Halfway along the first side (1.0 m along the start heading).
  const gf::DrivePose2 half{start.x + 0.5 * std::cos(0.5), start.y + 0.5 * std::sin(0.5), 0.5};
  l = progress.left(0, half, 3.0);
  EXPECT_NEAR(l.distance_m, progress.distance_m() - 0.5, 1e-9);
  EXPECT_GT(l.progress, 0.0);
  EXPECT_LT(l.time_s, progress.duration_s());
  // Halfway through the first quarter turn.
  const gf::DrivePose2 turning{start.x + std::cos(0.5), start.y + std::sin(0.5), 0.5 + M_PI / 4};
  const gp::PlanProgress::Left t = progress.left(1, turning, 1.0);
  EXPECT_NEAR(t.distance_m, progress.distance_m() - 1.0, 1e-9);
  EXPECT_LT(t.time_s, l.time_s);
  l = progress.left(static_cast<int>(p.segments.size()), start, 0.0);
  EXPECT_EQ(l.distance_m, 0.0);
  EXPECT_EQ(l.progress, 1.0);
  EXPECT_EQ(gp::describeSegment(p.segments[0]), "forward 1.00 m");
  EXPECT_EQ(gp::describeSegment(p.segments[1]), "turn 90 deg");
}
