#include "groundfusion_ros_common/conversions.h"

#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>

#include "groundfusion_core/camera/rgbd_frame.h"

namespace groundfusion_ros {

namespace {
bool checkLayout(const sensor_msgs::Image& msg, size_t bytes_per_pixel, std::string* error) {
  if (msg.width == 0 || msg.height == 0) {
    *error = "image has zero size (" + std::to_string(msg.width) + "x" + std::to_string(msg.height) + ")";
    return false;
  }
  if (msg.step < msg.width * bytes_per_pixel) {
    *error = "image step " + std::to_string(msg.step) + " is smaller than width x " +
             std::to_string(bytes_per_pixel) + " bytes";
    return false;
  }
  if (msg.data.size() < static_cast<size_t>(msg.step) * msg.height) {
    *error = "image data has " + std::to_string(msg.data.size()) + " bytes, expected step x height = " +
             std::to_string(static_cast<size_t>(msg.step) * msg.height);
    return false;
  }
  if (msg.is_bigendian) {
    *error = "big-endian images are not supported";
    return false;
  }
  return true;
}
}  // namespace

bool imageToRgb(const sensor_msgs::Image& msg, cv::Mat* rgb, std::string* error) {
  int channels = 0;
  if (msg.encoding == "rgb8" || msg.encoding == "bgr8") {
    channels = 3;
  } else if (msg.encoding == "mono8") {
    channels = 1;
  } else {
    *error = "colour encoding '" + msg.encoding + "' is not supported (expected rgb8, bgr8 or mono8)";
    return false;
  }
  if (!checkLayout(msg, channels, error)) return false;
  const cv::Mat view(msg.height, msg.width, channels == 3 ? CV_8UC3 : CV_8UC1,
                     const_cast<uint8_t*>(msg.data.data()), msg.step);
  if (msg.encoding == "rgb8") {
    *rgb = view.clone();
  } else if (msg.encoding == "bgr8") {
    cv::cvtColor(view, *rgb, cv::COLOR_BGR2RGB);
  } else {
    cv::cvtColor(view, *rgb, cv::COLOR_GRAY2RGB);
  }
  return true;
}

bool imageToDepth(const sensor_msgs::Image& msg, cv::Mat* depth_m, std::string* error) {
  if (msg.encoding == "16UC1" || msg.encoding == "mono16") {
    if (!checkLayout(msg, 2, error)) return false;
    const cv::Mat view(msg.height, msg.width, CV_16UC1, const_cast<uint8_t*>(msg.data.data()), msg.step);
    *depth_m = groundfusion::depthToMetres(view, 1000.0);
    return true;
  }
  if (msg.encoding == "32FC1") {
    if (!checkLayout(msg, 4, error)) return false;
    const cv::Mat view(msg.height, msg.width, CV_32FC1, const_cast<uint8_t*>(msg.data.data()), msg.step);
    *depth_m = groundfusion::depthToMetres(view, 1.0);
    return true;
  }
  *error = "depth encoding '" + msg.encoding + "' is not supported (expected 16UC1 in mm or 32FC1 in m)";
  return false;
}

bool cameraInfoToPinhole(const sensor_msgs::CameraInfo& msg, groundfusion::PinholeCamera* camera,
                         std::string* error) {
  groundfusion::PinholeCamera c;
  c.width = static_cast<int>(msg.width);
  c.height = static_cast<int>(msg.height);
  c.fx = msg.K[0];
  c.fy = msg.K[4];
  c.cx = msg.K[2];
  c.cy = msg.K[5];
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    *error = std::string("camera_info: ") + e.what();
    return false;
  }
  *camera = c;
  return true;
}

groundfusion::SE3 toSE3(const geometry_msgs::Transform& t) {
  const Eigen::Quaterniond q(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
  return groundfusion::SE3(q, Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z));
}

geometry_msgs::Transform toTransform(const groundfusion::SE3& T) {
  geometry_msgs::Transform t;
  t.translation.x = T.translation().x();
  t.translation.y = T.translation().y();
  t.translation.z = T.translation().z();
  const Eigen::Quaterniond q = T.quaternion();
  t.rotation.w = q.w();
  t.rotation.x = q.x();
  t.rotation.y = q.y();
  t.rotation.z = q.z();
  return t;
}

geometry_msgs::Pose toPose(const groundfusion::SE3& T) {
  const geometry_msgs::Transform t = toTransform(T);
  geometry_msgs::Pose p;
  p.position.x = t.translation.x;
  p.position.y = t.translation.y;
  p.position.z = t.translation.z;
  p.orientation = t.rotation;
  return p;
}

double yawOf(const geometry_msgs::Quaternion& q) {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}

}  // namespace groundfusion_ros
