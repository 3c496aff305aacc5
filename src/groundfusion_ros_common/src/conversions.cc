#include "groundfusion_ros_common/conversions.h"

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/image_encodings.h>

#include <cmath>
#include <stdexcept>

#include "groundfusion_core/camera/rgbd_frame.h"

namespace groundfusion_ros {

namespace enc = sensor_msgs::image_encodings;

namespace {
// What cv_bridge would refuse (with less helpful words) or read past the end
// of: named here, with the numbers.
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
  if (msg.data.size() != static_cast<size_t>(msg.step) * msg.height) {
    *error = "image data has " + std::to_string(msg.data.size()) + " bytes, expected step x height = " +
             std::to_string(static_cast<size_t>(msg.step) * msg.height);
    return false;
  }
  return true;
}

// The message's pixels as they are (no copy), through cv_bridge; false with
// *error on a cv_bridge error.
bool view(const sensor_msgs::Image& msg, cv::Mat* image, std::string* error) {
  try {
    *image = cv_bridge::toCvShare(msg, boost::shared_ptr<void const>())->image;
    return true;
  } catch (const cv_bridge::Exception& e) {
    *error = "'" + msg.encoding + "' image " + std::to_string(msg.width) + "x" + std::to_string(msg.height) +
             ": " + e.what();
    return false;
  }
}
}  // namespace

bool imageToRgb(const sensor_msgs::Image& msg, cv::Mat* rgb, std::string* error) {
  int channels = 0;
  if (msg.encoding == enc::RGB8 || msg.encoding == enc::BGR8) {
    channels = 3;
  } else if (msg.encoding == enc::MONO8) {
    channels = 1;
  } else {
    *error = "colour encoding '" + msg.encoding + "' is not supported (expected rgb8, bgr8 or mono8)";
    return false;
  }
  if (!checkLayout(msg, channels, error)) return false;
  try {
    // A copy converted to rgb8 (bgr8 swapped, mono8 expanded).
    *rgb = cv_bridge::toCvCopy(msg, enc::RGB8)->image;
  } catch (const cv_bridge::Exception& e) {
    *error = "colour '" + msg.encoding + "' image " + std::to_string(msg.width) + "x" + std::to_string(msg.height) +
             ": " + e.what();
    return false;
  } catch (const cv::Exception& e) {
    *error = "colour '" + msg.encoding + "' image: " + e.what();
    return false;
  }
  return true;
}

bool imageToDepth(const sensor_msgs::Image& msg, cv::Mat* depth_m, std::string* error) {
  double per_metre = 0.0;
  size_t bytes = 0;
  if (msg.encoding == enc::TYPE_16UC1 || msg.encoding == enc::MONO16) {
    per_metre = 1000.0;  // millimetres
    bytes = 2;
  } else if (msg.encoding == enc::TYPE_32FC1) {
    per_metre = 1.0;
    bytes = 4;
  } else {
    *error = "depth encoding '" + msg.encoding + "' is not supported (expected 16UC1 in mm or 32FC1 in m)";
    return false;
  }
  if (!checkLayout(msg, bytes, error)) return false;
  if (msg.is_bigendian) {
    // cv_bridge 1.16 (Debian 12) swaps the bytes but returns them as a
    // two-channel 8-bit image.
    *error = "big-endian images are not supported";
    return false;
  }
  cv::Mat raw;
  if (!view(msg, &raw, error)) return false;
  *depth_m = groundfusion::depthToMetres(raw, per_metre);  // a new image; NaN, inf, <= 0 become 0
  return true;
}

bool cameraInfoToPinhole(const sensor_msgs::CameraInfo& msg, groundfusion::PinholeCamera* camera,
                         groundfusion::LensDistortion* distortion, std::string* error) {
  groundfusion::PinholeCamera c;
  c.width = static_cast<int>(msg.width);
  c.height = static_cast<int>(msg.height);
  c.fx = msg.K[0];
  c.fy = msg.K[4];
  c.cx = msg.K[2];
  c.cy = msg.K[5];
  groundfusion::LensDistortion d{msg.distortion_model, msg.D};
  try {
    c.validate();
    d.validate();
  } catch (const std::invalid_argument& e) {
    *error = std::string("camera_info: ") + e.what();
    return false;
  }
  *camera = c;
  *distortion = d;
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
