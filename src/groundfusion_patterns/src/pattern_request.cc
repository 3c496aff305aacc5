#include "groundfusion_patterns/pattern_request.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <stdexcept>

namespace groundfusion_patterns {

namespace gf = groundfusion;

namespace {

__attribute__((format(printf, 1, 2))) std::string strprintf(const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, args);
  va_end(args);
  return buf;
}

constexpr double kEps = 1e-9;

/// A speed or limit of the request, the base's limit on it and (for the
/// command limits) the ceiling's.
struct Checked {
  const char* name;
  double value;
  const char* unit;
  const char* base_name;
  double base;
  const char* ceiling_name;  // null: a speed, bounded by its limit instead
  double ceiling;
};

double clamp01(double v) { return std::clamp(std::isfinite(v) ? v : 0.0, 0.0, 1.0); }

}  // namespace

gf::PatternPlannerConfig plannerConfigOf(const PatternRequest& r) {
  gf::PatternPlannerConfig pc = r.planner;
  pc.linear_speed_mps = r.executor.follower.linear_speed_mps;
  pc.angular_speed_radps = r.executor.follower.angular_speed_radps;
  pc.accel_mps2 = r.executor.max_accel_mps2;
  pc.alpha_radps2 = r.executor.max_alpha_radps2;
  return pc;
}

CommandLimits limitsOf(const gf::PatternExecutorConfig& c) {
  return {c.max_v_mps, c.max_w_radps, c.max_accel_mps2, c.max_alpha_radps2};
}

PlannedRequest planRequest(const PatternRequest& r, const gf::DrivePose2& start, const gf::PlanningGrid* grid,
                           const CommandLimits* ceiling) {
  PlannedRequest out;
  auto refuse = [&out](const std::string& why) {
    out.ok = false;
    out.message = why;
    out.segments.clear();
    return out;
  };
  if (r.pattern != 1 && r.pattern != 2) return refuse(strprintf("pattern must be 1 or 2, got %d", r.pattern));

  const gf::PatternExecutorConfig& e = r.executor;
  const gf::PatternPlannerConfig& base = r.planner;
  const CommandLimits top = ceiling ? *ceiling : CommandLimits{base.base_max_v_mps, base.base_max_w_radps,
                                                               base.base_max_accel_mps2, base.base_max_alpha_radps2};
  const Checked checked[] = {
      {"linear_speed_mps", e.follower.linear_speed_mps, "m/s", "base_max_v_mps", base.base_max_v_mps, nullptr, 0},
      {"angular_speed_radps", e.follower.angular_speed_radps, "rad/s", "base_max_w_radps", base.base_max_w_radps,
       nullptr, 0},
      {"max_v_mps", e.max_v_mps, "m/s", "base_max_v_mps", base.base_max_v_mps, "max_v_mps", top.max_v_mps},
      {"max_w_radps", e.max_w_radps, "rad/s", "base_max_w_radps", base.base_max_w_radps, "max_w_radps",
       top.max_w_radps},
      {"max_accel_mps2", e.max_accel_mps2, "m/s^2", "base_max_accel_mps2", base.base_max_accel_mps2,
       "max_accel_mps2", top.max_accel_mps2},
      {"max_alpha_radps2", e.max_alpha_radps2, "rad/s^2", "base_max_alpha_radps2", base.base_max_alpha_radps2,
       "max_alpha_radps2", top.max_alpha_radps2},
  };
  for (const Checked& c : checked) {
    if (!(c.base > 0.0) || !std::isfinite(c.base))
      return refuse(strprintf("%s (the base's limit) must be > 0, got %g", c.base_name, c.base));
    if (!(c.value > 0.0) || !std::isfinite(c.value))
      return refuse(strprintf("%s must be > 0, got %g", c.name, c.value));
    if (c.value > c.base + kEps) {
      return refuse(strprintf("%s = %.3g %s is above the base's limit %s = %.3g %s", c.name, c.value, c.unit,
                              c.base_name, c.base, c.unit));
    }
    if (ceiling && c.ceiling_name && c.value > c.ceiling + kEps) {
      return refuse(strprintf("%s = %.3g %s is above the executor's limit ~%s = %.3g %s", c.name, c.value,
                              c.unit, c.ceiling_name, c.ceiling, c.unit));
    }
  }
  if (e.follower.linear_speed_mps > e.max_v_mps + kEps) {
    return refuse(strprintf("linear_speed_mps must be <= max_v_mps: %.3g > %.3g m/s", e.follower.linear_speed_mps,
                            e.max_v_mps));
  }
  if (e.follower.angular_speed_radps > e.max_w_radps + kEps) {
    return refuse(strprintf("angular_speed_radps must be <= max_w_radps: %.3g > %.3g rad/s",
                            e.follower.angular_speed_radps, e.max_w_radps));
  }
  try {
    e.validate();
  } catch (const std::invalid_argument& ex) {
    return refuse(ex.what());
  }
  out.executor = e;

  try {
    if (r.area == PatternArea::kNone) {
      if (r.pattern == 1) {
        const gf::Pattern1Config& p = r.pattern1;
        out.segments = gf::pattern1Segments(p);
        out.description = p.spots == 1 ? std::string("Pattern 1: 1 spot")
                                       : strprintf("Pattern 1: %d spots %.2f m apart", p.spots, p.spacing_m);
      } else {
        const gf::Pattern2Config& p = r.pattern2;
        out.segments = gf::pattern2Segments(p);
        out.description = strprintf("Pattern 2: %d loops from %.2f x %.2f m, growing %.2f m", p.loops,
                                    p.length_m, p.width_m, p.growth_m);
      }
      out.message = out.description;
    } else {
      const gf::PatternPlannerConfig pc = plannerConfigOf(r);
      gf::PatternPlan plan;
      std::string where;
      if (r.area == PatternArea::kRectangle) {
        const gf::PlanningRectangle& a = r.rectangle;
        plan = r.pattern == 1 ? gf::planPattern1(a, start, pc) : gf::planPattern2(a, start, pc);
        where = strprintf(" over the %.2f x %.2f m rectangle", a.size_x_m, a.size_y_m);
      } else {
        if (!grid) return refuse("an occupancy grid is needed for area GRID");
        plan = r.pattern == 1 ? gf::planPattern1(*grid, start, pc) : gf::planPattern2(*grid, start, pc);
        where = strprintf(" over the grid's free space (%d x %d cells of %.3f m)", grid->width, grid->height,
                          grid->resolution_m);
      }
      if (!plan.ok) return refuse(plan.message);
      out.segments = plan.segments;
      out.coverage = plan.report.coverage;
      out.message = plan.message;
      if (r.pattern == 1) {
        out.description = strprintf("Pattern 1%s: %d spots %.2f m apart", where.c_str(), plan.report.stops,
                                    pc.spot_spacing_m);
      } else {
        out.description = strprintf("Pattern 2%s: %d loops of %.2f x %.2f m overlapping %.0f %%", where.c_str(),
                                    plan.report.stops, pc.loop_length_m, pc.loop_width_m, 100.0 * pc.overlap);
      }
    }
    out.estimate = gf::estimatePlan(
        out.segments, start,
        {e.follower.linear_speed_mps, e.follower.angular_speed_radps, e.max_accel_mps2, e.max_alpha_radps2});
  } catch (const std::invalid_argument& ex) {
    return refuse(ex.what());
  }
  out.ok = true;
  return out;
}

std::string describeSegment(const gf::DriveSegment& s) {
  using T = gf::DriveSegment::Type;
  switch (s.type) {
    case T::kForward: return strprintf("forward %.2f m", s.distance_m);
    case T::kTurn: return strprintf("turn %.0f deg", s.angle_rad * 180.0 / M_PI);
    case T::kArc: return strprintf("arc %.0f deg, radius %.2f m", s.angle_rad * 180.0 / M_PI, s.radius_m);
    case T::kWait: return strprintf("wait %.1f s", s.duration_s);
    case T::kGoto: return strprintf("goto (%.2f, %.2f)", s.goal_m.x(), s.goal_m.y());
  }
  return "?";
}

PlanProgress::PlanProgress(const std::vector<gf::DriveSegment>& segments, const gf::DrivePose2& start,
                           const gf::MotionLimits& limits)
    : segments_(segments) {
  ends_ = gf::chainSegments(segments_, start);
  for (size_t k = 0; k < segments_.size(); ++k) {
    starts_.push_back(k == 0 ? start : ends_[k - 1]);
    const gf::PlanEstimate e = gf::estimatePlan({segments_[k]}, starts_[k], limits);
    length_m_.push_back(e.length_m);
    duration_s_.push_back(e.duration_s);
    total_.length_m += e.length_m;
    total_.turned_rad += e.turned_rad;
    total_.duration_s += e.duration_s;
  }
}

PlanProgress::Left PlanProgress::left(int index, const gf::DrivePose2& pose, double in_segment_s) const {
  Left out;
  const int n = static_cast<int>(segments_.size());
  if (index < 0) index = 0;
  if (index >= n) {
    out.progress = 1.0;
    return out;
  }
  using T = gf::DriveSegment::Type;
  const size_t k = static_cast<size_t>(index);
  const gf::DriveSegment& s = segments_[k];
  const gf::DrivePose2 &a = starts_[k], &b = ends_[k];
  double frac = 1.0;  // of the current segment still to go
  switch (s.type) {
    case T::kForward:
      if (std::abs(s.distance_m) > kEps) {
        const double along = (b.x - pose.x) * std::cos(a.yaw) + (b.y - pose.y) * std::sin(a.yaw);
        frac = clamp01(along / s.distance_m);
      }
      break;
    case T::kTurn:
    case T::kArc:
      if (std::abs(s.angle_rad) > kEps) frac = clamp01((b.yaw - pose.yaw) / s.angle_rad);
      break;
    case T::kWait:
      frac = s.duration_s > 0.0 ? clamp01(1.0 - in_segment_s / s.duration_s) : 0.0;
      break;
    case T::kGoto: {
      const double whole = std::hypot(b.x - a.x, b.y - a.y);
      frac = whole > kEps ? clamp01(std::hypot(b.x - pose.x, b.y - pose.y) / whole) : 0.0;
      break;
    }
  }
  out.distance_m = frac * length_m_[k];
  out.time_s = frac * duration_s_[k];
  for (size_t j = k + 1; j < segments_.size(); ++j) {
    out.distance_m += length_m_[j];
    out.time_s += duration_s_[j];
  }
  out.progress = total_.duration_s > 0.0 ? clamp01(1.0 - out.time_s / total_.duration_s) : 0.0;
  return out;
}

}  // namespace groundfusion_patterns
