// The ground robot's planar-motion constraint, absolute (beyond the paper).
//
// A camera rigidly mounted on a base that drives on a flat floor sees the floor
// plane at the same place in its own frame in every image: normal n (unit,
// camera coordinates, pointing from the floor towards the camera) and height
// h above it. With the world frame = the first camera, every camera pose
// T_W_C = (R, t) therefore satisfies
//     R n = n        (the camera only turns about the floor normal)
//     n . t = 0      (and stays at the height of the first camera)
// whatever the rest of the extrinsic is. Visual tracking knows neither: on a
// floor-dominated scene its height and tilt drift slowly (empty_hall: 33 mm and
// 0.3 deg in a minute), and every surfel fused after that is off by as much.
// The tight mode's planar prior is relative (frame to frame), so it slows that
// drift but cannot undo it; this constraint is absolute.
//
// n is measured, not taken from the nominal extrinsic (whose tilt is off by
// 0.4-0.6 deg on the simulated TurtleBot, which is what makes the odometry-only
// map of office_loop 17 mm off): fitFloorPlane() finds the floor in each depth
// image near where the extrinsic expects it, and FloorNormalEstimator averages
// the fits of the frames so far.
// Units: metres, radians. All functions are pure; FloorNormalEstimator is not
// thread-safe (one caller).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {

struct FloorFitConfig {
  double max_range_m = 4.0;        // depth beyond this is not used
  double max_tilt_rad = 0.1;       // the fit may differ this much from the expected normal
  double initial_band_m = 0.08;    // first selection: points this close to the expected floor,
  double initial_band_per_m = 0.02;  // plus this much per metre of depth (a tilted guess)
  // Then refits select the points within band_sigmas depth-noise sigmas of the
  // last plane, sigma(z) = depth_sigma_m + depth_sigma_per_m2 z^2 (Kinect-like),
  // and weight them by 1 / sigma^2.
  double band_sigmas = 3.0;
  double depth_sigma_m = 0.001;
  double depth_sigma_per_m2 = 0.0015;
  int refits = 4;
  // A point counts only where the surface around it (the depth 2 stride_px
  // pixels left, right, up and down) faces within acos(min_normal_cos) of n.
  double min_normal_cos = 0.9;
  int stride_px = 4;               // every stride-th pixel in u and v
  int min_points = 400;            // fewer floor points: no fit
  double min_extent_m = 0.2;       // the floor points must spread this far (weighted 1 sigma) both ways
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

struct FloorPlane {
  bool ok = false;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // camera frame, towards the camera
  double height_m = 0.0;     // camera above the floor: n . p + h = 0 on the floor
  int points = 0;            // inliers of the last refit
  double rms_m = 0.0;        // their RMS distance to the plane
  std::string message;       // why not ok
};

/// The floor in one depth image (CV_32FC1 metres, 0 invalid), searched near
/// the expected plane (n_expected . p + h_expected = 0, e.g. from the
/// extrinsic: n = R_B_C^T e_z, h = t_B_C.z) and refitted by weighted least
/// squares within a few noise sigmas of the last fit. Not ok (with the reason) if too few points, too little
/// spread, or a normal more than max_tilt_rad from the expected one.
FloorPlane fitFloorPlane(const cv::Mat& depth_m, const PinholeCamera& camera,
                         const Eigen::Vector3d& n_expected, double h_expected,
                         const FloorFitConfig& config);

/// The floor normal and height in the camera frame expected from the
/// extrinsic T_B_C (camera in base_footprint, whose z = 0 is the floor).
void expectedFloor(const SE3& T_B_C, Eigen::Vector3d* normal, double* height_m);

/// The pose on the planar manifold nearest to T_W_C: the twist of its rotation
/// about n (swing-twist decomposition) and its translation without the n
/// component. n must be a unit vector.
SE3 projectToPlanarMotion(const SE3& T_W_C, const Eigen::Vector3d& n);

/// The mean floor normal of the frames so far (rigid mount, flat floor). A fit
/// more than max_deviation_rad from the mean of at least min_frames fits is
/// refused (a ramp, a low table taken for the floor) and counted.
class FloorNormalEstimator {
 public:
  explicit FloorNormalEstimator(int min_frames = 5, double max_deviation_rad = 0.02)
      : min_frames_(min_frames), max_deviation_rad_(max_deviation_rad) {}
  /// Adds an ok fit; returns false (and counts it) if it was refused.
  bool add(const FloorPlane& plane);
  bool ready() const { return frames_ >= min_frames_; }
  Eigen::Vector3d normal() const;  // unit; zero before the first fit
  double heightM() const { return frames_ > 0 ? height_sum_ / frames_ : 0.0; }
  int frames() const { return frames_; }
  int refused() const { return refused_; }
  void reset() { *this = FloorNormalEstimator(min_frames_, max_deviation_rad_); }

 private:
  int min_frames_;
  double max_deviation_rad_;
  Eigen::Vector3d normal_sum_ = Eigen::Vector3d::Zero();
  double height_sum_ = 0.0;
  int frames_ = 0;
  int refused_ = 0;
};

}  // namespace groundfusion
