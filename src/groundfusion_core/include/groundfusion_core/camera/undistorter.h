// Lens distortion (the models of a ROS camera_info) and the rectification of
// a camera's images onto the ideal pinhole camera of the same K.
//
// Models, with D in OpenCV's order:
//  - "plumb_bob":           k1 k2 p1 p2 k3 (5 coefficients);
//  - "rational_polynomial": k1 k2 p1 p2 k3 k4 k5 k6 (8);
//  - "" (no model given):   only with no or all-zero coefficients (none).
// Any other name (e.g. "equidistant", a fisheye model) is refused by name:
// its images would be wrong however the coefficients read.
//
// The rectified images keep the input's K and size: they are images of the
// PinholeCamera the camera_info's K describes (the camera_info's P, which a
// calibration may scale or crop, is not used). Where a rectified pixel's
// source lies outside the raw image, its depth is 0 (invalid) and its colour
// the nearest raw border pixel's. Colour is interpolated bilinearly; depth is
// taken from the nearest raw pixel, never blended (a blend across a depth
// edge would be a surface that is not there), so 0 stays invalid.
//
// Not thread-safe: one Undistorter per processing thread. Units: pixels.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"

namespace groundfusion {

struct LensDistortion {
  std::string model;                 // "plumb_bob", "rational_polynomial" or ""
  std::vector<double> coefficients;  // D, OpenCV's order

  /// No distortion: no coefficient, or all of them exactly zero.
  bool isZero() const;
  /// Throws std::invalid_argument naming the problem: an unknown model (by
  /// name, even with zero coefficients), non-zero coefficients without a
  /// model, a count the model does not have, a non-finite coefficient.
  void validate() const;
  /// "none", or e.g. "plumb_bob [0.2, 0, 0, 0, 0]".
  std::string toString() const;
  bool operator==(const LensDistortion& o) const { return model == o.model && coefficients == o.coefficients; }
  bool operator!=(const LensDistortion& o) const { return !(*this == o); }
};

/// Where the ideal (rectified) pixel `pixel` of `camera` is seen in the raw,
/// distorted image: the forward model (OpenCV's, the one ROS uses).
Eigen::Vector2d distortPixel(const PinholeCamera& camera, const LensDistortion& distortion,
                             const Eigen::Vector2d& pixel);

class Undistorter {
 public:
  /// The calibration of the next images. The remap tables are rebuilt only
  /// when it differs from the last one (a camera_info repeats every frame),
  /// and not at all for zero distortion. Throws std::invalid_argument
  /// (LensDistortion::validate, PinholeCamera::validate).
  void setCalibration(const PinholeCamera& camera, const LensDistortion& distortion);

  /// True when images are changed: a non-zero distortion is set.
  bool active() const { return active_; }
  const PinholeCamera& camera() const { return camera_; }
  const LensDistortion& distortion() const { return distortion_; }
  /// How often the tables were built (a steady calibration: once).
  int tableBuilds() const { return table_builds_; }

  /// Colour (CV_8UC3 or any type cv::remap takes), bilinear. Inactive: the
  /// input itself (no copy). Throws std::invalid_argument if its size is not
  /// the camera's.
  cv::Mat rectifyColour(const cv::Mat& image) const;
  /// Depth (CV_32FC1, metres, 0 = invalid), nearest raw pixel; NaN, inf and
  /// negative values become 0. Inactive: the input itself (no copy).
  /// Throws std::invalid_argument for another type or size.
  cv::Mat rectifyDepth(const cv::Mat& depth_m) const;

 private:
  void checkSize(const cv::Mat& image, const char* what) const;

  PinholeCamera camera_;
  LensDistortion distortion_;
  bool configured_ = false;
  bool active_ = false;
  int table_builds_ = 0;
  cv::Mat map_x_, map_y_;          // CV_32FC1, raw pixel of each rectified pixel (depth)
  cv::Mat map_fixed_, map_frac_;   // the same in fixed point (CV_16SC2 + CV_16UC1, colour)
};

}  // namespace groundfusion
