// A camera's intrinsics as sensor_msgs/CameraInfo carries them, without ROS:
// read from a camera_calibration YAML (the file the ROS camera_calibration tool
// writes and camera_info_manager reads) or made from a field of view.
//
// The YAML's keys: image_width, image_height, camera_name, camera_matrix
// {rows: 3, cols: 3, data: [9]}, distortion_model, distortion_coefficients
// {rows: 1, cols: n, data: [n]}, rectification_matrix {3x3},
// projection_matrix {3x4}. Every error names the file, the line and the key.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace groundfusion_camera {

struct CameraCalibration {
  int width = 640;
  int height = 480;
  std::string camera_name;
  std::string distortion_model = "plumb_bob";
  std::vector<double> D = {0.0, 0.0, 0.0, 0.0, 0.0};
  // Row-major, as in sensor_msgs/CameraInfo.
  std::array<double, 9> K = {525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0};
  std::array<double, 9> R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  std::array<double, 12> P = {525.0, 0.0, 319.5, 0.0, 0.0, 525.0, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0};

  double fx() const { return K[0]; }
  double fy() const { return K[4]; }
  double cx() const { return K[2]; }
  double cy() const { return K[5]; }
  /// Throws std::invalid_argument naming the field (a size <= 0, fx or fy <= 0,
  /// a principal point outside the image, a coefficient count that does not fit
  /// the distortion model, a non-finite entry).
  void validate() const;
  /// "640x480 fx 525.0 fy 525.0 cx 319.5 cy 239.5 plumb_bob [0, 0, 0, 0, 0]"
  std::string describe() const;
};

/// Reads a camera_calibration YAML (a path, or a file:// URL as
/// camera_info_manager takes). Throws groundfusion::ConfigError
/// ("<file>:<line>: <key>: <problem>") for a missing or malformed file.
CameraCalibration readCameraCalibrationYaml(const std::string& path_or_url);

/// Writes `calibration` in the same format (for tests and for saving the
/// default of a device). Throws std::runtime_error when the file cannot be written.
void writeCameraCalibrationYaml(const CameraCalibration& calibration, const std::string& path);

/// An ideal pinhole camera of the given size and horizontal field of view
/// (radians) with square pixels and the principal point at the image centre
/// ((w - 1) / 2, (h - 1) / 2), as openni2_camera makes from the device's FOV.
/// hfov_rad <= 0 (unknown): the Kinect's nominal 525 px focal length at 640 px,
/// scaled to the width.
CameraCalibration calibrationFromFieldOfView(int width, int height, double hfov_rad,
                                             const std::string& camera_name = "");

}  // namespace groundfusion_camera
