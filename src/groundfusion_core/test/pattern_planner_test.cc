// The movement-pattern planner on synthetic areas: the plans keep the safety
// margin from every occupied or unknown cell (checked by brute force), carry
// speeds within the limits, Pattern 2's neighbours overlap by the requested
// share and every loop closes, the segments chained from the start visit the
// planned waypoints, areas that cannot hold a pattern are refused with the
// reason, the coverage and duration reports, bad configurations, and the
// executor driving a plan.
#include "groundfusion_core/motion/pattern_planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <string>

#include "groundfusion_core/motion/movement_patterns.h"

namespace groundfusion {
namespace {

constexpr double kMm = 1e-3;

// --- Areas ------------------------------------------------------------------

// An 8 x 5 m room (0.05 m cells) in a rotated, shifted grid frame: walls
// around it, a wall across it at x 3.9-4.1 m (with a 1 m door at y 2-3 m, or
// without), an unknown patch, a pillar, a 60 % block (not free) and a 10 %
// patch (free).
PlanningGrid room(bool door) {
  PlanningGrid g;
  g.width = 160;
  g.height = 100;
  g.resolution_m = 0.05;
  g.origin_x_m = 1.0;
  g.origin_y_m = -2.0;
  g.origin_yaw_rad = 0.4;
  g.data.assign(static_cast<size_t>(g.width) * g.height, 0);
  auto fill = [&](double x0, double y0, double x1, double y1, int8_t v) {
    for (int j = 0; j < g.height; ++j) {
      for (int i = 0; i < g.width; ++i) {
        const double x = (i + 0.5) * g.resolution_m, y = (j + 0.5) * g.resolution_m;
        if (x >= x0 && x < x1 && y >= y0 && y < y1)
          g.data[static_cast<size_t>(j) * g.width + i] = v;
      }
    }
  };
  fill(0.0, 0.0, 8.0, 0.05, 100);
  fill(0.0, 4.95, 8.0, 5.0, 100);
  fill(0.0, 0.0, 0.05, 5.0, 100);
  fill(7.95, 0.0, 8.0, 5.0, 100);
  fill(3.9, 0.0, 4.1, 5.0, 100);
  if (door) fill(3.9, 2.0, 4.1, 3.0, 0);
  fill(1.0, 3.5, 1.5, 4.0, -1);
  fill(6.0, 1.2, 6.4, 1.6, 100);
  fill(2.5, 0.5, 3.0, 1.0, 60);
  fill(5.0, 3.0, 6.0, 4.0, 10);
  return g;
}

Eigen::Vector2d gridToPlanning(const PlanningGrid& g, const Eigen::Vector2d& q) {
  const double c = std::cos(g.origin_yaw_rad), s = std::sin(g.origin_yaw_rad);
  return Eigen::Vector2d(g.origin_x_m + c * q.x() - s * q.y(),
                         g.origin_y_m + s * q.x() + c * q.y());
}
Eigen::Vector2d planningToGrid(const PlanningGrid& g, const Eigen::Vector2d& p) {
  const double c = std::cos(g.origin_yaw_rad), s = std::sin(g.origin_yaw_rad);
  const Eigen::Vector2d d = p - Eigen::Vector2d(g.origin_x_m, g.origin_y_m);
  return Eigen::Vector2d(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
}
DrivePose2 poseInGrid(const PlanningGrid& g, double x, double y, double yaw) {
  const Eigen::Vector2d p = gridToPlanning(g, Eigen::Vector2d(x, y));
  return {p.x(), p.y(), yaw + g.origin_yaw_rad};
}

// The exact distance from a planning-frame point to the nearest non-free
// cell (its square) or the grid's edge; negative outside the grid.
struct Obstacles {
  PlanningGrid grid;
  std::vector<std::pair<int, int>> cells;
  explicit Obstacles(const PlanningGrid& g, int free_threshold = 25) : grid(g) {
    for (int j = 0; j < g.height; ++j) {
      for (int i = 0; i < g.width; ++i) {
        const int v = g.data[static_cast<size_t>(j) * g.width + i];
        if (!(v >= 0 && v < free_threshold)) cells.push_back({i, j});
      }
    }
  }
  double clearance(const Eigen::Vector2d& p) const {
    const Eigen::Vector2d q = planningToGrid(grid, p);
    const double r = grid.resolution_m;
    double d = std::min({q.x(), grid.width * r - q.x(), q.y(), grid.height * r - q.y()});
    for (const auto& [i, j] : cells) {
      const double dx = std::max({i * r - q.x(), 0.0, q.x() - (i + 1) * r});
      const double dy = std::max({j * r - q.y(), 0.0, q.y() - (j + 1) * r});
      d = std::min(d, std::hypot(dx, dy));
    }
    return d;
  }
};

// --- Chaining ---------------------------------------------------------------

// The poses before each segment and after the last (index k: before segment k).
std::vector<DrivePose2> posesAlong(const PatternPlan& plan, const DrivePose2& start) {
  std::vector<DrivePose2> poses{start};
  for (const DrivePose2& p : chainSegments(plan.segments, start)) poses.push_back(p);
  return poses;
}

// Points every `step` along the chained path (turns and waits at their spot).
std::vector<Eigen::Vector2d> pathSamples(const PatternPlan& plan, const DrivePose2& start,
                                         double step) {
  const std::vector<DrivePose2> poses = posesAlong(plan, start);
  std::vector<Eigen::Vector2d> out{Eigen::Vector2d(start.x, start.y)};
  for (size_t k = 0; k < plan.segments.size(); ++k) {
    const Eigen::Vector2d a(poses[k].x, poses[k].y), b(poses[k + 1].x, poses[k + 1].y);
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
    for (int m = 1; m <= n; ++m) out.push_back(a + (b - a) * (static_cast<double>(m) / n));
  }
  return out;
}

// Pattern 2: each planned loop's bounding box in the area's axes, by lattice place.
struct Box {
  Eigen::Vector2d lo, hi;
};
std::map<std::pair<int, int>, Box> loopBoxes(
    const PatternPlan& plan, const DrivePose2& start,
    const std::function<Eigen::Vector2d(const Eigen::Vector2d&)>& toArea) {
  const std::vector<DrivePose2> poses = posesAlong(plan, start);
  std::map<std::pair<int, int>, Box> boxes;
  for (const PlannedStop& s : plan.stops) {
    Box b{Eigen::Vector2d::Constant(1e9), Eigen::Vector2d::Constant(-1e9)};
    for (int k = s.first_segment; k <= s.first_segment + s.segment_count; ++k) {
      const Eigen::Vector2d q = toArea(Eigen::Vector2d(poses[k].x, poses[k].y));
      b.lo = b.lo.cwiseMin(q);
      b.hi = b.hi.cwiseMax(q);
    }
    boxes[{s.lattice_i, s.lattice_j}] = b;
  }
  return boxes;
}

// Seconds for an ideal bang-bang profile over d (accelerate at a, cruise at
// v, brake at a), integrated in small steps; the peak speed reached.
double integrateProfile(double d, double v_max, double a, double* peak) {
  const double dt = 1e-4;
  double x = 0.0, v = 0.0, t = 0.0;
  bool braking = false;
  while (d - x > 1e-9) {
    braking = braking || v * v / (2.0 * a) >= d - x;
    if (braking) {
      v -= a * dt;
      if (v <= 0.0) break;
    } else {
      v = std::min(v_max, v + a * dt);
    }
    x += v * dt;
    t += dt;
    *peak = std::max(*peak, v);
  }
  return t;
}

PlanningRectangle rectangle(double sx, double sy, double x = 0.0, double y = 0.0,
                            double yaw = 0.0) {
  PlanningRectangle r;
  r.origin_x_m = x;
  r.origin_y_m = y;
  r.yaw_rad = yaw;
  r.size_x_m = sx;
  r.size_y_m = sy;
  return r;
}
Eigen::Vector2d rectToPlanning(const PlanningRectangle& r, double x, double y) {
  return Eigen::Vector2d(r.origin_x_m + std::cos(r.yaw_rad) * x - std::sin(r.yaw_rad) * y,
                         r.origin_y_m + std::sin(r.yaw_rad) * x + std::cos(r.yaw_rad) * y);
}
Eigen::Vector2d planningToRect(const PlanningRectangle& r, const Eigen::Vector2d& p) {
  const Eigen::Vector2d d = p - Eigen::Vector2d(r.origin_x_m, r.origin_y_m);
  return Eigen::Vector2d(std::cos(r.yaw_rad) * d.x() + std::sin(r.yaw_rad) * d.y(),
                         -std::sin(r.yaw_rad) * d.x() + std::cos(r.yaw_rad) * d.y());
}

template <class F>
std::string thrown(F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(nothing thrown)";
}

// --- Tests ------------------------------------------------------------------

TEST(PatternPlannerTest, PlansKeepTheMarginFromOccupiedAndUnknownCells) {
  const PlanningGrid g = room(true);
  const Obstacles obstacles(g);
  PatternPlannerConfig c;
  const DrivePose2 start = poseInGrid(g, 1.0, 1.0, 0.3);
  for (int pattern = 1; pattern <= 2; ++pattern) {
    SCOPED_TRACE("pattern " + std::to_string(pattern));
    const PatternPlan plan = pattern == 1 ? planPattern1(g, start, c) : planPattern2(g, start, c);
    ASSERT_TRUE(plan.ok) << plan.message;
    EXPECT_EQ(plan.report.unreachable, 0) << plan.message;
    // Both halves are covered: the transfers go through the door.
    int left = 0, right = 0;
    for (const PlannedStop& s : plan.stops) {
      const double x = planningToGrid(g, s.position_m).x();
      (x < 3.9 ? left : right) += 1;
    }
    EXPECT_GT(left, 0);
    EXPECT_GT(right, 0);
    if (pattern == 1) {
      // No spot is left behind to come back for through the door: every
      // transfer is at most a lattice diagonal (and a detour round a jamb).
      for (size_t k = 1; k < plan.stops.size(); ++k) {
        double transfer = 0.0;
        for (int i = plan.stops[k - 1].first_segment; i < plan.stops[k].first_segment; ++i) {
          transfer += std::abs(plan.segments[static_cast<size_t>(i)].distance_m);
        }
        EXPECT_LT(transfer, 1.2 * std::sqrt(2.0) * c.spot_spacing_m) << "to stop " << k;
      }
    }
    // Every point of the path, sampled at a quarter cell, keeps the margin.
    double nearest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector2d& p : pathSamples(plan, start, 0.25 * g.resolution_m)) {
      nearest = std::min(nearest, obstacles.clearance(p));
    }
    EXPECT_GE(nearest, c.safety_margin_m);
    EXPECT_GE(plan.report.min_clearance_m, c.safety_margin_m);
    EXPECT_LE(plan.report.min_clearance_m, nearest + 1e-9);  // a lower bound
  }
  // A straight drive through the wall is caught by the check, at its segment.
  std::vector<DriveSegment> through(2);
  through[0].type = DriveSegment::Type::kTurn;
  through[0].angle_rad = -0.3;  // along the grid's x axis
  through[1].distance_m = 6.0;
  const PlanCheck check = checkPlan(through, start, g, c);
  EXPECT_FALSE(check.ok);
  EXPECT_EQ(check.segment, 1);
  EXPECT_NE(check.message.find("safety margin"), std::string::npos) << check.message;
  EXPECT_LT(check.min_clearance_m, c.safety_margin_m);
  // Unknown is not free: a room that is all unknown holds no plan.
  PlanningGrid unknown = g;
  std::fill(unknown.data.begin(), unknown.data.end(), -1);
  const PatternPlan none = planPattern1(unknown, start, c);
  EXPECT_FALSE(none.ok);
  EXPECT_NE(none.message.find("no free cell"), std::string::npos) << none.message;
}

TEST(PatternPlannerTest, SpeedsAndAccelerationsStayWithinTheLimits) {
  PatternPlannerConfig c;
  c.linear_speed_mps = 0.25;
  c.angular_speed_radps = 0.5;
  c.accel_mps2 = 0.4;
  c.alpha_radps2 = 1.0;
  const PlanningRectangle area = rectangle(6.0, 4.0, -1.0, 2.0, 0.2);
  const Eigen::Vector2d p = rectToPlanning(area, 0.8, 0.8);
  const DrivePose2 start{p.x(), p.y(), 0.0};
  for (int pattern = 1; pattern <= 2; ++pattern) {
    SCOPED_TRACE("pattern " + std::to_string(pattern));
    const PatternPlan plan =
        pattern == 1 ? planPattern1(area, start, c) : planPattern2(area, start, c);
    ASSERT_TRUE(plan.ok) << plan.message;
    double duration = 0.0, peak_v = 0.0, peak_w = 0.0;
    for (const DriveSegment& s : plan.segments) {
      switch (s.type) {
        case DriveSegment::Type::kForward:
          EXPECT_GT(s.speed, 0.0);
          EXPECT_LE(s.speed, c.linear_speed_mps);
          duration += integrateProfile(std::abs(s.distance_m), s.speed, c.accel_mps2, &peak_v);
          break;
        case DriveSegment::Type::kTurn:
          EXPECT_GT(s.speed, 0.0);
          EXPECT_LE(s.speed, c.angular_speed_radps);
          duration += integrateProfile(std::abs(s.angle_rad), s.speed, c.alpha_radps2, &peak_w);
          break;
        case DriveSegment::Type::kWait:
          duration += s.duration_s;
          break;
        default:
          ADD_FAILURE() << "the planner emits turns, forwards and waits only";
      }
    }
    EXPECT_LE(peak_v, std::min(c.linear_speed_mps, c.base_max_v_mps) + 1e-12);
    EXPECT_LE(peak_w, std::min(c.angular_speed_radps, c.base_max_w_radps) + 1e-12);
    // The report's estimate is that trapezoidal profile.
    EXPECT_NEAR(plan.report.duration_s, duration, 0.01 * duration);
  }
}

TEST(PatternPlannerTest, Pattern2NeighboursOverlapByTheRequestedShare) {
  const PlanningRectangle area = rectangle(5.0, 3.5, 2.0, -1.0, 0.5);
  const Eigen::Vector2d p = rectToPlanning(area, 2.5, 1.75);
  const DrivePose2 start{p.x(), p.y(), 1.0};
  for (double overlap : {0.0, 0.3, 0.5}) {
    SCOPED_TRACE("overlap " + std::to_string(overlap));
    PatternPlannerConfig c;
    c.overlap = overlap;
    const PatternPlan plan = planPattern2(area, start, c);
    ASSERT_TRUE(plan.ok) << plan.message;
    const auto boxes =
        loopBoxes(plan, start, [&](const Eigen::Vector2d& q) { return planningToRect(area, q); });
    ASSERT_EQ(boxes.size(), plan.stops.size());
    int pairs = 0;
    for (const auto& [ij, a] : boxes) {
      // Each loop is loop_length_m along x and loop_width_m along y, inside the area less the
      // margin.
      EXPECT_NEAR(a.hi.x() - a.lo.x(), c.loop_length_m, kMm);
      EXPECT_NEAR(a.hi.y() - a.lo.y(), c.loop_width_m, kMm);
      EXPECT_GE(a.lo.minCoeff(), c.safety_margin_m);
      EXPECT_LE(a.hi.x(), area.size_x_m - c.safety_margin_m);
      EXPECT_LE(a.hi.y(), area.size_y_m - c.safety_margin_m);
      for (int axis = 0; axis < 2; ++axis) {
        const auto it = boxes.find({ij.first + (axis == 0), ij.second + (axis == 1)});
        if (it == boxes.end()) continue;
        const Box& b = it->second;
        const double shared =
            (std::min(a.hi[axis], b.hi[axis]) - std::max(a.lo[axis], b.lo[axis])) /
            (a.hi[axis] - a.lo[axis]);
        EXPECT_NEAR(shared, overlap, 0.01)
            << "loops (" << ij.first << ", " << ij.second << ") axis " << axis;
        ++pairs;
      }
    }
    EXPECT_GT(pairs, 0);
    EXPECT_EQ(plan.report.adjacent_pairs, pairs);
    EXPECT_NEAR(plan.report.overlap_min, overlap, 0.01);
    EXPECT_NEAR(plan.report.overlap_max, overlap, 0.01);
    if (overlap == 0.3) {
      // 4.4 x 2.9 m within the margin: 3 x 3 loops (strides 1.05, 0.70 m), 12 neighbour pairs.
      EXPECT_EQ(plan.report.stops, 9);
      EXPECT_EQ(pairs, 12);
    }
  }
}

TEST(PatternPlannerTest, AreasThatCannotHoldThePatternAreRefusedWithTheReason) {
  PatternPlannerConfig c;
  auto refusedWith = [](const PatternPlan& plan, const std::string& text) {
    EXPECT_FALSE(plan.ok);
    EXPECT_TRUE(plan.segments.empty());
    EXPECT_NE(plan.message.find(text), std::string::npos) << plan.message;
  };
  // Narrower than one loop (1.5 x 1.0 m) with the margin.
  refusedWith(planPattern2(rectangle(1.4, 0.9), {0.7, 0.45, 0.0}, c),
              "too small for one 1.50 x 1.00 m loop");
  // No point keeps 0.3 m from the sides.
  refusedWith(planPattern1(rectangle(0.6, 0.6), {0.3, 0.3, 0.0}, c), "too small");
  refusedWith(planPattern1(rectangle(0.01, 3.0), {0.005, 1.5, 0.0}, c), "too small");
  // A corridor 0.9 m wide in the room grid.
  PlanningGrid corridor = room(false);
  std::fill(corridor.data.begin(), corridor.data.end(), 100);
  for (int j = 40; j < 58; ++j) {
    for (int i = 5; i < 150; ++i) corridor.data[static_cast<size_t>(j) * corridor.width + i] = 0;
  }
  refusedWith(planPattern2(corridor, poseInGrid(corridor, 2.0, 2.45, 0.0), c), "too small");
  EXPECT_TRUE(planPattern1(corridor, poseInGrid(corridor, 2.0, 2.45, 0.0), c).ok);
  // The start too close to the edge, or in an obstacle.
  refusedWith(planPattern2(rectangle(5.0, 4.0), {0.1, 0.1, 0.0}, c), "start pose (0.10, 0.10)");
  const PlanningGrid g = room(true);
  refusedWith(planPattern1(g, poseInGrid(g, 6.2, 1.4, 0.0), c), "start pose");
  // The start shut in a closet; the one spot (a lattice as wide as the room) is outside it.
  PlanningGrid closet = room(true);
  auto set = [&](int i, int j, int8_t v) {
    closet.data[static_cast<size_t>(j) * closet.width + i] = v;
  };
  for (int k = 10; k <= 30; ++k) {
    set(k, 10, 100);
    set(k, 30, 100);
    set(10, k, 100);
    set(30, k, 100);
  }
  c.spot_spacing_m = 100.0;
  refusedWith(planPattern1(closet, poseInGrid(closet, 1.025, 1.025, 0.0), c),
              "reached from the start");
}

TEST(PatternPlannerTest, SpotsBeyondAWallWithoutADoorAreLeftOutAndCounted) {
  const PlanningGrid g = room(false);
  PatternPlannerConfig c;
  const DrivePose2 start = poseInGrid(g, 1.0, 1.0, 0.0);
  const PatternPlan plan = planPattern1(g, start, c);
  ASSERT_TRUE(plan.ok) << plan.message;
  EXPECT_GT(plan.report.unreachable, 0);
  EXPECT_NE(plan.message.find("cannot be reached from the start"), std::string::npos)
      << plan.message;
  for (const PlannedStop& s : plan.stops) EXPECT_LT(planningToGrid(g, s.position_m).x(), 3.9);
  // With the door the same lattice is planned whole (and a spot in the doorway).
  const PatternPlan whole = planPattern1(room(true), start, c);
  ASSERT_TRUE(whole.ok) << whole.message;
  EXPECT_EQ(whole.report.unreachable, 0);
  int near_side = 0, far_side = 0;
  for (const PlannedStop& s : whole.stops) {
    const double x = planningToGrid(g, s.position_m).x();
    near_side += x < 3.9;
    far_side += x > 4.1;
  }
  EXPECT_EQ(near_side, plan.report.stops);
  EXPECT_EQ(far_side, plan.report.unreachable);
}

TEST(PatternPlannerTest, EveryLoopClosesOnItsStart) {
  const PlanningRectangle area = rectangle(5.0, 3.5, 2.0, -1.0, 0.5);
  const Eigen::Vector2d p = rectToPlanning(area, 1.0, 1.0);
  const DrivePose2 start{p.x(), p.y(), -2.0};
  for (bool clockwise : {false, true}) {
    SCOPED_TRACE(clockwise ? "clockwise" : "counter-clockwise");
    PatternPlannerConfig c;
    c.clockwise = clockwise;
    const PatternPlan plan = planPattern2(area, start, c);
    ASSERT_TRUE(plan.ok) << plan.message;
    ASSERT_GT(plan.stops.size(), 1u);
    const std::vector<DrivePose2> poses = posesAlong(plan, start);
    for (const PlannedStop& s : plan.stops) {
      ASSERT_EQ(s.segment_count, 9);  // 4 x (side, quarter turn), the settle wait
      const DrivePose2& a = poses[static_cast<size_t>(s.first_segment)];
      const DrivePose2& b = poses[static_cast<size_t>(s.first_segment + s.segment_count)];
      EXPECT_NEAR(b.x, a.x, kMm);
      EXPECT_NEAR(b.y, a.y, kMm);
      EXPECT_NEAR(b.yaw - a.yaw, clockwise ? -2 * M_PI : 2 * M_PI, 1e-9);
      EXPECT_NEAR(a.x, s.position_m.x(), kMm);
      EXPECT_NEAR(a.y, s.position_m.y(), kMm);
      EXPECT_NEAR(a.yaw, s.yaw_rad, 1e-9);
      for (int k = 0; k < 4; ++k) {
        const DriveSegment& side = plan.segments[static_cast<size_t>(s.first_segment + 2 * k)];
        const DriveSegment& turn = plan.segments[static_cast<size_t>(s.first_segment + 2 * k + 1)];
        EXPECT_EQ(side.type, DriveSegment::Type::kForward);
        EXPECT_EQ(turn.type, DriveSegment::Type::kTurn);
        EXPECT_NEAR(turn.angle_rad, clockwise ? -M_PI / 2 : M_PI / 2, 1e-12);
      }
      EXPECT_EQ(plan.segments[static_cast<size_t>(s.first_segment + 8)].type,
                DriveSegment::Type::kWait);
    }
  }
}

TEST(PatternPlannerTest, TheChainedSegmentsVisitThePlannedWaypoints) {
  const PlanningRectangle area = rectangle(6.0, 4.5, -3.0, 1.0, -0.7);
  const Eigen::Vector2d p = rectToPlanning(area, 5.0, 3.5);  // near the far corner
  const DrivePose2 start{p.x(), p.y(), 2.5};
  PatternPlannerConfig c;
  for (int pattern = 1; pattern <= 2; ++pattern) {
    SCOPED_TRACE("pattern " + std::to_string(pattern));
    const PatternPlan plan =
        pattern == 1 ? planPattern1(area, start, c) : planPattern2(area, start, c);
    ASSERT_TRUE(plan.ok) << plan.message;
    // A plain chaining of turns and forwards agrees with chainSegments.
    const std::vector<DrivePose2> poses = posesAlong(plan, start);
    DrivePose2 mine = start;
    std::vector<Eigen::Vector2d> visited{Eigen::Vector2d(start.x, start.y)};
    for (size_t k = 0; k < plan.segments.size(); ++k) {
      const DriveSegment& s = plan.segments[k];
      if (s.type == DriveSegment::Type::kTurn) mine.yaw += s.angle_rad;
      if (s.type == DriveSegment::Type::kForward) {
        mine.x += s.distance_m * std::cos(mine.yaw);
        mine.y += s.distance_m * std::sin(mine.yaw);
        visited.emplace_back(mine.x, mine.y);
      }
      ASSERT_NEAR(poses[k + 1].x, mine.x, 1e-9);
      ASSERT_NEAR(poses[k + 1].y, mine.y, 1e-9);
      ASSERT_NEAR(poses[k + 1].yaw, mine.yaw, 1e-9);
    }
    // The positions reached are the waypoints, in order.
    ASSERT_EQ(visited.size(), plan.waypoints_m.size());
    for (size_t k = 0; k < visited.size(); ++k)
      EXPECT_LT((visited[k] - plan.waypoints_m[k]).norm(), kMm) << k;
    // Each stop starts where it is planned.
    for (const PlannedStop& s : plan.stops) {
      const DrivePose2& at = poses[static_cast<size_t>(s.first_segment)];
      EXPECT_LT((Eigen::Vector2d(at.x, at.y) - s.position_m).norm(), kMm);
    }
    // An open rectangle is swept with short transfers: Pattern 1 row by row
    // from the lattice corner nearest the start, Pattern 2 hopping between
    // nearby corners of the overlapping loops.
    for (size_t k = 1; k < plan.stops.size(); ++k) {
      const PlannedStop &a = plan.stops[k - 1], &b = plan.stops[k];
      if (pattern == 1) {
        EXPECT_EQ(std::abs(a.lattice_i - b.lattice_i) + std::abs(a.lattice_j - b.lattice_j), 1)
            << k;
      } else {
        const int end_of_a = a.first_segment + a.segment_count;
        const Eigen::Vector2d from(poses[static_cast<size_t>(end_of_a)].x,
                                   poses[static_cast<size_t>(end_of_a)].y);
        const double stride = (1.0 - c.overlap) * std::hypot(c.loop_length_m, c.loop_width_m);
        EXPECT_LE((b.position_m - from).norm(), stride) << k;
      }
    }
    if (pattern == 1) {
      // 5.4 x 3.9 m within the margin: 4 x 3 spots 1.5 m apart, a full circle and a wait at each.
      EXPECT_EQ(plan.report.stops, 12);
      std::map<std::pair<int, int>, Eigen::Vector2d> at;
      for (const PlannedStop& s : plan.stops) {
        at[{s.lattice_i, s.lattice_j}] = s.position_m;
        EXPECT_NEAR(plan.segments[static_cast<size_t>(s.first_segment)].angle_rad, 2 * M_PI, 1e-12);
        EXPECT_EQ(plan.segments[static_cast<size_t>(s.first_segment)].type,
                  DriveSegment::Type::kTurn);
        EXPECT_EQ(plan.segments[static_cast<size_t>(s.first_segment + 1)].type,
                  DriveSegment::Type::kWait);
        EXPECT_NEAR(plan.segments[static_cast<size_t>(s.first_segment + 1)].duration_s,
                    c.spot_settle_s, 1e-12);
      }
      for (const auto& [ij, q] : at) {
        const auto right = at.find({ij.first + 1, ij.second});
        if (right != at.end()) {
          EXPECT_NEAR((right->second - q).norm(), c.spot_spacing_m, kMm);
        }
      }
      // The first spot is the lattice corner nearest the start.
      EXPECT_NEAR(planningToRect(area, plan.stops.front().position_m).x(), 5.25, kMm);
      EXPECT_NEAR(planningToRect(area, plan.stops.front().position_m).y(), 3.75, kMm);
    }
  }
}

TEST(PatternPlannerTest, BadConfigurationsThrowNamingTheField) {
  const PlanningRectangle area = rectangle(5.0, 4.0);
  const DrivePose2 start{2.0, 2.0, 0.0};
  auto withConfig = [&](const std::function<void(PatternPlannerConfig*)>& change) {
    PatternPlannerConfig c;
    change(&c);
    return thrown([&] { planPattern2(area, start, c); });
  };
  auto has = [](const std::string& what, const std::string& field) {
    EXPECT_NE(what.find(field), std::string::npos) << what;
  };
  has(thrown([&] { planPattern1(rectangle(-1.0, 4.0), start, PatternPlannerConfig()); }),
      "size_x_m");
  has(thrown([&] { planPattern2(rectangle(5.0, 0.0), start, PatternPlannerConfig()); }),
      "size_y_m");
  has(withConfig([](PatternPlannerConfig* c) { c->overlap = 1.0; }), "overlap");
  has(withConfig([](PatternPlannerConfig* c) { c->overlap = -0.1; }), "overlap");
  has(withConfig([](PatternPlannerConfig* c) { c->spot_spacing_m = 0.0; }), "spot_spacing_m");
  has(withConfig([](PatternPlannerConfig* c) { c->loop_length_m = -1.5; }), "loop_length_m");
  has(withConfig([](PatternPlannerConfig* c) { c->safety_margin_m = 0.1; }), "safety_margin_m");
  const std::string fast = withConfig([](PatternPlannerConfig* c) { c->linear_speed_mps = 0.9; });
  has(fast, "linear_speed_mps");
  has(fast, "base_max_v_mps");
  has(withConfig([](PatternPlannerConfig* c) { c->angular_speed_radps = 3.5; }),
      "angular_speed_radps");
  has(withConfig([](PatternPlannerConfig* c) { c->accel_mps2 = 1.5; }), "accel_mps2");
  has(withConfig([](PatternPlannerConfig* c) { c->free_threshold = 0; }), "free_threshold");
  PlanningGrid g = room(true);
  g.data.pop_back();
  has(thrown([&] { planPattern1(g, start, PatternPlannerConfig()); }), "grid data");
  has(thrown([] { estimatePlan({}, DrivePose2(), {0.2, 0.4, 0.0, 1.5}); }), "accel_mps2");
  // The defaults are valid, and a plan failure does not throw.
  EXPECT_NO_THROW(PatternPlannerConfig().validate());
  EXPECT_NO_THROW(planPattern2(rectangle(1.0, 1.0), {0.5, 0.5, 0.0}, PatternPlannerConfig()));
}

TEST(PatternPlannerTest, TheEstimateIntegratesTrapezoidalProfiles) {
  std::vector<DriveSegment> s(5);
  s[0].distance_m = 1.0;  // cruises at 0.2 m/s
  s[0].speed = 0.2;
  s[1].distance_m = -0.01;  // too short to reach the speed: a triangle
  s[2].type = DriveSegment::Type::kTurn;
  s[2].angle_rad = -2 * M_PI;  // no speed of its own: the limit's 0.4 rad/s
  s[3].type = DriveSegment::Type::kWait;
  s[3].duration_s = 2.0;
  s[4].distance_m = 1.0;  // 1 m/s requested, capped at the limit's 0.2
  s[4].speed = 1.0;
  const MotionLimits limits{0.2, 0.4, 0.5, 1.5};
  const PlanEstimate e = estimatePlan(s, DrivePose2(), limits);
  const double expected = 2 * (1.0 / 0.2 + 0.2 / 0.5) + 2.0 * std::sqrt(0.01 / 0.5) +
                          (2 * M_PI / 0.4 + 0.4 / 1.5) + 2.0;
  EXPECT_NEAR(e.duration_s, expected, 1e-9);
  EXPECT_NEAR(e.length_m, 2.01, 1e-12);
  EXPECT_NEAR(e.turned_rad, 2 * M_PI, 1e-12);
  double peak = 0.0;
  const double integrated =
      integrateProfile(1.0, 0.2, 0.5, &peak) + integrateProfile(0.01, 0.2, 0.5, &peak);
  EXPECT_NEAR(1.0 / 0.2 + 0.2 / 0.5 + 2.0 * std::sqrt(0.01 / 0.5), integrated, 1e-3);
  EXPECT_NEAR(peak, 0.2, 1e-12);
  // A goto: a turn to its bearing, then the straight leg.
  DriveSegment go;
  go.type = DriveSegment::Type::kGoto;
  go.goal_m = Eigen::Vector2d(0.0, 2.0);
  const PlanEstimate g = estimatePlan({go}, DrivePose2(), limits);
  EXPECT_NEAR(g.length_m, 2.0, 1e-12);
  EXPECT_NEAR(g.turned_rad, M_PI / 2, 1e-12);
  EXPECT_NEAR(g.duration_s, (M_PI / 2 / 0.4 + 0.4 / 1.5) + (2.0 / 0.2 + 0.2 / 0.5), 1e-9);
}

TEST(PatternPlannerTest, CoverageIsTheShareOfTheFreeAreaInRangeOfThePath) {
  double with_door = 0.0, without_door = 0.0;
  for (bool door : {true, false}) {
    SCOPED_TRACE(door ? "door" : "no door");
    const PlanningGrid g = room(door);
    PatternPlannerConfig c;
    c.coverage_range_m = 1.0;
    const DrivePose2 start = poseInGrid(g, 1.0, 1.0, 0.0);
    const PatternPlan plan = planPattern1(g, start, c);
    ASSERT_TRUE(plan.ok) << plan.message;
    // Brute force on the cell centres.
    const std::vector<Eigen::Vector2d> samples = pathSamples(plan, start, 0.5 * g.resolution_m);
    int free = 0, covered = 0;
    for (int j = 0; j < g.height; ++j) {
      for (int i = 0; i < g.width; ++i) {
        const int v = g.data[static_cast<size_t>(j) * g.width + i];
        if (!(v >= 0 && v < c.free_threshold)) continue;
        ++free;
        const Eigen::Vector2d q = gridToPlanning(
            g, Eigen::Vector2d((i + 0.5) * g.resolution_m, (j + 0.5) * g.resolution_m));
        double d = std::numeric_limits<double>::infinity();
        for (const Eigen::Vector2d& s : samples) d = std::min(d, (s - q).squaredNorm());
        if (std::sqrt(d) <= c.coverage_range_m) ++covered;
      }
    }
    EXPECT_NEAR(plan.report.free_area_m2, free * g.resolution_m * g.resolution_m, 1e-9);
    EXPECT_NEAR(plan.report.coverage, static_cast<double>(covered) / free, 0.01);
    EXPECT_LT(plan.report.eroded_area_m2, plan.report.free_area_m2);
    (door ? with_door : without_door) = plan.report.coverage;
  }
  EXPECT_GT(with_door, 0.75);
  EXPECT_LT(without_door, with_door - 0.3);  // the far room is out of reach
  // The camera's 3 m reaches all of an open 6 x 4 m rectangle.
  const PatternPlan open =
      planPattern2(rectangle(6.0, 4.0), {1.0, 1.0, 0.0}, PatternPlannerConfig());
  ASSERT_TRUE(open.ok) << open.message;
  EXPECT_DOUBLE_EQ(open.report.coverage, 1.0);
}

TEST(PatternPlannerTest, TheExecutorDrivesAPlanWithinTheLimitsAndTheMargin) {
  const PlanningGrid g = room(true);
  const Obstacles obstacles(g);
  PatternPlannerConfig c;
  c.loop_settle_s = 0.0;
  const DrivePose2 start = poseInGrid(g, 5.0, 2.5, 0.0);
  const PatternPlan plan = planPattern2(g, start, c);
  ASSERT_TRUE(plan.ok) << plan.message;
  PatternExecutorConfig ec;
  ec.follower.linear_speed_mps = c.linear_speed_mps;
  ec.follower.angular_speed_radps = c.angular_speed_radps;
  ec.max_v_mps = c.linear_speed_mps;
  ec.max_w_radps = c.angular_speed_radps;
  ec.max_accel_mps2 = c.accel_mps2;
  ec.max_alpha_radps2 = c.alpha_radps2;
  PatternExecutor ex(plan.segments, ec);
  DrivePose2 pose = start;
  ex.start(0.0, pose);
  const double dt = 0.02;
  double t = 0.0, v0 = 0.0, w0 = 0.0, max_dv = 0.0, max_dw = 0.0, max_v = 0.0, max_w = 0.0;
  double nearest = std::numeric_limits<double>::infinity();
  for (; t < 5.0 * plan.report.duration_s && ex.state() != PatternState::kDone; t += dt) {
    const auto [v, w] = ex.update(t, pose, false);
    max_v = std::max(max_v, std::abs(v));
    max_w = std::max(max_w, std::abs(w));
    // Speeding up within the planner's accelerations (braking has the
    // executor's deceleration limits).
    if (std::abs(v) > std::abs(v0)) max_dv = std::max(max_dv, std::abs(v - v0) / dt);
    if (std::abs(w) > std::abs(w0)) max_dw = std::max(max_dw, std::abs(w - w0) / dt);
    v0 = v;
    w0 = w;
    pose.x += v * std::cos(pose.yaw) * dt;
    pose.y += v * std::sin(pose.yaw) * dt;
    pose.yaw += w * dt;
    nearest = std::min(nearest, obstacles.clearance(Eigen::Vector2d(pose.x, pose.y)));
  }
  ASSERT_EQ(ex.state(), PatternState::kDone) << ex.progress();
  const DrivePose2 end = chainSegments(plan.segments, start).back();
  EXPECT_NEAR(pose.x, end.x, 0.03);
  EXPECT_NEAR(pose.y, end.y, 0.03);
  EXPECT_LE(max_v, c.linear_speed_mps + 1e-9);
  EXPECT_LE(max_w, c.angular_speed_radps + 1e-9);
  EXPECT_LE(max_dv, c.accel_mps2 + 1e-6);
  EXPECT_LE(max_dw, c.alpha_radps2 + 1e-6);
  EXPECT_GE(nearest, c.safety_margin_m - 0.03);  // the follower's tracking error
  // The estimate is close (the executor blends the ends of consecutive
  // segments, and its follower brakes on softer ramps).
  EXPECT_NEAR(t, plan.report.duration_s, 0.15 * plan.report.duration_s);
}

}  // namespace
}  // namespace groundfusion
