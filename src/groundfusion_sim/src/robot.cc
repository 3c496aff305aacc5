#include "groundfusion_sim/robot.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "groundfusion_sim/noise_hash.h"

namespace groundfusion {
namespace sim {
namespace {

constexpr double kPedestrianRadius = 0.25;

double distanceToPolygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  // Convex CCW polygon: inside if left of every edge; distance to the boundary.
  bool inside = true;
  double best = 1e18;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[(i + 1) % poly.size()];
    const Eigen::Vector2d e = b - a;
    const double cross = e.x() * (p.y() - a.y()) - e.y() * (p.x() - a.x());
    if (cross < 0) inside = false;
    const double t = std::clamp((p - a).dot(e) / std::max(e.squaredNorm(), 1e-18), 0.0, 1.0);
    best = std::min(best, (a + t * e - p).norm());
  }
  return inside ? -best : best;
}

}  // namespace

Robot::Robot(const Config& config, const std::vector<Solid>& solids,
             const std::vector<Pedestrian>* pedestrians)
    : config_(config),
      dt_(1.0 / config.robot.physics_rate_hz),
      pedestrians_(pedestrians),
      x_(config.robot.start_x_m),
      y_(config.robot.start_y_m),
      yaw_(config.robot.start_yaw_rad) {
  for (const Solid& s : solids) {
    if (!s.obstacle) continue;
    if (s.zMax() <= 0.01 || s.zMin() >= config.robot.height_m) continue;
    Footprint f;
    if (s.cylinder) {
      f.circle = true;
      f.center = s.center.head<2>();
      f.radius = s.radius;
      f.lo = f.center - Eigen::Vector2d::Constant(s.radius);
      f.hi = f.center + Eigen::Vector2d::Constant(s.radius);
    } else {
      f.polygon = s.footprint();
      if (f.polygon.size() < 3) continue;
      f.lo = f.hi = f.polygon[0];
      for (const auto& p : f.polygon) {
        f.lo = f.lo.cwiseMin(p);
        f.hi = f.hi.cwiseMax(p);
      }
    }
    obstacles_.push_back(f);
  }
  bias_ = config.odometry.gyro_bias_radps;
  const double c = clearance(x_, y_);
  if (c < config.robot.radius_m) {
    std::ostringstream e;
    e << "robot start pose (" << x_ << ", " << y_ << ") is " << c
      << " m from the nearest obstacle, less than the robot radius " << config.robot.radius_m;
    throw std::invalid_argument(e.str());
  }
  latchOdometry();
}

double Robot::clearance(double x, double y) const {
  const Eigen::Vector2d p(x, y);
  double best = 1e18;
  const double r = config_.robot.radius_m + 0.5;
  for (const Footprint& f : obstacles_) {
    if (p.x() < f.lo.x() - r || p.x() > f.hi.x() + r || p.y() < f.lo.y() - r || p.y() > f.hi.y() + r) {
      best = std::min(best, r);  // farther than r: only an upper bound matters
      continue;
    }
    const double d = f.circle ? (p - f.center).norm() - f.radius : distanceToPolygon(f.polygon, p);
    best = std::min(best, d);
  }
  return best;
}

void Robot::setCommand(double v, double w) {
  if (!std::isfinite(v) || !std::isfinite(w)) {
    throw std::invalid_argument("Robot::setCommand: non-finite velocity command");
  }
  cmd_v_ = std::clamp(v, -config_.robot.max_v_mps, config_.robot.max_v_mps);
  cmd_w_ = std::clamp(w, -config_.robot.max_w_radps, config_.robot.max_w_radps);
}

double Robot::gaussian(int k) const {
  return gaussianFromHash(hashKey(config_.seed, kStreamOdometry, static_cast<std::uint64_t>(ticks_), k));
}

const BaseFault* Robot::fault(BaseFault::Type type, double t) const {
  for (const BaseFault& f : config_.faults) {
    if (f.type == type && f.activeAt(t)) return &f;
  }
  return nullptr;
}

std::vector<BaseFault::Type> Robot::activeFaults() const {
  std::vector<BaseFault::Type> out;
  for (const BaseFault& f : config_.faults) {
    if (f.activeAt(timeS()) && std::find(out.begin(), out.end(), f.type) == out.end()) out.push_back(f.type);
  }
  return out;
}

bool Robot::cameraCovered() const {
  const BaseFault* lift = fault(BaseFault::Type::kLift, timeS());
  return lift && lift->cover_camera;
}

double Robot::carry(const BaseFault& lift) {
  if (lift_ != &lift) {
    lift_ = &lift;
    lift_x_ = x_;
    lift_y_ = y_;
    lift_yaw_ = yaw_;
  }
  // Smooth progress s(u) = u^2 (3 - 2u) along the carry, in the start-of-lift frame.
  const double u = std::clamp((timeS() + dt_ - lift.start_s) / lift.duration_s, 0.0, 1.0);
  const double s = u * u * (3.0 - 2.0 * u);
  const double c = std::cos(lift_yaw_), sn = std::sin(lift_yaw_);
  x_ = lift_x_ + s * (c * lift.dx_m - sn * lift.dy_m);
  y_ = lift_y_ + s * (sn * lift.dx_m + c * lift.dy_m);
  const double new_yaw = lift_yaw_ + s * lift.dyaw_rad;
  const double dyaw = new_yaw - yaw_;
  yaw_ = new_yaw;
  return dyaw;
}

void Robot::tick() {
  const RobotConfig& rc = config_.robot;
  const double t = timeS();
  for (const BaseFault& f : config_.faults) {
    // Applied once, at the first tick at or after start_s.
    if (f.type == BaseFault::Type::kGyroBiasStep && t >= f.start_s && t - dt_ < f.start_s) bias_ += f.bias_radps;
  }
  if (const BaseFault* lift = fault(BaseFault::Type::kLift, t)) {
    // Carried: the wheels are stopped and the commands ignored.
    v_ = w_ = 0.0;
    const double dyaw = carry(*lift);
    bumper_ = false;
    sense(0.0, 0.0, dyaw);
    return;
  }
  lift_ = nullptr;
  const double dv = rc.max_accel_mps2 * dt_, dw = rc.max_alpha_radps2 * dt_;
  v_ += std::clamp(cmd_v_ - v_, -dv, dv);
  w_ += std::clamp(cmd_w_ - w_, -dw, dw);
  if (fault(BaseFault::Type::kStuck, t)) {
    // Held in place: the wheels turn at the commanded speed, the base does not.
    bumper_ = false;
    sense(v_ * dt_, w_ * dt_, 0.0);
    return;
  }

  // Exact arc.
  const double dyaw = w_ * dt_;
  double nx, ny;
  if (std::abs(dyaw) > 1e-12) {
    const double r = v_ / w_;
    nx = x_ + r * (std::sin(yaw_ + dyaw) - std::sin(yaw_));
    ny = y_ - r * (std::cos(yaw_ + dyaw) - std::cos(yaw_));
  } else {
    nx = x_ + v_ * dt_ * std::cos(yaw_);
    ny = y_ + v_ * dt_ * std::sin(yaw_);
  }
  bool blocked = false;
  if (v_ != 0.0) {
    const double c_new = clearance(nx, ny);
    if (c_new < rc.radius_m && c_new < clearance(x_, y_)) blocked = true;
  }
  double ds = v_ * dt_;
  if (blocked) {
    ds = 0.0;
    v_ = 0.0;
  } else {
    x_ = nx;
    y_ = ny;
  }
  yaw_ += dyaw;
  bool touching = blocked;
  if (pedestrians_) {
    for (const Pedestrian& p : *pedestrians_) {
      Eigen::Vector2d pos;
      double h;
      pedestrianState(p, timeS() + dt_, &pos, &h, nullptr);
      if ((pos - Eigen::Vector2d(x_, y_)).norm() < rc.radius_m + kPedestrianRadius) touching = true;
    }
  }
  bumper_ = touching;
  const BaseFault* slip = fault(BaseFault::Type::kSlip, t);
  const double wheel = slip ? slip->factor : 1.0;
  sense(wheel * ds, wheel * dyaw, dyaw);
}

// Sensors: wheel encoders (which turned by ds, dyaw_wheels: the base's motion,
// unless a fault lets them spin) and gyro (the true turn dyaw_true).
void Robot::sense(double ds, double dyaw_wheels, double dyaw_true) {
  const OdometryConfig& oc = config_.odometry;
  const double half = 0.5 * oc.wheel_separation_m;
  const double dl = ds - dyaw_wheels * half, dr = ds + dyaw_wheels * half;
  double ml = dl * (1.0 + oc.left_scale_error), mr = dr * (1.0 + oc.right_scale_error);
  if (oc.slip_sigma_sqrt_m > 0.0) {
    ml += oc.slip_sigma_sqrt_m * std::sqrt(std::abs(dl)) * gaussian(0);
    mr += oc.slip_sigma_sqrt_m * std::sqrt(std::abs(dr)) * gaussian(1);
  }
  double gyro = dyaw_true / dt_ * (1.0 + oc.gyro_scale_error) + bias_;
  if (const BaseFault* bump = fault(BaseFault::Type::kBump, timeS())) gyro += bump->rate_radps;
  if (oc.gyro_noise_radps_sqrt_hz > 0.0) gyro += oc.gyro_noise_radps_sqrt_hz / std::sqrt(dt_) * gaussian(2);
  if (oc.gyro_bias_walk_radps_sqrt_s > 0.0) bias_ += oc.gyro_bias_walk_radps_sqrt_s * std::sqrt(dt_) * gaussian(3);
  const double mds = 0.5 * (ml + mr);
  const double mdyaw = oc.heading_source == "gyro" ? gyro * dt_ : (mr - ml) / oc.wheel_separation_m;
  const double mid = oyaw_ + 0.5 * mdyaw;
  ox_ += mds * std::cos(mid);
  oy_ += mds * std::sin(mid);
  oyaw_ += mdyaw;
  dist_since_latch_ += mds;
  yaw_since_latch_ += mdyaw;
  ++ticks_;

  // Latch at the odometry rate: sample j at t = j / rate.
  const double rate = oc.rate_hz;
  const long due = static_cast<long>(std::floor(ticks_ * dt_ * rate + 1e-9)) + 1;
  if (due > odom_samples_) latchOdometry();
}

void Robot::latchOdometry() {
  const double period = 1.0 / config_.odometry.rate_hz;
  reading_.t_s = timeS();
  reading_.x_m = ox_;
  reading_.y_m = oy_;
  reading_.yaw_rad = oyaw_;
  reading_.v_mps = odom_samples_ > 0 ? dist_since_latch_ / period : 0.0;
  reading_.w_radps = odom_samples_ > 0 ? yaw_since_latch_ / period : 0.0;
  dist_since_latch_ = 0.0;
  yaw_since_latch_ = 0.0;
  ++odom_samples_;
}

}  // namespace sim
}  // namespace groundfusion
