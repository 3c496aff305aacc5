#include "groundfusion_core/fusion/source_monitor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "groundfusion_core/config/config_reader.h"

namespace groundfusion {

namespace {

constexpr unsigned kAllFaults[] = {kFaultWheelSlip, kFaultStuck, kFaultLifted, kFaultVisualDegenerate,
                                   kFaultVisualLost};

int bitIndex(unsigned bit) {
  for (int i = 0; i < 5; ++i) {
    if (kAllFaults[i] == bit) return i;
  }
  return 0;
}

std::string seconds(double t) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f s", t);
  return buf;
}

// Translation (m) and yaw (rad) of the motion that takes b to a: a^-1 b.
void difference(const SE3& a, const SE3& b, double* dt_m, double* dyaw_rad) {
  const SE3 d = a.inverse() * b;
  *dt_m = d.translation().head<2>().norm();
  const Eigen::Matrix3d& R = d.rotation();
  *dyaw_rad = std::abs(std::atan2(R(1, 0), R(0, 0)));
}

}  // namespace

const char* faultName(unsigned bit) {
  switch (bit) {
    case kFaultWheelSlip:
      return "wheel_slip";
    case kFaultStuck:
      return "stuck";
    case kFaultLifted:
      return "lifted";
    case kFaultVisualDegenerate:
      return "visual_degenerate";
    case kFaultVisualLost:
      return "visual_lost";
  }
  return "unknown";
}

std::string faultsToString(unsigned mask) {
  std::string s;
  for (unsigned bit : kAllFaults) {
    if (mask & bit) s += (s.empty() ? "" : "+") + std::string(faultName(bit));
  }
  return s;
}

void SourceMonitorConfig::validate() const {
  auto fail = [](const std::string& w) { throw std::invalid_argument("SourceMonitorConfig: " + w); };
  auto positive = [&](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) fail(std::string(name) + " must be > 0");
  };
  auto nonNegative = [&](double v, const char* name) {
    if (!(v >= 0.0) || !std::isfinite(v)) fail(std::string(name) + " must be >= 0");
  };
  if (pixel_stride < 1) fail("pixel_stride must be >= 1");
  nonNegative(depth_noise_a_m, "depth_noise_a_m");
  nonNegative(depth_noise_b_per_m, "depth_noise_b_per_m");
  if (!(depth_noise_a_m + depth_noise_b_per_m > 0.0)) fail("depth_noise_a_m + depth_noise_b_per_m must be > 0");
  positive(truncation, "truncation");
  if (min_pixels < 1) fail("min_pixels must be >= 1");
  nonNegative(min_disagreement_m, "min_disagreement_m");
  if (!(observable_eigenvalue_ratio >= 0.0 && observable_eigenvalue_ratio < 1.0)) {
    fail("observable_eigenvalue_ratio must be in [0, 1)");
  }
  positive(evidence_z, "evidence_z");
  nonNegative(evidence_slack, "evidence_slack");
  nonNegative(min_effect, "min_effect");
  if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0)) fail("min_inlier_ratio must be in [0, 1]");
  if (exit_frames < 1) fail("exit_frames must be >= 1");
  nonNegative(stuck_speed_mps, "stuck_speed_mps");
  if (!(blind_valid_fraction >= 0.0 && blind_valid_fraction <= 1.0)) fail("blind_valid_fraction must be in [0, 1]");
  positive(lift_blind_s, "lift_blind_s");
  nonNegative(frozen_m, "frozen_m");
  if (degenerate_frames < 1) fail("degenerate_frames must be >= 1");
  if (!(reacquire_inlier_ratio >= 0.0 && reacquire_inlier_ratio <= 1.0)) {
    fail("reacquire_inlier_ratio must be in [0, 1]");
  }
}

void readSourceMonitorConfig(ConfigReader& r, SourceMonitorConfig* c) {
  r.get("enabled", &c->enabled);
  r.get("pixel_stride", &c->pixel_stride);
  r.get("depth_noise_a_m", &c->depth_noise_a_m);
  r.get("depth_noise_b_per_m", &c->depth_noise_b_per_m);
  r.get("truncation", &c->truncation);
  r.get("min_pixels", &c->min_pixels);
  r.get("min_disagreement_m", &c->min_disagreement_m);
  r.get("observable_eigenvalue_ratio", &c->observable_eigenvalue_ratio);
  r.get("evidence_z", &c->evidence_z);
  r.get("evidence_slack", &c->evidence_slack);
  r.get("min_effect", &c->min_effect);
  r.get("min_inlier_ratio", &c->min_inlier_ratio);
  r.get("exit_frames", &c->exit_frames);
  r.get("stuck_speed_mps", &c->stuck_speed_mps);
  r.get("blind_valid_fraction", &c->blind_valid_fraction);
  r.get("lift_blind_s", &c->lift_blind_s);
  r.get("frozen_m", &c->frozen_m);
  r.get("degenerate_frames", &c->degenerate_frames);
  r.get("reacquire_inlier_ratio", &c->reacquire_inlier_ratio);
  r.check([&] { c->validate(); });
}

MotionEvidence compareMotions(const cv::Mat& depth_prev, const cv::Mat& depth_cur, const PinholeCamera& camera,
                              const SE3& T_prev_cur_a, const SE3& T_prev_cur_b, const SourceMonitorConfig& config) {
  MotionEvidence ev;
  if (depth_prev.type() != CV_32FC1 || depth_cur.type() != CV_32FC1 || depth_prev.size() != depth_cur.size() ||
      depth_prev.cols != camera.width || depth_prev.rows != camera.height) {
    return ev;
  }
  const SE3 T_cur_prev[2] = {T_prev_cur_a.inverse(), T_prev_cur_b.inverse()};
  const double cap = config.truncation * config.truncation;
  auto residual2 = [&](const Eigen::Vector3d& p_prev, int k, double* r2) {
    const Eigen::Vector3d q = T_cur_prev[k] * p_prev;
    if (!(q.z() > 0.05)) return false;
    const Eigen::Vector2d uv = camera.project(q);
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) return false;
    const float z = depth_cur.at<float>(v, u);
    if (!(z > 0.0f) || !std::isfinite(z)) return false;
    const double sigma = config.depth_noise_a_m + config.depth_noise_b_per_m * q.z() * q.z();
    const double r = (z - q.z()) / (std::sqrt(2.0) * sigma);
    *r2 = std::min(r * r, cap);
    return true;
  };
  double sum_a = 0.0, sum_b = 0.0, sum_d = 0.0, sum_d2 = 0.0;
  int n = 0;
  const int s = config.pixel_stride;
  for (int v = s / 2; v < depth_prev.rows; v += s) {
    const float* row = depth_prev.ptr<float>(v);
    for (int u = s / 2; u < depth_prev.cols; u += s) {
      const float z = row[u];
      if (!(z > 0.0f) || !std::isfinite(z)) continue;
      const Eigen::Vector3d p = camera.backProject(u, v, z);
      double ra, rb;
      if (!residual2(p, 0, &ra) || !residual2(p, 1, &rb)) continue;
      sum_a += ra;
      sum_b += rb;
      sum_d += rb - ra;
      sum_d2 += (rb - ra) * (rb - ra);
      ++n;
    }
  }
  if (n < config.min_pixels) return ev;
  ev.pixels = n;
  ev.mean_a = sum_a / n;
  ev.mean_b = sum_b / n;
  const double mean_d = sum_d / n;
  const double var_d = std::max(sum_d2 / n - mean_d * mean_d, 1e-12);
  ev.z = mean_d / std::sqrt(var_d / n);
  return ev;
}

SE3 observableOdometryPose(const SE3& T_vis, const SE3& T_odo, const Vector6d& eigenvalues,
                           const Matrix6d& eigenvectors, double ratio, int* removed) {
  if (removed) *removed = 0;
  if (!(ratio > 0.0)) return T_odo;
  const double largest = eigenvalues.maxCoeff();
  if (!(largest > 0.0) || !std::isfinite(largest) || !eigenvectors.allFinite()) {
    if (removed) *removed = 6;
    return T_vis;
  }
  const Vector6d delta = (T_odo * T_vis.inverse()).log();
  Vector6d unobserved = Vector6d::Zero();
  int n = 0;
  for (int i = 0; i < 6; ++i) {
    if (eigenvalues(i) < ratio * largest) {
      const Vector6d v = eigenvectors.col(i);
      unobserved += v.dot(delta) * v;
      ++n;
    }
  }
  if (removed) *removed = n;
  if (n == 0) return T_odo;
  if (n == 6) return T_vis;
  return SE3::exp(delta - unobserved) * T_vis;
}

double validDepthFraction(const cv::Mat& depth_m, int stride) {
  if (depth_m.empty() || depth_m.type() != CV_32FC1) return 0.0;
  int valid = 0, all = 0;
  for (int v = stride / 2; v < depth_m.rows; v += stride) {
    const float* row = depth_m.ptr<float>(v);
    for (int u = stride / 2; u < depth_m.cols; u += stride) {
      ++all;
      if (row[u] > 0.0f && std::isfinite(row[u])) ++valid;
    }
  }
  return all ? static_cast<double>(valid) / all : 0.0;
}

SourceMonitor::SourceMonitor(const SourceMonitorConfig& config) : config_(config) { config_.validate(); }

void SourceMonitor::setConfig(const SourceMonitorConfig& config) {
  config.validate();
  config_ = config;
  if (!config_.enabled) faults_ &= ~(kFaultWheelSlip | kFaultStuck | kFaultLifted);
}

void SourceMonitor::reset() {
  faults_ = 0;
  good_frames_ = degenerate_frames_ = clear_frames_ = 0;
  evidence_sum_ = 0.0;
  has_last_t_ = false;
  blind_s_ = blind_odometry_m_ = 0.0;
  was_blind_ = false;
}

bool SourceMonitor::odometryDistrusted() const {
  return (faults_ & (kFaultWheelSlip | kFaultStuck)) != 0;
}

bool SourceMonitor::disagree(const SE3& visual_motion, const SE3& odometry_motion) const {
  // The wheels' faults make the odometry report more translation than the base
  // made; its yaw is the gyro's. Less translation than vision sees, or a
  // different turn, is no evidence against the wheels (a stamp offset between
  // the odometry and the images shows as that in turns and accelerations).
  const double t_vis = visual_motion.translation().head<2>().norm();
  const double t_odo = odometry_motion.translation().head<2>().norm();
  double dt_m, dyaw;
  difference(visual_motion, odometry_motion, &dt_m, &dyaw);
  return t_odo - t_vis >= config_.min_disagreement_m && dt_m >= config_.min_disagreement_m;
}

double SourceMonitor::since(unsigned bit) const { return started_[bitIndex(bit)]; }

void SourceMonitor::set(unsigned bit, bool on, double t, const std::string& why, SourceVerdict* out) {
  const bool was = (faults_ & bit) != 0;
  if (on == was) return;
  const int i = bitIndex(bit);
  if (on) {
    faults_ |= bit;
    started_[i] = t;
    out->events.push_back(std::string("fault ") + faultName(bit) + " started at " + seconds(t) +
                          (why.empty() ? "" : ": " + why));
  } else {
    faults_ &= ~bit;
    out->events.push_back(std::string("fault ") + faultName(bit) + " ended at " + seconds(t) + " (lasted " +
                          seconds(t - started_[i]) + ")" + (why.empty() ? "" : ": " + why));
  }
}

// lifted: blind with frozen wheels; ends when vision has re-acquired the map.
void SourceMonitor::updateLift(const SourceObservation& obs, SourceVerdict* out) {
  const double dt = has_last_t_ ? std::max(0.0, obs.t_s - last_t_) : 0.0;
  const bool blind = obs.valid_fraction < config_.blind_valid_fraction;
  if (blind && !obs.has_odometry) {
    blind_s_ = 0.0;  // without the wheels' word a blind camera says nothing of a lift
    blind_odometry_m_ = 0.0;
  } else if (blind) {
    if (was_blind_) {  // counted from the first blind frame
      blind_s_ += dt;
      blind_odometry_m_ += obs.odometry_motion.translation().head<2>().norm();
    }
    if (config_.enabled && blind_s_ >= config_.lift_blind_s && blind_odometry_m_ < config_.frozen_m) {
      char why[160];
      std::snprintf(why, sizeof(why),
                    "the camera blind for %.2f s while the wheels moved %.3f m: the base may have been "
                    "carried, the pose is uncertain until vision re-acquires the map",
                    blind_s_, blind_odometry_m_);
      set(kFaultLifted, true, obs.t_s, why, out);
    }
  } else {
    blind_s_ = 0.0;
    blind_odometry_m_ = 0.0;
    if ((faults_ & kFaultLifted) && obs.vision_ok && obs.tracking) {
      set(kFaultLifted, false, obs.t_s, "vision re-acquired the map", out);
    }
  }
  was_blind_ = blind && obs.has_odometry;
}

// wheel_slip / stuck: the depth images convict the odometry; trusted again
// after exit_frames agreeing frames.
void SourceMonitor::updateOdometry(const SourceObservation& obs, SourceVerdict* out) {
  if (!config_.enabled || !obs.has_odometry || !obs.has_visual_motion || !obs.vision_ok) return;
  out->disagree = disagree(obs.visual_motion, obs.odometry_motion);
  const bool healthy = !obs.vision_degenerate && obs.inlier_ratio >= config_.min_inlier_ratio;
  const MotionEvidence& ev = obs.evidence;
  out->vote_odometry_wrong = out->disagree && healthy && ev.valid() && ev.mean_b - ev.mean_a >= config_.min_effect;
  if (!out->disagree) {
    ++good_frames_;
    evidence_sum_ = 0.0;
  } else {
    good_frames_ = 0;
    if (healthy && ev.valid()) {
      // Evidence for the odometry (z < 0) lowers the sum as much as evidence against raises it.
      evidence_sum_ = std::max(0.0, evidence_sum_ + (out->vote_odometry_wrong || ev.z < 0 ? ev.z : 0.0) -
                                        config_.evidence_slack);
    }
  }
  out->evidence_sum = evidence_sum_;
  const double dt_s = std::max(obs.interval_s, 1e-3);
  const double v_vis = obs.visual_motion.translation().head<2>().norm() / dt_s;
  const double v_odo = obs.odometry_motion.translation().head<2>().norm() / dt_s;
  if (!odometryDistrusted() && evidence_sum_ >= config_.evidence_z) {
    char why[200];
    std::snprintf(why, sizeof(why),
                  "the depth images fit vision's motion (%.3f m/s) and not the odometry's (%.3f m/s): "
                  "evidence %.1f (z %.1f, %d pixels); the odometry is not fused",
                  v_vis, v_odo, evidence_sum_, ev.z, ev.pixels);
    if (v_vis < config_.stuck_speed_mps) {
      set(kFaultStuck, true, obs.t_s, why, out);
    } else {
      set(kFaultWheelSlip, true, obs.t_s, why, out);
    }
  } else if (odometryDistrusted() && good_frames_ >= config_.exit_frames) {
    const std::string why = "the odometry agrees with vision again for " + std::to_string(good_frames_) + " frames";
    set(kFaultWheelSlip, false, obs.t_s, why, out);
    set(kFaultStuck, false, obs.t_s, why, out);
  }
}

SourceVerdict SourceMonitor::update(const SourceObservation& obs) {
  SourceVerdict out;
  updateLift(obs, &out);
  updateOdometry(obs, &out);
  degenerate_frames_ = obs.vision_ok && obs.vision_degenerate ? degenerate_frames_ + 1 : 0;
  clear_frames_ = obs.vision_ok && !obs.vision_degenerate ? clear_frames_ + 1 : 0;
  if (degenerate_frames_ >= config_.degenerate_frames) {
    set(kFaultVisualDegenerate, true, obs.t_s, "the visual system weakly constrained", &out);
  } else if (clear_frames_ >= config_.degenerate_frames || !obs.vision_ok) {
    set(kFaultVisualDegenerate, false, obs.t_s, "", &out);
  }
  set(kFaultVisualLost, !obs.tracking, obs.t_s, obs.tracking ? "tracking re-acquired" : "", &out);
  has_last_t_ = true;
  last_t_ = obs.t_s;
  out.faults = faults_;
  return out;
}

}  // namespace groundfusion
