// The movement-pattern planner: lays the paper's patterns (DESIGN.md 2.7)
// over an area to map and turns them into drive segments that DriveFollower /
// PatternExecutor drive from a start pose. The fixed patterns of
// movement_patterns.h (pattern1Segments, pattern2Segments: growth from a
// corner) stay the default when no area is given; this is an addition.
//
// Model:
//  - The area is an occupancy grid (nav_msgs/OccupancyGrid layout) or a
//    rectangle, rasterised into one (all free inside). A cell is free when
//    0 <= value < free_threshold; unknown (-1), occupied and everything
//    outside the grid is an obstacle (the cell's whole square).
//  - The base is a disc (the Kobuki, radius 0.18 m) and drives its centre
//    along the plan; an in-place turn sweeps only that disc. A pose is safe
//    when its centre keeps safety_margin_m (>= base_radius_m) from every
//    obstacle. Clearances come from an exact Euclidean distance transform of
//    the cell centres (cv::distanceTransform) as a conservative lower bound
//    (1-Lipschitz over the four nearest centres, minus half a cell diagonal).
//  - Legs are checked by samples every half cell, each needing a quarter cell
//    more than the margin, so that the points between keep the margin too.
//  - Eroded free space: the cells every point of which passes that check
//    (centre clearance >= margin + half a cell diagonal + a quarter cell:
//    0.05 m over the margin with 0.05 m cells). The start, the spots, the
//    loop corners and the transfer paths (8-connected shortest paths through
//    these cells, shortcut where a straight leg passes) lie in it; the loop
//    sides and the whole plan are checked leg by leg.
//  - Pattern 1: spots on a square lattice (spot_spacing_m) centred on the
//    eroded free space's bounding box; at each a full circle in place and a
//    settle wait.
//    Pattern 2: rectangular loops (loop_length_m along the area's x axis,
//    loop_width_m along y) tiling the eroded free space (the tiling centred on
//    its bounding box, the loops whose sides pass kept), neighbours sharing
//    `overlap` of their length (along x) or width (along y); each loop is
//    driven closed from its corner nearest to the robot.
//  - Order: nearest first by path length through the eroded free space (a
//    loop by its nearest corner); ties go first to one whose lattice
//    neighbours are all visited (it would be stranded), then to a
//    boustrophedon order from the lattice corner nearest the start: Pattern 1
//    sweeps an open rectangle row by row, Pattern 2 hops between the nearby
//    corners of its overlapping loops. Spots / loops that fit but cannot be
//    reached from the start (a wall without a door) are left out and counted
//    in the report.
//  - Segments: turns (wrapped to [-pi, pi], except the circles and the loops'
//    quarter turns) and forwards, each carrying its speed (the configured
//    linear / angular speed), plus waits.
// Frames: the planning frame holds the grid's origin, the rectangle and the
// start pose; the lattices are aligned with the grid's (rectangle's) axes.
// Units: metres, radians, seconds. Pure functions, no state.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "groundfusion_core/motion/drive_follower.h"

namespace groundfusion {

/// A 2D occupancy grid, laid out as nav_msgs/OccupancyGrid.
struct PlanningGrid {
  int width = 0;   // cells along the grid's x axis
  int height = 0;  // cells along its y axis
  double resolution_m = 0.05;
  /// Pose of cell (0, 0)'s outer corner in the planning frame; cell (i, j)
  /// covers [i, i + 1) x [j, j + 1) * resolution_m in the grid's axes.
  double origin_x_m = 0.0, origin_y_m = 0.0, origin_yaw_rad = 0.0;
  std::vector<int8_t> data;  // row-major (index j * width + i): -1 unknown, 0..100 occupancy
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// A rectangle to cover: one corner, its x side along yaw and its y side to
/// the left, in the planning frame.
struct PlanningRectangle {
  double origin_x_m = 0.0, origin_y_m = 0.0, yaw_rad = 0.0;
  double size_x_m = 0.0, size_y_m = 0.0;
  void validate() const;
};

/// The rectangle as a grid in its own axes (origin its corner): the cells
/// wholly inside it, all free.
PlanningGrid rasterise(const PlanningRectangle& rectangle, double resolution_m);

struct PatternPlannerConfig {
  // The base and the free space.
  double base_radius_m = 0.18;           // Kobuki
  double safety_margin_m = 0.30;         // centre to any obstacle; >= base_radius_m
  int free_threshold = 25;               // a cell is free when 0 <= value < this (1..100)
  double rectangle_resolution_m = 0.05;  // rasterising a rectangle area
  // Speeds put on the segments (DriveSegment.speed) and the accelerations of
  // the duration estimate, each at most the base's limit below.
  double linear_speed_mps = 0.2;  // the paper's speeds
  double angular_speed_radps = 0.4;
  double accel_mps2 = 0.5;
  double alpha_radps2 = 1.5;
  // The base's limits (Kobuki; accelerations as DriveFollowerConfig's).
  double base_max_v_mps = 0.7;
  double base_max_w_radps = 3.14;
  double base_max_accel_mps2 = 1.0;
  double base_max_alpha_radps2 = 3.0;
  // Pattern 1.
  double spot_spacing_m = 1.5;     // lattice pitch; about half the camera's useful range
  double circle_rad = 2.0 * M_PI;  // the turn at each spot (positive: counter-clockwise)
  double spot_settle_s = 1.0;      // standing still after each circle
  // Pattern 2.
  double loop_length_m = 1.5;  // along the area's x axis
  double loop_width_m = 1.0;   // along its y axis
  double overlap = 0.3;        // share of length / width adjacent loops have in common, [0, 1)
  bool clockwise = false;      // loop direction
  double loop_settle_s = 1.0;  // standing still after each loop
  // Report.
  double coverage_range_m = 3.0;  // the camera's useful range
  /// Throws std::invalid_argument naming the bad field (and the base's limit
  /// for a speed or acceleration above it).
  void validate() const;
};

/// Speeds and accelerations of the duration estimate.
struct MotionLimits {
  double linear_speed_mps = 0.2;  // cap, and the speed of segments without one
  double angular_speed_radps = 0.4;
  double accel_mps2 = 0.5;
  double alpha_radps2 = 1.5;
};

struct PlanEstimate {
  double length_m = 0.0;    // driven (forward, arc, goto legs)
  double turned_rad = 0.0;  // turned in place, absolute (turns, goto headings)
  double duration_s = 0.0;  // waits included
};

/// Length and duration of a segment list from `start` (goto goals in the
/// frame `start` is given in): each forward, arc and turn an ideal
/// trapezoidal profile (accelerate, cruise at the segment's speed capped by
/// the limits, brake to standstill), a goto an in-place turn to its bearing
/// then a straight leg. PatternExecutor's drive differs by a few per cent: it
/// blends the ends of consecutive segments, and its follower brakes on softer
/// ramps. Throws std::invalid_argument for a limit <= 0.
PlanEstimate estimatePlan(const std::vector<DriveSegment>& segments, const DrivePose2& start,
                          const MotionLimits& limits);

/// The pose after each segment, chained nominally from `start` (goto goals
/// in the frame `start` is given in), as DriveFollower::plannedPoses().
std::vector<DrivePose2> chainSegments(const std::vector<DriveSegment>& segments,
                                      const DrivePose2& start);

struct PlanCheck {
  bool ok = false;
  int segment = -1;  // the first segment leaving the safe space (-1: none, or the start)
  double min_clearance_m = 0.0;  // lower bound along the path (centre to obstacle)
  std::string message;
};

/// Whether every pose of the segments chained from `start` (sampled every
/// half cell, turns and waits at their spot) keeps config.safety_margin_m
/// from the grid's obstacles. Works for any segment list (e.g. the fixed
/// patterns).
PlanCheck checkPlan(const std::vector<DriveSegment>& segments, const DrivePose2& start,
                    const PlanningGrid& grid, const PatternPlannerConfig& config);

/// A spot (Pattern 1) or a loop (Pattern 2) of a plan.
struct PlannedStop {
  Eigen::Vector2d position_m{0.0, 0.0};  // the spot, or the loop's start corner (planning frame)
  double yaw_rad = 0.0;   // heading there before its first segment (a loop: along its first side)
  int first_segment = 0;  // its circle turn / its first side
  int segment_count = 0;  // turn + wait, or 4 x (forward, quarter turn) + wait
  int lattice_i = 0, lattice_j = 0;  // its place on the lattice (area x, y)
};

struct PatternPlanReport {
  int stops = 0;        // spots or loops planned
  int unreachable = 0;  // that fit but cannot be reached from the start
  double path_length_m = 0.0;
  double turned_rad = 0.0;
  double duration_s = 0.0;       // estimatePlan with the config's speeds and accelerations
  double min_clearance_m = 0.0;  // lower bound along the path (checkPlan)
  double free_area_m2 = 0.0;     // the raw free cells
  double eroded_area_m2 = 0.0;   // the eroded free space's cells
  /// Share of the RAW free area within coverage_range_m of the path (grid
  /// cells; no occlusion or field of view: what the camera could see).
  double coverage = 0.0;
  /// Pattern 2: pairs of planned loops next to each other on the lattice and
  /// the share of length (along x) or width (along y) they have in common,
  /// measured on the chained segments.
  int adjacent_pairs = 0;
  double overlap_min = 0.0, overlap_max = 0.0;
};

struct PatternPlan {
  bool ok = false;
  std::string message;                 // refused: why; planned: a summary (and what was left out)
  std::vector<DriveSegment> segments;  // from the start pose
  std::vector<PlannedStop> stops;      // in driving order
  /// The path's vertices in the planning frame: the start, then where each
  /// forward segment ends (transfer bends, spots, loop corners).
  std::vector<Eigen::Vector2d> waypoints_m;
  PatternPlanReport report;
};

/// Pattern 1 over the grid's free space, from `start`. Throws
/// std::invalid_argument for a bad config or grid; a plan that does not fit
/// is returned with ok = false and the reason.
PatternPlan planPattern1(const PlanningGrid& area, const DrivePose2& start,
                         const PatternPlannerConfig& config);
/// The same over a rectangle (rasterised at config.rectangle_resolution_m).
PatternPlan planPattern1(const PlanningRectangle& area, const DrivePose2& start,
                         const PatternPlannerConfig& config);
/// Pattern 2 over the grid's free space, from `start`.
PatternPlan planPattern2(const PlanningGrid& area, const DrivePose2& start,
                         const PatternPlannerConfig& config);
PatternPlan planPattern2(const PlanningRectangle& area, const DrivePose2& start,
                         const PatternPlannerConfig& config);

}  // namespace groundfusion
