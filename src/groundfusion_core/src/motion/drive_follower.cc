#include "groundfusion_core/motion/drive_follower.h"

#include <algorithm>
#include <cmath>

namespace groundfusion {
namespace {

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
double sgn(double a) { return a < 0 ? -1.0 : 1.0; }

}  // namespace

DriveFollower::DriveFollower(const std::vector<DriveSegment>& segments,
                             const DriveFollowerConfig& config, const Pose2& origin,
                             const Pose2& feedback_in_goal)
    : config_(config) {
  // goto goals: from the goal frame into the feedback frame.
  auto toFeedback = [&](const Eigen::Vector2d& w) {
    const double c = std::cos(feedback_in_goal.yaw), s = std::sin(feedback_in_goal.yaw);
    const Eigen::Vector2d d = w - Eigen::Vector2d(feedback_in_goal.x, feedback_in_goal.y);
    return Eigen::Vector2d(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
  };
  Pose2 cur = origin;
  for (int rep = 0; rep < config.repeat; ++rep) {
    for (const DriveSegment& s : segments) {
      Planned p;
      p.seg = s;
      p.start = cur;
      Pose2 g = cur;
      switch (s.type) {
        case DriveSegment::Type::kForward:
          g.x += s.distance_m * std::cos(cur.yaw);
          g.y += s.distance_m * std::sin(cur.yaw);
          break;
        case DriveSegment::Type::kTurn:
          g.yaw += s.angle_rad;
          break;
        case DriveSegment::Type::kArc: {
          const double side = sgn(s.angle_rad);
          const double cx = cur.x - side * s.radius_m * std::sin(cur.yaw);
          const double cy = cur.y + side * s.radius_m * std::cos(cur.yaw);
          const double a0 = std::atan2(cur.y - cy, cur.x - cx);
          g.x = cx + s.radius_m * std::cos(a0 + s.angle_rad);
          g.y = cy + s.radius_m * std::sin(a0 + s.angle_rad);
          g.yaw += s.angle_rad;
          break;
        }
        case DriveSegment::Type::kWait:
          break;
        case DriveSegment::Type::kGoto: {
          const Eigen::Vector2d goal = toFeedback(s.goal_m);
          const double dx = goal.x() - cur.x, dy = goal.y() - cur.y;
          if (std::hypot(dx, dy) > 1e-9) g.yaw = cur.yaw + wrap(std::atan2(dy, dx) - cur.yaw);
          p.start.yaw = g.yaw;
          g.x = goal.x();
          g.y = goal.y();
          break;
        }
      }
      p.goal = g;
      plan_.push_back(p);
      cur = g;
    }
  }
}

std::vector<DriveFollower::Pose2> DriveFollower::plannedPoses() const {
  std::vector<Pose2> out;
  for (const auto& p : plan_) out.push_back(p.goal);
  return out;
}

bool DriveFollower::control(const Planned& p, double t_s, const Pose2& pose,
                            std::pair<double, double>* cmd) {
  const double tol = config_.position_tolerance_m, atol = config_.angle_tolerance_rad;
  // Braking ramps use half the acceleration limits for margin.
  const double a = 0.5 * config_.max_accel_mps2, alpha = 0.5 * config_.max_alpha_radps2;
  const double vmax = p.seg.speed > 0 && p.seg.type != DriveSegment::Type::kTurn ? p.seg.speed
                                                                                : config_.linear_speed_mps;
  const double wmax = p.seg.speed > 0 && p.seg.type == DriveSegment::Type::kTurn ? p.seg.speed
                                                                                : config_.angular_speed_radps;
  const double kCross = 2.0, kHeading = 2.5;
  switch (p.seg.type) {
    case DriveSegment::Type::kForward: {
      const double dir = sgn(p.seg.distance_m);
      const double c = std::cos(p.start.yaw), s = std::sin(p.start.yaw);
      const double rem = dir * ((p.goal.x - pose.x) * c + (p.goal.y - pose.y) * s);
      if (rem < tol) return false;
      const double cross = -(pose.x - p.start.x) * s + (pose.y - p.start.y) * c;  // left +
      const double v = std::min(vmax, std::max(0.03, std::sqrt(2.0 * a * rem)));
      const double yaw_des = p.start.yaw - dir * std::atan(kCross * cross);
      const double w = std::clamp(kHeading * wrap(yaw_des - pose.yaw), -wmax * 2, wmax * 2);
      *cmd = {dir * v, w};
      return true;
    }
    case DriveSegment::Type::kTurn: {
      const double err = p.goal.yaw - pose.yaw;
      if (std::abs(err) < atol || sgn(err) != sgn(p.seg.angle_rad)) return false;
      const double w = std::min(wmax, std::max(0.05, std::sqrt(2.0 * alpha * std::abs(err))));
      *cmd = {0.0, sgn(err) * w};
      return true;
    }
    case DriveSegment::Type::kArc: {
      const double side = sgn(p.seg.angle_rad);
      const double swept = side * (pose.yaw - p.start.yaw);
      const double remaining = std::abs(p.seg.angle_rad) - swept;
      if (remaining < atol) return false;
      const double r = p.seg.radius_m;
      const double cx = p.start.x - side * r * std::sin(p.start.yaw);
      const double cy = p.start.y + side * r * std::cos(p.start.yaw);
      const double dist = std::hypot(pose.x - cx, pose.y - cy);
      const double radial = dist - r;  // > 0: outside the circle
      const double tangent = std::atan2(pose.y - cy, pose.x - cx) + side * M_PI / 2;
      double v = std::min(vmax, std::max(0.03, std::sqrt(2.0 * a * remaining * r)));
      v = std::min(v, wmax * 2 * r);
      const double w = side * v / r + side * kCross * radial + kHeading * wrap(tangent - pose.yaw);
      *cmd = {v, std::clamp(w, -config_.max_w_radps, config_.max_w_radps)};
      return true;
    }
    case DriveSegment::Type::kWait:
      if (t_s - active_since_s_ >= p.seg.duration_s - 1e-9) return false;
      *cmd = {0.0, 0.0};
      return true;
    case DriveSegment::Type::kGoto: {
      const double dx = p.goal.x - pose.x, dy = p.goal.y - pose.y;
      const double d = std::hypot(dx, dy);
      const double c = std::cos(p.start.yaw), s = std::sin(p.start.yaw);
      const double along = dx * c + dy * s;  // remaining along the planned line
      if (d < tol || (along < tol && d < 0.2)) return false;
      const double bearing = std::atan2(dy, dx);
      const double he = wrap(bearing - pose.yaw);
      if (std::abs(he) > 30.0 * M_PI / 180.0) {
        const double w = std::min(wmax, std::max(0.05, std::sqrt(2.0 * alpha * std::abs(he))));
        *cmd = {0.0, sgn(he) * w};
        return true;
      }
      const double v = std::min(vmax, std::max(0.03, std::sqrt(2.0 * a * d))) * std::cos(he);
      const double w = d > 0.1 ? std::clamp(kHeading * he, -wmax * 2, wmax * 2) : 0.0;
      *cmd = {v, w};
      return true;
    }
  }
  return false;
}

std::pair<double, double> DriveFollower::command(double t_s, const Pose2& pose) {
  std::pair<double, double> cmd{0.0, 0.0};
  while (!finished()) {
    if (active_since_s_ < 0.0) active_since_s_ = t_s;
    if (control(plan_[index_], t_s, pose, &cmd)) return cmd;
    ++index_;
    active_since_s_ = -1.0;
  }
  return {0.0, 0.0};
}

}  // namespace groundfusion
