// Fusion of the visual estimate with the odometry motion (DESIGN.md 2.4).
//
// In each Gauss-Newton iteration the visual estimate of the frame-to-frame
// camera motion T_vis is combined with the odometry motion T_odo (both T_R_C,
// the current camera in the reference camera):
//     d = ||T_vis - T_odo||_F          (Frobenius norm of the 4x4 difference)
//     a = clamp(f(s * d), a_min, a_max)
//     T = T_vis * exp(a * log(T_vis^-1 * T_odo))   (geodesic interpolation)
// a = 0 keeps the visual estimate, a = 1 takes the odometry. Modes:
//   visual   a = 0 (odometry ignored, also as initial guess)
//   odometry a = 1 (odometry only)
//   fixed    a = fixed_weight
//   adaptive a from the disagreement d (the paper), and at least weak_weight
//            while the visual system of the iteration is degenerate (beyond
//            the paper: a blank wall lets vision slide slowly and
//            consistently, so d stays small while the error accumulates),
//            in the weak directions only (weak_directions_only): the visual
//            system's eigenvectors below the ratio take at least weak_weight
//            of the odometry's motion, the directions the images do fix (the
//            distance to the wall) keep a. The blend is then
//                T = exp(A log(T_odo T_vis^-1)) T_vis,  A = a I + (a_w - a) P
//            (P the projector on the weak eigenvectors), which is the
//            geodesic interpolation below when P = 0.
//            Also beyond the paper, the weight reads d against the interval
//            the odometry motion spans: over n = interval / interval_period_s
//            camera periods (rounded) (a dropped frame, a run of them, frames tracked
//            without a map update) the odometry's error grows with variance
//            ~ n^p (p = interval_power) while the visual estimate, tracked
//            against the map, does not, so
//                a_n = clamp(f(s d / n^(p/2)), a_min, a_max)
//                a   = a_n / (a_n + n^p (1 - a_n))
//            (the blend of two estimates whose variance ratio is n^p times
//            that of one period; n = 1 is the paper's weight)
//   tight    no interpolation: the odometry motion enters the Gauss-Newton
//            system as a prior residual r = log(T_R_C * T_odo^-1) with the
//            odometry covariance and the base's planar constraint (no roll,
//            pitch or height change of the base), mapped into the camera frame
//            through the extrinsic, so directions the images leave unconstrained
//            come from odometry.
// In every mode that tracks with odometry (fixed, adaptive, tight, and a
// fused mode whose odometry is missing for a frame), planar_weight b > 0 adds
// the planar-motion manifold of the floor (planar_motion.h) to each
// iteration's system: height and tilt residuals of T_W_C, with an information
// of b / (1 - b) times the system's mean diagonal, so that the directions the
// constraint leaves free are solved jointly with it. b = 1 is a hard
// constraint: the pose is also projected onto the manifold after each
// update. `visual` stays vision alone.
// Threading: OdometryFusionHook is used by one tracking thread at a time.
#pragma once

#include <string>

#include "groundfusion_core/fusion/planar_motion.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/tracking/dense_tracker.h"

namespace groundfusion {

enum class FusionMode { kVisual, kOdometry, kFixed, kAdaptive, kTight };
const char* toString(FusionMode mode);
/// Parses "visual" | "odometry" | "fixed" | "adaptive" | "tight"; throws
/// std::invalid_argument listing the accepted names otherwise.
FusionMode fusionModeFromString(const std::string& name);

enum class WeightFunction {
  kLinear,       // a = s * d
  kExponential,  // a = 1 - exp(-s * d)
};
WeightFunction weightFunctionFromString(const std::string& name);
const char* toString(WeightFunction f);

struct FusionConfig {
  FusionMode mode = FusionMode::kAdaptive;
  WeightFunction weight_function = WeightFunction::kLinear;
  // s, a_min and the fixed weight as shipped (config/fusion.yaml), chosen on
  // tuning seeds (bench/results/fusion_weight_retune.md): agreeing motions take
  // a small part of odometry (a_min = 0.1, the paper's form); the weight rises
  // with d from d = 0.5 mm, about the frame-to-frame noise, when vision is
  // disturbed, and reaches a_max at d = 4 mm (s = 200). A constant weight
  // (fixed) needs 0.35 not to lose track where vision is disturbed. a_max < 1
  // keeps part of the visual correction: d also measures how far the pose has
  // drifted from the map, so a = 1 would refuse the correction that lowers d
  // and the pose would run away on odometry (seen in the live demo with
  // a_max = 1: d ~ 8 mm, a = 1 on 76 % of the frames, ATE 1.0 cm).
  // The paper's weight alone: a_min = 0, a_max = 1.
  double balance_scale = 200.0;  // s, per unit of Frobenius distance
  double fixed_weight = 0.35;    // a in the fixed mode
  double weight_min = 0.1;       // a_min
  double weight_max = 0.8;       // a_max
  // Adaptive mode: while the visual normal equations of an iteration have an
  // eigenvalue below weak_eigenvalue_ratio times the largest (the tracker's
  // weak-direction test), a is at least weak_weight (not capped by a_max). 0 gives the paper's
  // weight alone.
  double weak_weight = 1.0;
  double weak_eigenvalue_ratio = 1e-3;
  // Adaptive mode: weak_weight applies to the weak directions only (the
  // eigenvectors of the visual system below the ratio), the others keep the
  // adaptive a; false: to the whole motion.
  bool weak_directions_only = true;
  // Adaptive mode: the nominal camera period (s) that the odometry interval
  // of a frame is counted in (see above), and the power p of the odometry
  // variance's growth with it: 1, the variance of a sum of independent
  // per-period errors (wheel slip, gyro noise); 2 would be a systematic error
  // (a wrong wheel scale). p = 1 as shipped, chosen on tuning seeds outside the
  // fusion study's (frame_drops seed 1012, map mean: p = 1 2.50 mm, p = 2
  // 2.64, the interval ignored 3.44, fixed 0.5 2.94). interval_period_s = 0:
  // the weight ignores the interval (the paper's weight alone).
  double interval_period_s = 1.0 / 30.0;
  double interval_power = 1.0;
  // Tight mode: odometry noise of the base motion between two frames (1 sigma),
  // growing with the distance and angle travelled, plus a floor.
  double odo_sigma_translation_m = 0.002;     // floor per frame
  double odo_sigma_translation_per_m = 0.02;  // fraction of the distance driven
  double odo_sigma_yaw_rad = 0.002;
  double odo_sigma_yaw_per_rad = 0.02;
  // Planar constraint of the base (height, roll, pitch do not change).
  double planar_sigma_z_m = 0.002;
  double planar_sigma_roll_pitch_rad = 0.002;
  // Scale of the visual normal equations: the tracker's H assumes residuals of
  // unit variance, so the prior is multiplied by this sigma^2 (metres).
  double visual_sigma_m = 0.01;
  // Absolute planar-motion constraint (planar_motion.h): 0 off, 1 hard (see
  // above). The floor normal is fitted in the depth images (floor) and
  // averaged over planar_min_frames fits or more. 0.9 as shipped (chosen on
  // the fusion study's first seeds, bench/results/fusion_study.md): a hard
  // constraint cannot absorb the fitted normal's ~0.01 deg error, which on
  // office_loop turned into yaw drift (ATE 0.21 cm against 0.16 off, 0.14 at 0.9).
  double planar_weight = 0.9;
  int planar_min_frames = 5;
  // Once the normal is ready, the floor is fitted in every this-many frames
  // only (the mount does not change; a fit costs ~2 ms at 640x480).
  int planar_fit_every_frames = 10;
  FloorFitConfig floor;

  /// Throws std::invalid_argument naming the first bad field (e.g. a_min > a_max).
  void validate() const;
};

class ConfigReader;
/// Reads the fusion's keys (the `fusion:` block of config/fusion.yaml) from
/// `reader` onto *config (absent keys keep its values) and validates it.
/// Throws ConfigError naming the file, line and key.
void readFusionConfig(ConfigReader& reader, FusionConfig* config);

/// ||A - B||_F of the 4x4 matrices.
double frobeniusDistance(const SE3& a, const SE3& b);
/// The weight a for a disagreement d under the config's mode and weight
/// function; `degenerate`: the visual system is weakly constrained (adaptive
/// mode: a >= weak_weight); `interval_periods`: n, the camera periods the
/// odometry motion spans (adaptive mode; values below 1 count as 1).
double fusionWeight(const FusionConfig& config, double d, bool degenerate = false,
                    double interval_periods = 1.0);
/// n for an odometry motion over interval_s: interval_s / interval_period_s
/// rounded to a whole number of periods (stamp jitter is no interval), at
/// least 1 (1 when interval_period_s is 0 or interval_s is not positive).
double intervalPeriods(const FusionConfig& config, double interval_s);
/// True when H has an eigenvalue below ratio times its largest (or is not
/// positive): some direction is weakly constrained.
bool isDegenerateSystem(const Matrix6d& H, double ratio);
/// T_vis * exp(a * log(T_vis^-1 * T_odo)).
/// Per direction: exp(A log(T_odo T_vis^-1)) T_vis with A = a I + (a_weak - a) P,
/// P the projector on the first `weak_count` columns of `directions`
/// (orthonormal, in the tracker's left-twist (v, w) coordinates); a_weak = a
/// is fusePoses(T_vis, T_odo, a).
SE3 fusePosesPerDirection(const SE3& T_vis, const SE3& T_odo, double a, double a_weak,
                          const Matrix6d& directions, int weak_count);
SE3 fusePoses(const SE3& T_vis, const SE3& T_odo, double a);

/// The prior of the tight mode in the tracker's parametrisation (left twist on
/// T_R_C, (v, w) order): information matrix of the camera motion for a base
/// motion T_odo_base (odom frame deltas) and extrinsic T_B_C, scaled to the
/// visual system (visual_sigma_m^2).
Matrix6d tightPriorInformation(const FusionConfig& config, const SE3& T_B_C, const SE3& T_odo_base);

/// Per-frame record of what the fusion did (the health signals of DESIGN.md 2.4).
struct FusionRecord {
  FusionMode mode = FusionMode::kAdaptive;
  double weight = 0.0;            // a of the last iteration (tight: 0)
  double distance = 0.0;          // d of the last iteration
  double max_weight = 0.0;        // largest a over the iterations
  int degenerate_iterations = 0;  // adaptive: iterations whose visual system was degenerate
  double interval_periods = 1.0;  // n: camera periods the odometry motion spans
  int iterations = 0;
  bool planar = false;            // the planar constraint was applied
  double planar_correction_m = 0.0;    // last iteration: distance from the manifold (before
  double planar_correction_rad = 0.0;  // the hard constraint's projection), translation and angle
  // The visual estimate T_R_C of the last iteration, before the blend (the
  // source monitor's view of what vision alone says); fused modes but tight.
  bool has_visual = false;
  SE3 T_R_C_visual;
};

/// The TrackingHook that applies FusionConfig inside the tracker's loop.
/// Call setOdometryMotion() before each track(); without it the hook is inert
/// (visual tracking), which is how "odometry unavailable" falls back.
class OdometryFusionHook : public TrackingHook {
 public:
  explicit OdometryFusionHook(const FusionConfig& config);

  /// T_odo (camera motion T_R_C from odometry), the base motion that produced
  /// it (for the tight prior's covariance), the extrinsic, and the time the
  /// motion spans (s; the adaptive weight's interval, 0: one period).
  void setOdometryMotion(const SE3& T_odo, const SE3& T_odo_base, const SE3& T_B_C,
                         double interval_s = 0.0);
  void clearOdometryMotion() { has_odometry_ = false; }
  bool hasOdometryMotion() const { return has_odometry_; }
  /// The planar constraint for the next track(): the reference pose T_W_R the
  /// tracker's T_R_C is relative to, and the floor normal in the world (unit).
  /// Inert while planar_weight is 0. Set after setOdometryMotion (which resets
  /// the record).
  void setPlanarConstraint(const SE3& T_W_R, const Eigen::Vector3d& normal_W);
  void clearPlanarConstraint() { has_planar_ = false; }

  void augmentSystem(const TrackingIteration& it, const SE3& T_R_C, Matrix6d* H,
                     Vector6d* b) override;
  SE3 afterUpdate(const TrackingIteration& it, const SE3& T_R_C_vis) override;

  /// Starts a new frame's record (called by setOdometryMotion / clear).
  void resetRecord();
  const FusionRecord& record() const { return record_; }
  const FusionConfig& config() const { return config_; }
  void setConfig(const FusionConfig& config);

 private:
  bool planarActive() const;
  double planarStrength() const;  // the constraint's information over the system's scale
  void augmentPlanar(const SE3& T_R_C, Matrix6d* H, Vector6d* b) const;
  SE3 applyPlanar(const SE3& T_R_C);  // records the distance from the manifold

  FusionConfig config_;
  bool has_odometry_ = false;
  SE3 T_odo_;
  double interval_periods_ = 1.0;
  Matrix6d prior_information_ = Matrix6d::Zero();
  bool has_planar_ = false;
  SE3 T_W_R_;
  Eigen::Vector3d planar_normal_ = Eigen::Vector3d::UnitZ();
  FusionRecord record_;
};

}  // namespace groundfusion
