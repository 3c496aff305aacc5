#include "groundfusion_core/motion/movement_patterns.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace groundfusion {

namespace {

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(what); }

void positive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v)) bad(std::string(name) + " must be > 0, got " + std::to_string(v));
}
void nonNegative(double v, const char* name) {
  if (!(v >= 0.0) || !std::isfinite(v)) bad(std::string(name) + " must be >= 0, got " + std::to_string(v));
}

DriveSegment forward(double d) {
  DriveSegment s;
  s.type = DriveSegment::Type::kForward;
  s.distance_m = d;
  return s;
}
DriveSegment turn(double a) {
  DriveSegment s;
  s.type = DriveSegment::Type::kTurn;
  s.angle_rad = a;
  return s;
}
DriveSegment wait(double t) {
  DriveSegment s;
  s.type = DriveSegment::Type::kWait;
  s.duration_s = t;
  return s;
}

double rampTowards(double current, double target, double max_step) {
  return current + std::clamp(target - current, -max_step, max_step);
}

}  // namespace

void Pattern1Config::validate() const {
  if (spots < 1) bad("pattern1 spots must be >= 1, got " + std::to_string(spots));
  if (spots > 1) positive(spacing_m, "pattern1 spacing_m");
  if (!std::isfinite(circle_rad) || std::abs(circle_rad) < 1e-3) bad("pattern1 circle_rad must be non-zero");
  nonNegative(settle_s, "pattern1 settle_s");
}

void Pattern2Config::validate() const {
  if (loops < 1) bad("pattern2 loops must be >= 1, got " + std::to_string(loops));
  positive(length_m, "pattern2 length_m");
  positive(width_m, "pattern2 width_m");
  nonNegative(growth_m, "pattern2 growth_m");
  nonNegative(settle_s, "pattern2 settle_s");
}

std::vector<DriveSegment> pattern1Segments(const Pattern1Config& c) {
  c.validate();
  std::vector<DriveSegment> s;
  for (int i = 0; i < c.spots; ++i) {
    s.push_back(turn(c.circle_rad));
    if (c.settle_s > 0.0) s.push_back(wait(c.settle_s));
    if (i + 1 < c.spots) s.push_back(forward(c.spacing_m));
  }
  return s;
}

std::vector<DriveSegment> pattern2Segments(const Pattern2Config& c) {
  c.validate();
  const double quarter = (c.clockwise ? -0.5 : 0.5) * M_PI;
  std::vector<DriveSegment> s;
  for (int k = 0; k < c.loops; ++k) {
    const double L = c.length_m + k * c.growth_m, W = c.width_m + k * c.growth_m;
    for (double side : {L, W, L, W}) {
      s.push_back(forward(side));
      s.push_back(turn(quarter));
    }
    if (c.settle_s > 0.0) s.push_back(wait(c.settle_s));
  }
  return s;
}

void ObstacleConfig::validate() const {
  positive(stop_distance_m, "obstacle stop_distance_m");
  positive(half_width_m, "obstacle half_width_m");
  nonNegative(min_height_m, "obstacle min_height_m");
  if (!(max_height_m > min_height_m)) bad("obstacle max_height_m must be > min_height_m");
  if (min_points < 1) bad("obstacle min_points must be >= 1");
  if (stride_px < 1) bad("obstacle stride_px must be >= 1");
}

ObstacleCheck checkObstacles(const cv::Mat& depth_m, const PinholeCamera& camera, const SE3& T_B_C,
                             const ObstacleConfig& config) {
  config.validate();
  ObstacleCheck r;
  if (depth_m.type() != CV_32FC1 || depth_m.cols != camera.width || depth_m.rows != camera.height) {
    r.message = "depth must be a " + std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                " CV_32FC1 image (metres), got " + std::to_string(depth_m.cols) + "x" +
                std::to_string(depth_m.rows) + " of type " + std::to_string(depth_m.type());
    return r;
  }
  const Eigen::Matrix3d R = T_B_C.rotation();
  const Eigen::Vector3d t = T_B_C.translation();
  double nearest = 1e9;
  for (int v = 0; v < depth_m.rows; v += config.stride_px) {
    const float* row = depth_m.ptr<float>(v);
    for (int u = 0; u < depth_m.cols; u += config.stride_px) {
      const float z = row[u];
      if (!(z > 0.0f) || !std::isfinite(z)) continue;
      const Eigen::Vector3d pc((u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z);
      const Eigen::Vector3d pb = R * pc + t;
      if (pb.x() <= 0.0 || pb.x() > config.stop_distance_m) continue;
      if (std::abs(pb.y()) > config.half_width_m) continue;
      if (pb.z() < config.min_height_m || pb.z() > config.max_height_m) continue;
      ++r.points;
      nearest = std::min(nearest, pb.x());
    }
  }
  r.ok = true;
  r.nearest_m = r.points > 0 ? nearest : 0.0;
  r.blocked = r.points >= config.min_points;
  return r;
}

void PatternExecutorConfig::validate() const {
  positive(max_v_mps, "max_v_mps");
  positive(max_w_radps, "max_w_radps");
  positive(max_accel_mps2, "max_accel_mps2");
  positive(max_alpha_radps2, "max_alpha_radps2");
  positive(max_decel_mps2, "max_decel_mps2");
  positive(max_decel_alpha_radps2, "max_decel_alpha_radps2");
  nonNegative(obstacle_clear_s, "obstacle_clear_s");
  positive(follower.linear_speed_mps, "linear_speed_mps");
  positive(follower.angular_speed_radps, "angular_speed_radps");
  if (follower.linear_speed_mps > max_v_mps) bad("linear_speed_mps must be <= max_v_mps");
  if (follower.angular_speed_radps > max_w_radps) bad("angular_speed_radps must be <= max_w_radps");
  positive(follower.position_tolerance_m, "position_tolerance_m");
  positive(follower.angle_tolerance_rad, "angle_tolerance_rad");
}

const char* toString(PatternState s) {
  switch (s) {
    case PatternState::kIdle: return "idle";
    case PatternState::kRunning: return "running";
    case PatternState::kPaused: return "paused";
    case PatternState::kStopped: return "stopped";
    case PatternState::kDone: return "done";
  }
  return "?";
}

PatternExecutor::PatternExecutor(const std::vector<DriveSegment>& segments,
                                 const PatternExecutorConfig& config)
    : segments_(segments), config_(config) {
  config_.validate();
  if (segments_.empty()) bad("a pattern needs at least one segment");
  // The follower's braking ramps use half its acceleration limits: keep them
  // within the executor's.
  config_.follower.max_accel_mps2 = std::min(config_.follower.max_accel_mps2, config_.max_accel_mps2);
  config_.follower.max_alpha_radps2 = std::min(config_.follower.max_alpha_radps2, config_.max_alpha_radps2);
  config_.follower.max_w_radps = std::min(config_.follower.max_w_radps, config_.max_w_radps);
}

void PatternExecutor::start(double t_s, const DrivePose2& odometry) {
  follower_ = std::make_unique<DriveFollower>(segments_, config_.follower, odometry);
  state_ = PatternState::kRunning;
  reason_.clear();
  time_offset_ = 0.0;
  held_since_ = -1.0;
  clear_since_ = -1.0;
  last_t_ = t_s;
}

void PatternExecutor::stop(const std::string& reason) {
  if (state_ == PatternState::kIdle || state_ == PatternState::kDone) return;
  if (state_ != PatternState::kStopped && state_ != PatternState::kPaused) held_since_ = last_t_;
  state_ = PatternState::kStopped;
  reason_ = reason;
  v_ = w_ = 0.0;
}

void PatternExecutor::resume() {
  if (state_ != PatternState::kStopped) return;
  state_ = PatternState::kRunning;
  if (held_since_ >= 0.0) time_offset_ += std::max(0.0, last_t_ - held_since_);
  held_since_ = -1.0;
}

std::pair<double, double> PatternExecutor::update(double t_s, const DrivePose2& odometry,
                                                  bool obstacle_ahead, const std::string& hold) {
  const double dt = last_t_ < 0.0 ? 0.0 : std::max(0.0, t_s - last_t_);
  last_t_ = t_s;
  double tv = 0.0, tw = 0.0;
  if (state_ == PatternState::kPaused) {
    if (!hold.empty()) reason_ = hold;
    if (obstacle_ahead || !hold.empty()) {
      clear_since_ = -1.0;
    } else {
      if (clear_since_ < 0.0) clear_since_ = t_s;
      if (t_s - clear_since_ >= config_.obstacle_clear_s) {
        state_ = PatternState::kRunning;
        time_offset_ += std::max(0.0, t_s - held_since_);
        held_since_ = -1.0;
      }
    }
  }
  if (state_ == PatternState::kRunning && !hold.empty()) {
    state_ = PatternState::kPaused;
    reason_ = hold;
    held_since_ = t_s;
    clear_since_ = -1.0;
  }
  if (state_ == PatternState::kRunning) {
    const auto cmd = follower_->command(t_s - time_offset_, odometry);
    if (follower_->finished()) {
      state_ = PatternState::kDone;
    } else if (obstacle_ahead && cmd.first > 0.0) {
      state_ = PatternState::kPaused;
      reason_ = "obstacle ahead";
      held_since_ = t_s;
      clear_since_ = -1.0;
    } else {
      tv = cmd.first;
      tw = cmd.second;
    }
  }
  tv = std::clamp(tv, -config_.max_v_mps, config_.max_v_mps);
  tw = std::clamp(tw, -config_.max_w_radps, config_.max_w_radps);
  // Towards zero (same sign, smaller): the deceleration limits.
  const bool slow_v = tv * v_ >= 0.0 && std::abs(tv) < std::abs(v_);
  const bool slow_w = tw * w_ >= 0.0 && std::abs(tw) < std::abs(w_);
  v_ = rampTowards(v_, tv, (slow_v ? config_.max_decel_mps2 : config_.max_accel_mps2) * dt);
  w_ = rampTowards(w_, tw, (slow_w ? config_.max_decel_alpha_radps2 : config_.max_alpha_radps2) * dt);
  return {v_, w_};
}

int PatternExecutor::segmentIndex() const { return follower_ ? follower_->segmentIndex() : 0; }
int PatternExecutor::segmentCount() const {
  return follower_ ? follower_->segmentCount() : static_cast<int>(segments_.size()) * config_.follower.repeat;
}

std::string PatternExecutor::progress() const {
  const int i = segmentIndex(), n = segmentCount();
  char what[64] = "";
  if (i < n) {
    const DriveSegment& s = segments_[static_cast<size_t>(i) % segments_.size()];
    switch (s.type) {
      case DriveSegment::Type::kForward: std::snprintf(what, sizeof(what), " (forward %.2f m)", s.distance_m); break;
      case DriveSegment::Type::kTurn: std::snprintf(what, sizeof(what), " (turn %.0f deg)", s.angle_rad * 180.0 / M_PI); break;
      case DriveSegment::Type::kArc: std::snprintf(what, sizeof(what), " (arc %.0f deg)", s.angle_rad * 180.0 / M_PI); break;
      case DriveSegment::Type::kWait: std::snprintf(what, sizeof(what), " (wait %.1f s)", s.duration_s); break;
      case DriveSegment::Type::kGoto: std::snprintf(what, sizeof(what), " (goto)"); break;
    }
  }
  std::string out = "segment " + std::to_string(std::min(i + 1, n)) + " of " + std::to_string(n) + what +
                    ", " + toString(state_);
  if ((state_ == PatternState::kStopped || state_ == PatternState::kPaused) && !reason_.empty()) {
    out += ": " + reason_;
  }
  return out;
}

}  // namespace groundfusion
