#include "groundfusion_core/fusion/odometry_fusion.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace groundfusion {

const char* toString(FusionMode mode) {
  switch (mode) {
    case FusionMode::kVisual:
      return "visual";
    case FusionMode::kOdometry:
      return "odometry";
    case FusionMode::kFixed:
      return "fixed";
    case FusionMode::kAdaptive:
      return "adaptive";
    case FusionMode::kTight:
      return "tight";
  }
  return "unknown";
}

FusionMode fusionModeFromString(const std::string& name) {
  for (FusionMode m : {FusionMode::kVisual, FusionMode::kOdometry, FusionMode::kFixed,
                       FusionMode::kAdaptive, FusionMode::kTight}) {
    if (name == toString(m)) return m;
  }
  throw std::invalid_argument("unknown fusion mode '" + name +
                              "' (expected visual, odometry, fixed, adaptive or tight)");
}

const char* toString(WeightFunction f) {
  return f == WeightFunction::kLinear ? "linear" : "exponential";
}

WeightFunction weightFunctionFromString(const std::string& name) {
  if (name == "linear") return WeightFunction::kLinear;
  if (name == "exponential") return WeightFunction::kExponential;
  throw std::invalid_argument("unknown weight function '" + name +
                              "' (expected linear or exponential)");
}

void FusionConfig::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("FusionConfig: " + what); };
  auto in01 = [&](double v, const char* name) {
    if (!(v >= 0.0 && v <= 1.0))
      fail(std::string(name) + " must be in [0, 1], got " + std::to_string(v));
  };
  if (!(balance_scale >= 0.0) || !std::isfinite(balance_scale)) fail("balance_scale must be >= 0");
  in01(fixed_weight, "fixed_weight");
  in01(weight_min, "weight_min");
  in01(weight_max, "weight_max");
  in01(weak_weight, "weak_weight");
  if (!(weak_eigenvalue_ratio > 0.0 && weak_eigenvalue_ratio < 1.0)) {
    fail("weak_eigenvalue_ratio must be in (0, 1), got " + std::to_string(weak_eigenvalue_ratio));
  }
  if (!(interval_period_s >= 0.0) || !std::isfinite(interval_period_s)) {
    fail("interval_period_s must be >= 0 (0: the interval is ignored), got " +
         std::to_string(interval_period_s));
  }
  if (!(interval_power >= 0.0 && interval_power <= 4.0)) {
    fail("interval_power must be in [0, 4], got " + std::to_string(interval_power));
  }
  if (weight_min > weight_max) {
    fail("weight_min (" + std::to_string(weight_min) + ") must not exceed weight_max (" +
         std::to_string(weight_max) + ")");
  }
  for (auto [v, name] :
       {std::pair<double, const char*>{odo_sigma_translation_m, "odo_sigma_translation_m"},
        {odo_sigma_yaw_rad, "odo_sigma_yaw_rad"},
        {planar_sigma_z_m, "planar_sigma_z_m"},
        {planar_sigma_roll_pitch_rad, "planar_sigma_roll_pitch_rad"},
        {visual_sigma_m, "visual_sigma_m"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) fail(std::string(name) + " must be > 0");
  }
  if (!(odo_sigma_translation_per_m >= 0.0)) fail("odo_sigma_translation_per_m must be >= 0");
  if (!(odo_sigma_yaw_per_rad >= 0.0)) fail("odo_sigma_yaw_per_rad must be >= 0");
  in01(planar_weight, "planar_weight");
  if (planar_min_frames < 1) fail("planar_min_frames must be >= 1");
  if (planar_fit_every_frames < 1) fail("planar_fit_every_frames must be >= 1");
  try {
    floor.validate();
  } catch (const std::invalid_argument& e) {
    fail(e.what());
  }
}

double frobeniusDistance(const SE3& a, const SE3& b) { return (a.matrix() - b.matrix()).norm(); }

bool isDegenerateSystem(const Matrix6d& H, double ratio) {
  return analyseSystem(H, ratio).weak_count > 0;
}

double intervalPeriods(const FusionConfig& c, double interval_s) {
  if (!(c.interval_period_s > 0.0) || !(interval_s > 0.0) || !std::isfinite(interval_s)) return 1.0;
  // Rounded: a camera's frames come a whole number of periods apart, and the
  // jitter of their stamps is no interval.
  return std::max(1.0, std::round(interval_s / c.interval_period_s));
}

double fusionWeight(const FusionConfig& c, double d, bool degenerate, double interval_periods) {
  switch (c.mode) {
    case FusionMode::kVisual:
    case FusionMode::kTight:
      return 0.0;
    case FusionMode::kOdometry:
      return 1.0;
    case FusionMode::kFixed:
      return c.fixed_weight;
    case FusionMode::kAdaptive: {
      // rho: the odometry's variance over the interval relative to one period.
      const double n = interval_periods > 1.0 && std::isfinite(interval_periods) ? interval_periods : 1.0;
      const double rho = std::pow(n, c.interval_power);
      const double x = c.balance_scale * d / std::sqrt(rho);
      double a = std::clamp(c.weight_function == WeightFunction::kLinear ? x : 1.0 - std::exp(-x),
                            c.weight_min, c.weight_max);
      if (rho > 1.0 && a < 1.0) a = a / (a + rho * (1.0 - a));
      // weak_weight is not capped by weight_max: where the images do not
      // constrain the motion, vision has no correction to make.
      return degenerate ? std::max(a, c.weak_weight) : a;
    }
  }
  return 0.0;
}

SE3 fusePoses(const SE3& T_vis, const SE3& T_odo, double a) {
  if (a <= 0.0) return T_vis;
  if (a >= 1.0) return T_odo;
  return interpolate(T_vis, T_odo, a);
}

SE3 fusePosesPerDirection(const SE3& T_vis, const SE3& T_odo, double a, double a_weak,
                          const Matrix6d& directions, int weak_count) {
  if (weak_count <= 0 || a_weak == a) return fusePoses(T_vis, T_odo, a);
  // The left twist from the visual to the odometry pose: T_odo = exp(delta) T_vis,
  // in the coordinates of the tracker's normal equations.
  const Vector6d delta = (T_odo * T_vis.inverse()).log();
  Vector6d step = a * delta;
  for (int i = 0; i < std::min(weak_count, 6); ++i) {
    const Vector6d v = directions.col(i);
    step += ((a_weak - a) * v.dot(delta)) * v;
  }
  return SE3::exp(step) * T_vis;
}

Matrix6d tightPriorInformation(const FusionConfig& c, const SE3& T_B_C, const SE3& T_odo_base) {
  const double dist = T_odo_base.translation().head<2>().norm();
  const double dyaw = std::abs(T_odo_base.log()(5));
  const double st = c.odo_sigma_translation_m + c.odo_sigma_translation_per_m * dist;
  const double syaw = c.odo_sigma_yaw_rad + c.odo_sigma_yaw_per_rad * dyaw;
  Vector6d info_base;  // (x, y, z, roll, pitch, yaw) of a left twist in the base frame
  info_base << 1.0 / (st * st), 1.0 / (st * st), 1.0 / (c.planar_sigma_z_m * c.planar_sigma_z_m),
      1.0 / (c.planar_sigma_roll_pitch_rad * c.planar_sigma_roll_pitch_rad),
      1.0 / (c.planar_sigma_roll_pitch_rad * c.planar_sigma_roll_pitch_rad), 1.0 / (syaw * syaw);
  // xi_C = Ad(T_C_B) xi_B  =>  Lambda_C = Ad(T_B_C)^T Lambda_B Ad(T_B_C).
  const Matrix6d Ad = T_B_C.adjoint();
  const Matrix6d info_cam = Ad.transpose() * info_base.asDiagonal() * Ad;
  return (c.visual_sigma_m * c.visual_sigma_m) * info_cam;
}

OdometryFusionHook::OdometryFusionHook(const FusionConfig& config) : config_(config) {
  config_.validate();
  record_.mode = config_.mode;
}

void OdometryFusionHook::setConfig(const FusionConfig& config) {
  config.validate();
  config_ = config;
  resetRecord();
}

void OdometryFusionHook::resetRecord() {
  record_ = FusionRecord();
  record_.mode = config_.mode;
}

void OdometryFusionHook::setOdometryMotion(const SE3& T_odo, const SE3& T_odo_base,
                                           const SE3& T_B_C, double interval_s) {
  T_odo_ = T_odo;
  has_odometry_ = true;
  interval_periods_ = intervalPeriods(config_, interval_s);
  prior_information_ = config_.mode == FusionMode::kTight
                           ? tightPriorInformation(config_, T_B_C, T_odo_base)
                           : Matrix6d::Zero();
  resetRecord();
  record_.interval_periods = interval_periods_;
}

void OdometryFusionHook::augmentSystem(const TrackingIteration& /*it*/, const SE3& T_R_C,
                                       Matrix6d* H, Vector6d* b) {
  if (has_odometry_ && config_.mode == FusionMode::kTight) {
    // r(xi) = log(exp(xi) T_R_C T_odo^-1) ~ r0 + xi for the small r0 of one frame.
    const Vector6d r0 = (T_R_C * T_odo_.inverse()).log();
    *H += prior_information_;
    *b -= prior_information_ * r0;
    record_.distance = frobeniusDistance(T_R_C, T_odo_);
    ++record_.iterations;
  }
  if (planarActive()) augmentPlanar(T_R_C, H, b);
}

bool OdometryFusionHook::planarActive() const {
  return has_planar_ && config_.planar_weight > 0.0 && config_.mode != FusionMode::kVisual;
}

double OdometryFusionHook::planarStrength() const {
  const double w = config_.planar_weight;
  return w >= 1.0 ? 1e6 : w / (1.0 - w);
}

void OdometryFusionHook::augmentPlanar(const SE3& T_R_C, Matrix6d* H, Vector6d* b) const {
  // Residuals of the world pose T_W_C = T_W_R T_R_C against the manifold:
  // height n . t and tilt R n - n (rank 2), linearised in the tracker's left
  // twist xi on T_R_C, which is Ad(T_W_R) xi on T_W_C:
  //   d(n . t) = n . v_W + (t x n) . w_W,   d(R n) = -[R n]x w_W.
  // The tilt rows count 1 m of lever arm per radian.
  const SE3 T_W_C = T_W_R_ * T_R_C;
  const Eigen::Vector3d& n = planar_normal_;
  const Eigen::Vector3d& t = T_W_C.translation();
  const Eigen::Vector3d Rn = T_W_C.rotation() * n;
  Eigen::Matrix<double, 4, 6> J_W = Eigen::Matrix<double, 4, 6>::Zero();
  J_W.block<1, 3>(0, 0) = n.transpose();
  J_W.block<1, 3>(0, 3) = t.cross(n).transpose();
  J_W.block<3, 3>(1, 3) = -hat(Rn);
  Eigen::Matrix<double, 4, 1> r;
  r(0) = n.dot(t);
  r.tail<3>() = Rn - n;
  const Eigen::Matrix<double, 4, 6> J = J_W * T_W_R_.adjoint();
  // Scale-free strength: relative to the mean diagonal of the system so far.
  const double lambda = planarStrength() * std::max(H->trace() / 6.0, 1e-12);
  *H += lambda * J.transpose() * J;
  *b -= lambda * J.transpose() * r;
}

void OdometryFusionHook::setPlanarConstraint(const SE3& T_W_R, const Eigen::Vector3d& normal_W) {
  const double n = normal_W.norm();
  if (!(n > 0.0) || !std::isfinite(n)) {
    throw std::invalid_argument("OdometryFusionHook: the planar normal must be finite and non-zero");
  }
  T_W_R_ = T_W_R;
  planar_normal_ = normal_W / n;
  has_planar_ = true;
}

SE3 OdometryFusionHook::applyPlanar(const SE3& T_R_C) {
  if (!planarActive()) return T_R_C;
  // The system's constraint put the step on the (linearised) manifold; the
  // hard constraint also removes what is left (second order, and the
  // odometry blend's own tilt), the soft one leaves the pose where it is.
  const SE3 T_W_C = T_W_R_ * T_R_C;
  const SE3 P = projectToPlanarMotion(T_W_C, planar_normal_);
  const SE3 off = T_W_C.inverse() * P;
  record_.planar = true;
  record_.planar_correction_m = off.translation().norm();
  record_.planar_correction_rad = off.angle();
  return config_.planar_weight >= 1.0 ? T_W_R_.inverse() * P : T_R_C;
}

SE3 OdometryFusionHook::afterUpdate(const TrackingIteration& it, const SE3& T_R_C_vis) {
  if (!has_odometry_ || config_.mode == FusionMode::kTight || config_.mode == FusionMode::kVisual) {
    return applyPlanar(T_R_C_vis);
  }
  const double d = frobeniusDistance(T_R_C_vis, T_odo_);
  record_.has_visual = true;
  record_.T_R_C_visual = T_R_C_vis;
  EigenAnalysis ea;
  if (config_.mode == FusionMode::kAdaptive && config_.weak_weight > 0.0) {
    ea = analyseSystem(it.H, config_.weak_eigenvalue_ratio);
  }
  const bool degenerate = ea.weak_count > 0;
  if (degenerate) ++record_.degenerate_iterations;
  // Per direction: the weak directions take at least weak_weight, the others
  // the adaptive a (all six weak: the whole motion, as without the option).
  const bool per_direction = degenerate && config_.weak_directions_only && ea.weak_count < 6;
  const double a = fusionWeight(config_, d, degenerate && !per_direction, interval_periods_);
  record_.distance = d;
  record_.weight = a;
  ++record_.iterations;
  if (per_direction) {
    const double a_weak = fusionWeight(config_, d, true, interval_periods_);
    record_.max_weight = std::max(record_.max_weight, a_weak);
    return applyPlanar(
        fusePosesPerDirection(T_R_C_vis, T_odo_, a, a_weak, ea.eigenvectors, ea.weak_count));
  }
  record_.max_weight = std::max(record_.max_weight, a);
  return applyPlanar(fusePoses(T_R_C_vis, T_odo_, a));
}

}  // namespace groundfusion
