// What the pattern executor is asked to drive (the node's parameters, or an
// ExecutePattern action goal) turned into drive segments: a fixed pattern
// from the start pose (movement_patterns.h: pattern1Segments /
// pattern2Segments), or one planned over an area (pattern_planner.h: a
// rectangle, or an occupancy grid's free space), its speeds and limits
// checked against the base's and the executor's. A request that cannot be
// driven is refused with the reason; nothing throws. PlanProgress estimates
// what is left of a plan while it is driven (the action's feedback).
// ROS-free; pure functions, PlanProgress is immutable (any thread).
// Units: metres, radians, seconds.
#pragma once

#include <string>
#include <vector>

#include "groundfusion_core/motion/drive_follower.h"
#include "groundfusion_core/motion/movement_patterns.h"
#include "groundfusion_core/motion/pattern_planner.h"

namespace groundfusion_patterns {

enum class PatternArea {
  kNone,       // the fixed pattern from the start pose
  kRectangle,  // planned over `rectangle`
  kGrid,       // planned over a grid's free space
};

struct PatternRequest {
  int pattern = 1;  // 1 or 2
  PatternArea area = PatternArea::kNone;
  groundfusion::Pattern1Config pattern1;       // kNone, pattern 1
  groundfusion::Pattern2Config pattern2;       // kNone, pattern 2
  groundfusion::PlanningRectangle rectangle;   // kRectangle, in the frame of the start pose
  /// kRectangle, kGrid: margin, lattice, loops, settle times. Its speeds and
  /// accelerations are set from `executor`; its base_max_* are the base's
  /// limits, which every request is checked against.
  groundfusion::PatternPlannerConfig planner;
  groundfusion::PatternExecutorConfig executor;  // speeds and command limits
};

/// request.planner with the speeds and accelerations of request.executor
/// (what planRequest plans with).
groundfusion::PatternPlannerConfig plannerConfigOf(const PatternRequest& request);

/// The highest command limits a request may ask for (the node's own).
struct CommandLimits {
  double max_v_mps = 0.0, max_w_radps = 0.0, max_accel_mps2 = 0.0, max_alpha_radps2 = 0.0;
};
CommandLimits limitsOf(const groundfusion::PatternExecutorConfig& config);

struct PlannedRequest {
  bool ok = false;
  /// Refused: why (naming the field and the values). Planned: the planner's
  /// summary, or the description for a fixed pattern.
  std::string message;
  std::string description;  // "Pattern 2: 2 loops from 1.00 x 0.80 m, growing 0.20 m"
  std::vector<groundfusion::DriveSegment> segments;
  groundfusion::PatternExecutorConfig executor;  // validated
  groundfusion::PlanEstimate estimate;           // at the request's speeds and accelerations
  double coverage = -1.0;                        // planned patterns (report.coverage); -1 fixed
};

/// Checks and plans `request` from `start` (in the frame of the rectangle or
/// the grid; for a fixed pattern any frame). `grid` is needed for kGrid.
/// `ceiling`: the limits the request may not exceed (an action goal: the
/// node's); null: only the base's (request.planner.base_max_*).
PlannedRequest planRequest(const PatternRequest& request, const groundfusion::DrivePose2& start,
                           const groundfusion::PlanningGrid* grid, const CommandLimits* ceiling);

/// "forward 1.00 m", "turn 90 deg", "arc 45 deg", "wait 1.0 s", "goto (1.00, 2.00)".
std::string describeSegment(const groundfusion::DriveSegment& segment);

/// Per segment the planned length and duration (estimatePlan with the
/// request's speeds and accelerations) and the nominal end pose
/// (chainSegments): what is left from the executor's segment index and the
/// odometry pose.
class PlanProgress {
 public:
  PlanProgress() = default;
  PlanProgress(const std::vector<groundfusion::DriveSegment>& segments, const groundfusion::DrivePose2& start,
               const groundfusion::MotionLimits& limits);

  struct Left {
    double distance_m = 0.0;
    double time_s = 0.0;
    double progress = 0.0;  // 1 - time_s / the planned duration, in [0, 1]
  };
  /// `index`: the segment being driven (>= count: done); `pose`: the
  /// odometry (yaw unwrapped, as the executor's); `in_segment_s`: how long
  /// that segment has been driven (for waits).
  Left left(int index, const groundfusion::DrivePose2& pose, double in_segment_s) const;
  double distance_m() const { return total_.length_m; }
  double duration_s() const { return total_.duration_s; }

 private:
  std::vector<groundfusion::DriveSegment> segments_;
  std::vector<groundfusion::DrivePose2> starts_, ends_;
  std::vector<double> length_m_, duration_s_;
  groundfusion::PlanEstimate total_;
};

}  // namespace groundfusion_patterns
