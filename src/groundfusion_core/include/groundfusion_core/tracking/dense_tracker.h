// Dense frame-to-model RGB-D tracking (ElasticFusion style, CPU).
//
// Minimises E = E_icp + w_rgb * E_rgb over the pose of the current camera by
// Gauss-Newton on a coarse-to-fine pyramid, against a ModelPrediction rendered
// from the map at a reference pose T_W_R (normally the previous camera pose):
//  - E_icp: point-to-plane distance (metres) between the current vertices,
//    moved into the reference camera, and the predicted vertices and normals
//    at the pixel they project to (projective data association), with outlier
//    rejection by point distance and by the angle between the normals;
//  - E_rgb: difference (intensity units in [0, 1]) between the predicted
//    intensity at the warped pixel (bilinear, with its image gradients) and the
//    current intensity, for pixels whose current depth places them on the
//    predicted surface (occlusion test) and whose gradient is strong enough.
// Both terms use a Huber kernel (switchable) with thresholds in their units.
//
// Parametrisation: the unknown is T_R_C, the current camera in the reference
// camera; each step solves H xi = b (6x6, double) for a twist xi = (v, w) and
// updates T_R_C <- exp(xi) * T_R_C (a left perturbation in the reference frame).
// For a prediction rendered at the previous pose, T_R_C is the frame-to-frame
// motion, the same quantity as the odometry motion T_odo of DESIGN.md.
//
// Threading: a DenseTracker holds only its config and scratch buffers; track()
// is not re-entrant on one instance (use one tracker per thread) and uses
// OpenMP inside, with per-thread 21+6 accumulators reduced in a fixed order
// (results do not depend on thread scheduling for a fixed thread count).
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/prediction/model_prediction.h"

namespace groundfusion {

enum class RobustKernel { kNone, kHuber };

/// How the photometric system is weighted against the ICP system.
///  kFixed: H = H_icp + w_rgb H_rgb (metres vs intensity units in [0, 1]).
///  kNoise: H = H_icp + w_rgb (sigma_icp^2 / sigma_rgb^2) H_rgb, each sigma the
///          RMS of its inlier residuals at the previous iteration: each term
///          counts by its measured noise (w_rgb = 1: as if both were white).
enum class RgbWeighting { kFixed, kNoise };
const char* toString(RgbWeighting w);

struct DenseTrackerConfig {
  static constexpr int kMaxLevels = 5;
  int num_levels = 3;
  /// Gauss-Newton iterations per level, index 0 = finest (640x480) level.
  std::vector<int> iterations_per_level = {4, 3, 8};
  /// The finest level evaluates every level0_stride-th pixel in x and y (1 =
  /// all). Its system is scaled by level0_stride^2 so that H, b (and what a
  /// TrackingHook sees) keep the magnitude of the full-resolution system; the
  /// inlier counts and ratios (hook, health) refer to the evaluated pixels.
  int level0_stride = 3;
  /// With level0_stride > 1: the finest level's last iteration (its
  /// iterations_per_level-th, or the one after a strided step met the
  /// convergence test) evaluates all pixels, so the final step and the health
  /// are full resolution.
  bool level0_final_full = false;
  /// The second level (320x240) evaluates every level1_stride-th pixel in x
  /// and y (1 = all), scaled by level1_stride^2 like level0_stride. 2: the
  /// tracker ~1.5x faster, office_loop ATE 0.342 vs 0.336 cm, TUM unchanged.
  int level1_stride = 2;
  /// Weight of the photometric term (see RgbWeighting); 0 disables it (ICP only).
  double w_rgb = 1.0;
  RgbWeighting rgb_weighting = RgbWeighting::kNoise;
  /// Affine brightness: the residual is I_pred - (gain I_cur + bias), gain
  /// and bias refitted to the photometric inliers after every iteration
  /// (alternation, as DSO / BAD SLAM model exposure), so that an exposure or
  /// white-balance change does not pull the pose. Bounded by rgb_affine_max_*.
  bool rgb_affine = true;
  double rgb_affine_max_gain = 2.0;   // gain in [1 / max, max]
  double rgb_affine_max_bias = 0.3;   // |bias|, intensity units
  /// Per-pixel weight c^2 / (c^2 + |grad I|^2) (c = rgb_gradient_scale at
  /// 640x480, x 2 per coarser level; intensity units per pixel): a pixel of
  /// strong gradient turns a colour-depth misregistration or blur of a pixel
  /// into a large residual, so it counts less. 0 = off (all weights 1).
  double rgb_gradient_scale = 0.05;
  /// Pixels within this many pixels (at 640x480, halved per level, at least
  /// 1) of a depth discontinuity or a depth hole are left out of the
  /// photometric term: there colour and depth disagree most (misregistration,
  /// IR shadows, mixed pixels). 0 = off. A discontinuity: neighbouring depths
  /// differing by more than rgb_edge_jump_ratio times the depth.
  int rgb_edge_band_px = 4;
  double rgb_edge_jump_ratio = 0.03;
  /// Colour-depth consistency: after each level, the step that the ICP term
  /// alone would take from the joint estimate, chi^2 = b_icp^T H_icp^+ b_icp
  /// / sigma_icp^2 scaled to rgb_consistency_pixels ICP pixels. Above
  /// rgb_consistency_chi2 the photometric term pulled the pose against the
  /// geometry (colour misregistered or out of sync with depth): the finer
  /// levels weigh it by rgb_consistency_chi2 / chi^2. 0 = off.
  double rgb_consistency_chi2 = 1.0;
  int rgb_consistency_pixels = 1000;
  /// Along the directions the ICP term leaves weakly constrained (its
  /// eigenvalues below weak_eigenvalue_ratio x the largest: a floor or a lone
  /// wall), the photometric system has this weight instead (same units as a
  /// fixed w_rgb; not lowered by the consistency check): there the colour is
  /// the only measurement and must not be scaled down to the noise ratio of
  /// the constrained ones. 0 = off (one weight for all directions).
  double rgb_weak_direction_weight = 1.0;
  RobustKernel robust_kernel = RobustKernel::kHuber;
  double huber_icp_m = 0.01;        // Huber threshold of point-to-plane residuals
  double huber_rgb = 0.02;          // Huber threshold of intensity residuals
  double max_icp_distance_m = 0.1;  // association rejected beyond this distance
  double max_normal_angle_deg = 30.0;
  double max_rgb_residual = 0.15;   // photometric outlier rejection
  double min_rgb_gradient = 0.005;  // |grad I| per pixel below which a pixel is skipped
  double rgb_max_depth_diff_m = 0.05;  // occlusion test of the photometric term
  /// ICP residuals are scaled by sigma(1 m) / sigma(z), with the depth noise
  /// model sigma(z) = a + b (z - 0.4)^2 (metres), so that far, noisy depth
  /// counts less; false weighs all depths alike.
  bool icp_noise_weighting = true;
  double depth_noise_a_m = 0.0012;
  double depth_noise_b_per_m = 0.0019;
  /// Convergence: a level stops when the step is below both thresholds.
  double convergence_translation_m = 2e-5;
  double convergence_rotation_rad = 2e-5;
  /// Level l's thresholds are the above times this^l (>= 1): a coarse level,
  /// whose pixels are 2^l times larger, hands over to the next once its steps
  /// are small at its own scale (1: every level to the finest's thresholds;
  /// bench/results/tracking.md).
  double convergence_level_scale = 2.0;
  /// Health: an eigenvalue of H below this fraction of the largest one marks
  /// its eigenvector as a weakly constrained direction.
  double weak_eigenvalue_ratio = 1e-3;
  /// Failure: fewer inliers (absolute / fraction of valid pixels) at level 0
  /// (both counted on the evaluated pixels, see level0_stride),
  /// or a step larger than these bounds from the initial guess (the odometry
  /// motion, or the last pose without odometry), marks the result as failed.
  int min_inliers = 500;
  double min_inlier_ratio = 0.15;
  double max_motion_translation_m = 0.3;
  double max_motion_rotation_rad = 0.5;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

class ConfigReader;
/// Reads the tracker's keys (the `tracker:` block of config/tracking.yaml)
/// from `reader` onto *config (absent keys keep its values) and validates it.
/// Throws ConfigError naming the file, line and key.
void readDenseTrackerConfig(ConfigReader& reader, DenseTrackerConfig* config);

/// The current frame prepared for tracking: per level, its camera, vertices,
/// normals and intensity (images as in pinhole_camera.h).
struct TrackingFrame {
  std::vector<PinholeCamera> cameras;
  std::vector<cv::Mat> depth;      // CV_32FC1 metres (level 0 = the input depth)
  std::vector<cv::Mat> vertices;   // CV_32FC3
  std::vector<cv::Mat> normals;    // CV_32FC3
  std::vector<cv::Mat> intensity;  // CV_32FC1
  int valid_pixels = 0;            // valid depth pixels at level 0
};

/// Builds the tracking pyramid of a frame: depth (CV_32FC1, metres, 0 invalid)
/// and intensity (CV_32FC1) of the camera's size. `normal_depth` (same size,
/// may be empty) is the depth the normals are computed from, e.g. a bilateral
/// filtered copy; vertices always come from `depth`. Levels finer than
/// `normal_level` take their normals from that level (less noisy on
/// Kinect-class depth) where the depths agree; 0 computes each level's own.
TrackingFrame buildTrackingFrame(const cv::Mat& depth, const cv::Mat& intensity,
                                 const PinholeCamera& camera, int levels,
                                 const cv::Mat& normal_depth = cv::Mat(),
                                 int normal_level = 0);

/// The pixels of a depth image (CV_32FC1, metres, 0 invalid) the photometric
/// term may use: 255 farther than band_px pixels from a depth discontinuity
/// (neighbouring depths differing by more than jump_ratio times the depth) or
/// a hole, 0 within (CV_8UC1). See DenseTrackerConfig::rgb_edge_band_px.
cv::Mat photometricEdgeMask(const cv::Mat& depth, int band_px, double jump_ratio);

/// Health of one tracking run, computed on the finest level's last iteration.
struct TrackingHealth {
  int icp_inliers = 0;             // evaluated pixels only (see level0_stride)
  double icp_inlier_ratio = 0.0;   // icp_inliers / evaluated valid current pixels at level 0
  int rgb_inliers = 0;
  double icp_rmse_m = 0.0;         // RMS point-to-plane residual of the inliers
  double rgb_rmse = 0.0;           // RMS intensity residual of the photometric inliers
  double rgb_gain = 1.0;           // affine brightness of the current frame (rgb_affine)
  double rgb_bias = 0.0;
  /// The weight the photometric system had at the finest level's last
  /// iteration (w_rgb, x sigma_icp^2 / sigma_rgb^2 with kNoise, x the
  /// consistency factor); 0 when the term is off.
  double rgb_weight = 0.0;
  double rgb_consistency_chi2 = 0.0;   // at the second-finest level's end (0: not evaluated)
  double rgb_consistency_factor = 1.0; // applied to the finest level
  double final_error = 0.0;        // robust E_icp + w_rgb E_rgb, per inlier
  Vector6d eigenvalues = Vector6d::Zero();   // of H (ascending), (v, w) units
  Matrix6d eigenvectors = Matrix6d::Zero();  // columns match eigenvalues
  double min_eigenvalue = 0.0;
  double condition_number = 0.0;   // largest / smallest eigenvalue
  /// Eigenvectors (columns of `eigenvectors`) whose eigenvalue is below
  /// weak_eigenvalue_ratio * largest: the weakly constrained directions.
  std::vector<Vector6d> weak_directions;
  /// Bit i set (i = 0..5 for tx, ty, tz, rx, ry, rz) when that axis has a
  /// component above 0.5 in some weak direction.
  int weak_axes_mask = 0;
  std::array<int, DenseTrackerConfig::kMaxLevels> iterations{};  // per level
  std::array<double, DenseTrackerConfig::kMaxLevels> level_ms{};  // wall time per level
  int total_iterations = 0;
  bool converged = false;  // the finest level stopped on the step threshold

  /// "tx,rz"-style list of weak axes ("" when well constrained).
  std::string weakAxesString() const;
};

/// The eigen-decomposition of a normal-equation matrix H ((v, w) units) and
/// its weakly constrained directions: those whose eigenvalue is below `ratio`
/// times the largest (all six when H is not positive). The weak ones are the
/// first `weak_count` columns (eigenvalues ascending). The one criterion of
/// the tracker's health and of the fusion's degeneracy handling.
struct EigenAnalysis {
  Vector6d eigenvalues = Vector6d::Zero();
  Matrix6d eigenvectors = Matrix6d::Zero();
  int weak_count = 0;
};
EigenAnalysis analyseSystem(const Matrix6d& H, double ratio);

enum class TrackingStatus {
  kOk,
  kNoPrediction,     // the reference prediction is empty
  kTooFewInliers,    // below min_inliers / min_inlier_ratio
  kDegenerate,       // the normal equations could not be solved
  kExcessiveMotion,  // the estimate moved beyond the motion bounds
};
const char* toString(TrackingStatus status);

struct TrackingResult {
  TrackingStatus status = TrackingStatus::kNoPrediction;
  std::string message;
  SE3 T_W_C;   // estimated pose of the current camera
  SE3 T_R_C;   // the same, relative to the reference camera of the prediction
  TrackingHealth health;
  bool ok() const { return status == TrackingStatus::kOk; }
};

/// State of the Gauss-Newton loop passed to a TrackingHook.
struct TrackingIteration {
  int level = 0;             // pyramid level (0 = finest)
  int iteration = 0;         // iteration within the level
  int global_iteration = 0;  // iterations done so far over all levels
  int stride = 1;            // pixel stride of this system (level0_stride or 1)
  int icp_inliers = 0;
  int rgb_inliers = 0;
  double error = 0.0;        // robust error per inlier before the step
  SE3 T_W_R;                 // reference (prediction) pose
  SE3 T_R_C_initial;         // initial guess of the relative pose
  Matrix6d H = Matrix6d::Zero();  // the visual system (before any prior)
  Vector6d b = Vector6d::Zero();
  Vector6d xi = Vector6d::Zero();  // the step that was applied (afterUpdate only)
};

/// Per-iteration hook where odometry fusion plugs into the tracker.
///  (b) augmentSystem(): called before every solve with the visual system
///      H xi = b of the current linearisation point T_R_C; add a prior
///      (H_prior, b_prior) in the same parametrisation (left twist in the
///      reference frame, H += H_prior, b += b_prior; b = -J^T W r).
///  (a) afterUpdate(): called after every step with the visual estimate
///      T_R_C_vis = exp(xi) * T_R_C; the returned pose replaces it (e.g. the
///      adaptive SE(3) interpolation towards the odometry motion T_odo).
/// Both default to no-ops. Called from the tracking thread only.
class TrackingHook {
 public:
  virtual ~TrackingHook() = default;
  virtual void augmentSystem(const TrackingIteration& /*it*/, const SE3& /*T_R_C*/,
                             Matrix6d* /*H*/, Vector6d* /*b*/) {}
  virtual SE3 afterUpdate(const TrackingIteration& /*it*/, const SE3& T_R_C_vis) {
    return T_R_C_vis;
  }
};

class DenseTracker {
 public:
  explicit DenseTracker(const DenseTrackerConfig& config);

  /// Tracks `frame` against `reference` (levels from buildPredictionPyramid,
  /// rendered at T_W_R), starting from the initial guess T_W_C_guess (the
  /// caller passes the previous pose by default). Never throws on bad data:
  /// failures are reported in the result's status and message.
  TrackingResult track(const TrackingFrame& frame, const std::vector<PredictionLevel>& reference,
                       const SE3& T_W_R, const SE3& T_W_C_guess,
                       TrackingHook* hook = nullptr) const;

  const DenseTrackerConfig& config() const { return config_; }

 private:
  struct System;
  struct Solve;  // the Gauss-Newton state of one track() call
  // `photo`: the level's photometric records (PredictionLevel::photometric);
  // unused when use_rgb is false.
  // `mask` (CV_8UC1, may be empty): photometric pixels of the current frame
  // (0 = left out). The photometric weight, gain and bias come from *solve.
  System buildSystem(const TrackingFrame& frame, const PredictionLevel& ref, const cv::Mat& photo,
                     const cv::Mat& mask, int level, const SE3& T_R_C, bool use_rgb, int stride,
                     const Solve& solve) const;
  // The Gauss-Newton iterations of one level; its iteration count and
  // convergence go to *health.
  void solveLevel(const TrackingFrame& frame, const PredictionLevel& ref, const cv::Mat& photo,
                  const cv::Mat& mask, int level, bool use_rgb, TrackingHook* hook, Solve* solve,
                  TrackingHealth* health) const;
  // The photometric system's weight in H (w_rgb, noise ratio, consistency).
  double rgbWeight(const Solve& solve) const;
  // After each iteration: the noise of both terms and the affine brightness.
  void updatePhotometricState(const System& s, Solve* solve) const;
  // After a level above the finest: the colour-depth consistency factor.
  void checkConsistency(const System& s, Solve* solve) const;
  // Per level, the current pixels the photometric term may use (empty: all).
  std::vector<cv::Mat> photometricMasks(const TrackingFrame& frame, int levels) const;
  // The health of the finest level's last system: inliers, residuals and
  // the eigen-analysis of H.
  void finalHealth(const TrackingFrame& frame, const System& last, TrackingHealth* health) const;

  DenseTrackerConfig config_;
};

}  // namespace groundfusion
