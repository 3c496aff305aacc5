// TurtleBot2 (Kobuki) base: differential drive with speed and acceleration
// limits, collisions with the static obstacles (stop at contact, bumper), and
// Kobuki-style odometry (x/y from the wheel encoders, yaw from the gyro).
//
// Physics runs in fixed ticks of 1 / physics_rate_hz. Per tick:
//  - the held command is clamped to max_v/max_w and the velocity moves towards
//    it by at most max_accel * dt / max_alpha * dt;
//  - the base moves along the exact arc; if that would bring its circle
//    (radius_m) into an obstacle (any solid whose height range overlaps
//    [0, height_m]) closer than before, the translation is cancelled, v = 0,
//    and the bumper is pressed (rotation in place is always allowed);
//  - the wheels turn by dl, dr (the motion that happened); the encoders report
//    dl (1 + left_scale_error) + slip_sigma * sqrt(|dl|) * N(0,1) (same right);
//  - the gyro reports w (1 + gyro_scale_error) + bias + noise_density /
//    sqrt(dt) * N(0,1), the bias walking by bias_walk * sqrt(dt) * N(0,1);
//  - odometry integrates the mean wheel distance along the gyro (or encoder)
//    heading; a reading is latched every 1 / odometry.rate_hz.
// Pedestrians press the bumper on contact (radius 0.25 m) but do not block.
// Base faults (scenario.h BaseFault) change the motion and the sensors within
// their windows: stuck (no motion, the wheels turn at the commanded speed),
// slip (the wheels report factor x the motion), lift (the base carried along a
// smooth path, wheels stopped, commands ignored), a gyro bias step, a bump.
// Random numbers: counter-based hash of (seed, tick, k), so runs are reproducible.
//
// Threading: not thread-safe; single owner.
#pragma once

#include <cstdint>
#include <vector>

#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/scene_mesh.h"
#include "groundfusion_sim/world.h"

namespace groundfusion {
namespace sim {

/// Odometry as the Kobuki reports it, in the odom frame (the start pose).
struct OdometryReading {
  double t_s = 0.0;      // time of the latest 50 Hz sample
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;  // unwrapped integral of the gyro (or encoders)
  double v_mps = 0.0;    // measured forward speed over the last period (encoders)
  double w_radps = 0.0;  // measured yaw rate over the last period
};

class Robot {
 public:
  struct Config {
    RobotConfig robot;
    OdometryConfig odometry;
    std::vector<BaseFault> faults;
    std::uint64_t seed = 1;
  };

  /// `solids`: the static scene's solids (non-obstacles are ignored);
  /// `pedestrians` may be null. Throws std::invalid_argument if the start pose
  /// overlaps an obstacle.
  Robot(const Config& config, const std::vector<Solid>& solids,
        const std::vector<Pedestrian>* pedestrians);

  void setCommand(double v_mps, double w_radps);
  void tick();
  long ticks() const { return ticks_; }
  double timeS() const { return ticks_ * dt_; }
  double dt() const { return dt_; }

  /// True planar pose in the world; yaw is unwrapped (continuous).
  double x() const { return x_; }
  double y() const { return y_; }
  double yaw() const { return yaw_; }
  SE3 pose() const { return SE3::fromXYYaw(x_, y_, yaw_); }
  double v() const { return v_; }
  double w() const { return w_; }
  bool bumper() const { return bumper_; }
  double gyroBias() const { return bias_; }
  /// The base faults active at timeS() (kGyroBiasStep once started).
  std::vector<BaseFault::Type> activeFaults() const;
  /// True while a lift fault that covers the camera is active.
  bool cameraCovered() const;

  /// The latest latched odometry reading (odom frame = start pose).
  const OdometryReading& odometry() const { return reading_; }
  /// Number of odometry readings latched so far (the first at t = 0).
  long odometrySamples() const { return odom_samples_; }

  /// Distance from (x, y) to the nearest obstacle footprint (negative inside).
  double clearance(double x, double y) const;

 private:
  struct Footprint {
    bool circle = false;
    Eigen::Vector2d center{0, 0};
    double radius = 0.0;
    std::vector<Eigen::Vector2d> polygon;  // convex, CCW
    Eigen::Vector2d lo, hi;                // bounding box
  };
  double gaussian(int k) const;
  void latchOdometry();
  /// The active fault of `type` at t (nullptr if none).
  const BaseFault* fault(BaseFault::Type type, double t) const;
  /// Moves the base along a lift's carry for this tick; returns the true turn.
  double carry(const BaseFault& lift);
  /// Encoders and gyro for one tick: the wheels turned by (ds, dyaw_wheels),
  /// the base by dyaw_true; integrates the odometry and latches it when due.
  void sense(double ds, double dyaw_wheels, double dyaw_true);

  Config config_;
  double dt_;
  std::vector<Footprint> obstacles_;
  const std::vector<Pedestrian>* pedestrians_;
  long ticks_ = 0;
  double cmd_v_ = 0.0, cmd_w_ = 0.0;
  double x_, y_, yaw_;
  double v_ = 0.0, w_ = 0.0;
  bool bumper_ = false;
  // Odometry state.
  double ox_ = 0.0, oy_ = 0.0, oyaw_ = 0.0, bias_ = 0.0;
  double dist_since_latch_ = 0.0, yaw_since_latch_ = 0.0;
  long odom_samples_ = 0;
  OdometryReading reading_;
  // The lift in progress: the base pose where it started.
  const BaseFault* lift_ = nullptr;
  double lift_x_ = 0.0, lift_y_ = 0.0, lift_yaw_ = 0.0;
};

}  // namespace sim
}  // namespace groundfusion
