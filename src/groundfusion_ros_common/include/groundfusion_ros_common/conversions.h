// Messages <-> core types for the SLAM nodelet. Every conversion checks its
// input and returns false with a message naming what was wrong (encoding,
// size, step, intrinsics), so the caller can skip the frame with a throttled
// error instead of crashing. Pure functions; thread-safe.
#pragma once

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Quaternion.h>
#include <geometry_msgs/Transform.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <opencv2/core.hpp>
#include <string>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/camera/undistorter.h"
#include "groundfusion_core/geometry/se3.h"

namespace groundfusion_ros {

/// Colour to CV_8UC3 RGB (cv_bridge): encodings rgb8, bgr8 (swapped), mono8
/// (expanded). The layout is checked first: the error names the size, step or
/// byte count that is wrong (data must be exactly step x height bytes).
bool imageToRgb(const sensor_msgs::Image& msg, cv::Mat* rgb, std::string* error);
/// Depth to CV_32FC1 metres (0 = invalid), through cv_bridge: 16UC1 / mono16
/// (millimetres) or 32FC1 (metres, NaN / inf / <= 0 become 0); little-endian.
bool imageToDepth(const sensor_msgs::Image& msg, cv::Mat* depth_m, std::string* error);
/// Pinhole intrinsics from K, and the lens distortion from distortion_model and
/// D (plumb_bob, rational_polynomial, or none; an unknown model, or a count the
/// model does not have, is refused by name). The images of a camera_info with
/// non-zero distortion are to be rectified (groundfusion::Undistorter) before
/// `camera` describes them.
bool cameraInfoToPinhole(const sensor_msgs::CameraInfo& msg, groundfusion::PinholeCamera* camera,
                         groundfusion::LensDistortion* distortion, std::string* error);

groundfusion::SE3 toSE3(const geometry_msgs::Transform& t);
geometry_msgs::Transform toTransform(const groundfusion::SE3& T);
geometry_msgs::Pose toPose(const groundfusion::SE3& T);
/// The yaw (rad, about +z, in (-pi, pi]) of a quaternion, e.g. of nav_msgs/Odometry.
double yawOf(const geometry_msgs::Quaternion& q);

}  // namespace groundfusion_ros
