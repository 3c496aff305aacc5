// Camera-to-base extrinsic calibration from a checkerboard (DESIGN.md 2.1).
//
// The unknown is T_B_C, the camera optical frame in base_footprint (z = 0 on
// the floor). Each view gives the board's inner corners in the image and the
// base pose T_O_B in the odom frame at the image time; the board is fixed in
// the odom frame at T_O_board. A corner p_k of the board projects to
//     u_ik = pi(K, T_B_C^-1 * T_O_B(i)^-1 * T_O_board * p_k).
// Two methods, one least-squares problem:
//  - kKnownBoard (the paper's): the board's pose in the base frame is
//    measured (T_B_board at the first view's base pose), so T_O_board is
//    known and only T_B_C is solved. With a single standing view this is the
//    paper's solvePnP + c_B = -R^T t; several views average the noise.
//  - kHandEye (beyond the paper): the board's pose is unknown and solved with
//    T_B_C from views at several base poses (AX = YB, X = T_B_C,
//    Y = T_O_board). OpenCV's calibrateHandEye needs rotations about at least
//    two non-parallel axes, which a ground robot cannot give: all its
//    rotations are about the floor normal. With planar motion the camera
//    height is unobservable (camera and board may both move up), and with
//    turns in place only, so are the camera's yaw and the direction of its
//    horizontal offset (the whole mount may turn about the base's z axis).
//    So the floor plane seen in each depth image supplies what planar motion
//    cannot: its normal in the camera frame is the base's z axis (roll and
//    pitch) and its distance is the camera height. Driving straight between
//    headings makes the yaw observable.
// Odometry is not exact: the gyro's angle random walk alone (0.0015 rad/sqrt(s)
// on the simulated Kobuki) turns the base's yaw by several mrad in half a
// minute, which at 2 m from the board is 10-20 mm, and a solver that trusts
// the odometry puts that error into the camera's offset (45 mm on the
// simulated calibration drive, 1.2 mm with the true base poses). So the views
// are grouped into stops (the base standing still), each stop's base pose
// gets a planar correction (x, y, yaw), and consecutive corrections are tied
// by the odometry's noise model (a random walk in time, distance and angle).
// Both are solved by Levenberg-Marquardt over the reprojection errors (Huber),
// the floor residuals, the odometry terms, and a weak prior on the initial
// T_B_C (the nominal mount) that keeps the problem regular. The posterior standard deviations of
// the camera's position (x, y, z in the base frame) and orientation (small
// rotations about the base's x, y, z axes: roll, pitch, yaw) tell what the
// views determined: a degree of freedom whose deviation stays near the prior's
// is reported as unobserved (it kept the initial value), never silently.
// Units: metres, radians, pixels. All functions are pure and thread-safe.
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/odometry/camera_odometry.h"

namespace groundfusion {

/// A checkerboard by its INNER corners. Board frame (OpenCV's object frame):
/// origin at the first inner corner, x along a row (cols), y along a column
/// (rows), z into the board.
struct CheckerboardSpec {
  int cols = 8;
  int rows = 6;
  double square_size_m = 0.05;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
  int corners() const { return cols * rows; }
  /// Corner k = r * cols + c at (c * s, r * s, 0): the order of detectCheckerboard().
  std::vector<Eigen::Vector3d> objectPoints() const;
};

struct CheckerboardDetection {
  bool ok = false;
  std::vector<Eigen::Vector2d> corners_px;  // row-major, as objectPoints()
  std::string message;                      // why not ok
};

/// Finds the board's inner corners (OpenCV findChessboardCorners, refined to
/// sub-pixel) in an 8-bit grey or BGR image. The corner order is made
/// canonical (row-major from the corner nearest the image's top left), so
/// that a board seen upright always gives the same object frame. Not ok,
/// with the reason, for an empty or wrongly typed image or no board.
CheckerboardDetection detectCheckerboard(const cv::Mat& image, const CheckerboardSpec& board);

struct BoardPose {
  bool ok = false;
  SE3 T_C_board;        // the board frame in the camera frame
  double rms_px = 0.0;  // reprojection RMS of the corners
  std::string message;
};

/// solvePnP of one view's corners (no lens distortion: the Kinect's colour
/// images are rectified). Not ok for a wrong corner count or a failed solve.
BoardPose solveBoardPose(const std::vector<Eigen::Vector2d>& corners_px,
                         const CheckerboardSpec& board, const PinholeCamera& camera);

/// One image of the board.
struct BoardView {
  double stamp_s = 0.0;
  std::vector<Eigen::Vector2d> corners_px;  // as objectPoints()
  SE3 T_O_B;                                // base pose at the image time
  /// Views with the same stop >= 0 were taken with the base standing still
  /// and share one (corrected) base pose: the mean of their odometry poses.
  /// -1: a stop of its own.
  int stop = -1;
  /// The floor in this view's depth (fitFloorPlane): unit normal in the
  /// camera frame pointing up, and the camera height above it.
  bool has_floor = false;
  Eigen::Vector3d floor_normal_C = Eigen::Vector3d::Zero();
  double floor_height_m = 0.0;
};

enum class CalibrationMethod { kKnownBoard, kHandEye };
const char* toString(CalibrationMethod method);
/// "known_board" or "hand_eye"; throws std::invalid_argument otherwise.
CalibrationMethod calibrationMethodFromString(const std::string& name);

struct ExtrinsicCalibrationConfig {
  CalibrationMethod method = CalibrationMethod::kHandEye;
  /// kKnownBoard: the board frame in the base frame at the first view.
  SE3 T_B_board;
  /// Start value and prior mean of T_B_C (the nominal mount).
  SE3 T_B_C_initial;
  double prior_translation_sigma_m = 0.05;  // weak: 5 cm
  double prior_rotation_sigma_rad = 0.05;   // weak: ~3 deg
  /// Detection noise of a corner, a floor: the posterior covariance is scaled
  /// up by the residuals when they are larger, never down.
  double corner_sigma_px = 0.3;
  double huber_px = 1.5;                    // robust kernel of the reprojection residuals
  double floor_normal_sigma_rad = 0.002;    // per view
  double floor_height_sigma_m = 0.002;      // per view
  bool use_floor = true;                    // the views' floor residuals
  /// The odometry's noise between consecutive stops (random walks; the
  /// simulated Kobuki's values): yaw sigma^2 = a^2 dt + (k |dyaw|)^2, position
  /// sigma^2 (each axis) = b^2 d + (c d)^2 + floor^2, for dt seconds, d metres
  /// and dyaw radians between the stops. Off: the odometry is taken as exact.
  bool model_odometry_noise = true;
  double odometry_yaw_noise_rad_per_sqrt_s = 0.0015;
  double odometry_yaw_scale_error = 0.002;
  double odometry_xy_noise_m_per_sqrt_m = 0.003;
  double odometry_xy_scale_error = 0.004;
  double odometry_xy_floor_m = 0.0005;
  int min_views = 3;
  /// A view whose own PnP fit is worse than this is dropped (a misdetection).
  double max_view_rms_px = 2.0;
  int max_iterations = 100;
  /// A degree of freedom is observed when its posterior deviation is below
  /// this fraction of the prior's.
  double observed_fraction = 0.2;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

struct ExtrinsicCalibrationResult {
  bool ok = false;
  std::string message;  // why not ok; otherwise a one-line summary
  SE3 T_B_C;
  SE3 T_O_board;  // solved (kHandEye) or given (kKnownBoard)
  int views_used = 0;
  int stops = 0;           // base poses (stops) among the used views
  /// Largest correction of a stop's odometry pose (m, rad).
  double max_stop_correction_m = 0.0;
  double max_stop_correction_rad = 0.0;
  int views_rejected = 0;  // bad corner count or PnP fit
  int floor_views = 0;
  int iterations = 0;
  double reprojection_rms_px = 0.0;   // over all corners of the used views
  double worst_view_rms_px = 0.0;
  double floor_normal_rms_rad = 0.0;  // residuals of the floor terms
  double floor_height_rms_m = 0.0;
  /// Posterior 1-sigma of the camera's x, y, z (m) in the base frame and of
  /// rotations about the base's x, y, z axes (roll, pitch, yaw, rad).
  std::array<double, 6> sigma{};
  /// Names ("x", "y", "z", "roll", "pitch", "yaw") of the degrees of freedom
  /// the views did not determine (held near T_B_C_initial by the prior).
  std::vector<std::string> unobserved;
  std::vector<double> view_rms_px;  // per used view
};

/// Solves T_B_C from the views (see the file comment). Not ok, with the
/// reason, for too few usable views or a bad configuration; bad views
/// (wrong corner count, non-finite values, a PnP fit worse than
/// max_view_rms_px) are dropped and counted.
ExtrinsicCalibrationResult calibrateExtrinsic(const std::vector<BoardView>& views,
                                              const CheckerboardSpec& board,
                                              const PinholeCamera& camera,
                                              const ExtrinsicCalibrationConfig& config);

/// Picks the calibration views of an image stream: images taken while the
/// base stands still (its odometry pose moved less than still_translation_m
/// and still_angle_rad over the still_window_s before the image: only past
/// odometry is needed, so a live node need not wait), at most views_per_stop
/// of each stop, min_frame_gap frames apart (independent noise). A stop is a
/// new one when the base stands still again at a pose new_stop_translation_m
/// or new_stop_angle_rad from the previous stop's. Not thread-safe.
struct ViewSelectorConfig {
  double still_window_s = 0.3;
  double still_translation_m = 0.001;
  double still_angle_rad = 0.05 * M_PI / 180.0;
  double new_stop_translation_m = 0.01;
  double new_stop_angle_rad = M_PI / 180.0;
  int views_per_stop = 5;
  int min_frame_gap = 5;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

class OdometryBuffer;

class CalibrationViewSelector {
 public:
  explicit CalibrationViewSelector(const ViewSelectorConfig& config = ViewSelectorConfig());
  /// For the image with this index and stamp: the stop id (>= 0) if it is to
  /// be used, with the base pose T_O_B at the stamp; -1 otherwise (moving, no
  /// odometry, the stop has its views, or too soon after the last view).
  /// Call accepted(frame_index) once the view was made (a board was found).
  int consider(long frame_index, double stamp_s, const OdometryBuffer& odometry, SE3* T_O_B);
  void accepted(long frame_index);
  int stops() const { return stops_; }
  int viewsAtCurrentStop() const { return taken_at_stop_; }

 private:
  ViewSelectorConfig config_;
  int stops_ = 0;
  int taken_at_stop_ = 0;
  long last_taken_ = -1000000;
  bool was_still_ = false;
  SE3 stop_pose_;
};

/// One view from one image: the board's corners (detectCheckerboard) and,
/// when `depth_m` is not empty (CV_32FC1, metres, 0 invalid), the floor fitted
/// near where `T_B_C_expected` (the nominal mount) puts it. `bgr` is an 8-bit
/// grey or BGR image. False with the reason if there is no board (a failed
/// floor fit only leaves has_floor false; its reason goes to *floor_message).
bool makeBoardView(const cv::Mat& bgr, const cv::Mat& depth_m, double stamp_s, const SE3& T_O_B,
                   int stop, const CheckerboardSpec& board, const PinholeCamera& camera,
                   const SE3& T_B_C_expected, BoardView* view, std::string* message,
                   std::string* floor_message = nullptr);

/// The result as YAML lines (method, views, residuals, sigmas, unobserved)
/// for the `calibration:` block of calibration/*.yaml.
std::string calibrationReportYaml(const ExtrinsicCalibrationResult& result,
                                  const ExtrinsicCalibrationConfig& config);

/// Camera position and rotation difference between two extrinsics, for
/// reports: translation (m) and rotation angle (rad) of a^-1 b.
void extrinsicDifference(const SE3& a, const SE3& b, double* translation_m, double* angle_rad);

/// The error of `estimate` against `reference` in the parameters of the
/// result's sigmas: camera position difference (x, y, z, m, base frame), then
/// the rotation vector of R_est R_ref^T (about the base's x, y, z, rad).
Eigen::Matrix<double, 6, 1> extrinsicError(const SE3& estimate, const SE3& reference);

/// The calibration file's contents (calibration/*.yaml, writeExtrinsicYaml):
/// the solved T_B_C, the frame names, `source` = "<who> <method>, <UTC time>"
/// and the report block.
Extrinsic calibratedExtrinsic(const ExtrinsicCalibrationResult& result,
                              const ExtrinsicCalibrationConfig& config, const std::string& parent_frame,
                              const std::string& child_frame, const std::string& who);

}  // namespace groundfusion
