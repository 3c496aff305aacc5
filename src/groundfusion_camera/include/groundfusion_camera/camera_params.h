// The camera nodelet's parameters (private namespace) onto the core's config
// structs, with the structs' values as the defaults (config/camera.yaml states
// them; a test checks that they agree). Names are the struct fields':
//   backend, device, device_index, width, height, fps, depth_registration,
//   frame_sync, mirror, colour_format, max_pair_dt_s, oni_loop, oni_speed,
//   oni_depth_registered, stamp_source, stamp_window_s, stamp_reset_threshold_s,
//   stamp_reset_confirm_samples, fixed_latency_s, debayer, retry_period_s,
//   grab_timeout_s, no_frame_timeout_s, rgb_calibration_file,
//   depth_calibration_file, camera_link_frame, rgb_frame, rgb_optical_frame,
//   depth_frame, depth_optical_frame, publish_tf, rgb_frame_y_m,
//   depth_frame_y_m, diagnostics_period_s, queue_size, synthetic_* (the
//   synthetic source's).
// An invalid or contradictory value throws ParameterError naming the
// parameter(s) and value(s); a calibration YAML is read here, so that a bad
// file is reported at start-up. Call at start-up (the parameter server).
#pragma once

#include <ros/node_handle.h>

#include <string>
#include <utility>
#include <vector>

#include "groundfusion_camera/frame_publisher_logic.h"
#include "groundfusion_camera/frame_source.h"
#include "groundfusion_camera/source_supervisor.h"
#include "groundfusion_camera/synthetic_source.h"

namespace groundfusion_camera {

/// The nodelet's own parameters (ROS plumbing). Units in the names.
struct CameraRosConfig {
  std::string backend = "openni2";  // openni2 | freenect | synthetic
  // camera_calibration YAMLs ("" = from the device's field of view).
  std::string rgb_calibration_file;
  std::string depth_calibration_file;
  // Static TF: camera_link -> rgb / depth frame (offset along y, m, as
  // openni2_launch's defaults) -> the optical frames. Off when the robot's URDF
  // has the camera frames.
  bool publish_tf = true;
  double rgb_frame_y_m = -0.045;
  double depth_frame_y_m = -0.02;
  double diagnostics_period_s = 1.0;  // <= 0: none
  int queue_size = 5;                 // image publishers
  // A failure that repeats word for word is logged again after this long
  // (it is on /diagnostics at every period).
  double repeat_error_period_s = 30.0;
};

struct CameraNodeConfig {
  CameraRosConfig ros;
  SourceConfig source;
  SyntheticConfig synthetic;
  PublisherConfig publisher;
  SupervisorConfig supervisor;
  std::vector<std::pair<std::string, std::string>> effective;  // name, value in effect
  std::vector<std::string> unknown;  // set under the namespace, read by nothing (misspelt)
};

CameraNodeConfig loadCameraNodeConfig(const ros::NodeHandle& pnh);

}  // namespace groundfusion_camera
