#include "groundfusion_core/camera/undistorter.h"

#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "groundfusion_core/camera/rgbd_frame.h"

namespace groundfusion {

namespace {

// The coefficient count of a known model; 0 for an unknown one.
size_t coefficientCount(const std::string& model) {
  if (model == "plumb_bob") return 5;
  if (model == "rational_polynomial") return 8;
  return 0;
}

bool sameCamera(const PinholeCamera& a, const PinholeCamera& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy && a.cx == b.cx &&
         a.cy == b.cy;
}

}  // namespace

bool LensDistortion::isZero() const {
  for (double c : coefficients) {
    if (c != 0.0) return false;
  }
  return true;
}

void LensDistortion::validate() const {
  auto fail = [this](const std::string& what) {
    throw std::invalid_argument("lens distortion " + toString() + ": " + what);
  };
  if (model.empty()) {
    if (!isZero()) fail("non-zero coefficients but no distortion_model (expected plumb_bob or rational_polynomial)");
    return;
  }
  const size_t n = coefficientCount(model);
  if (n == 0) {
    fail("distortion_model '" + model + "' is not supported (expected plumb_bob or rational_polynomial)");
  }
  if (isZero()) return;  // no distortion, however many zeros
  if (coefficients.size() != n) {
    fail(std::to_string(coefficients.size()) + " coefficients, but " + model + " has " + std::to_string(n));
  }
  for (double c : coefficients) {
    if (!std::isfinite(c)) fail("a coefficient is not finite");
  }
}

std::string LensDistortion::toString() const {
  if (model.empty() && isZero()) return "none";
  std::string s = model.empty() ? "(no model)" : model;
  s += " [";
  for (size_t i = 0; i < coefficients.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.6g", coefficients[i]);
    s += (i ? ", " : "") + std::string(buf);
  }
  return s + "]";
}

Eigen::Vector2d distortPixel(const PinholeCamera& camera, const LensDistortion& d, const Eigen::Vector2d& pixel) {
  if (d.isZero()) return pixel;
  double k[8] = {0, 0, 0, 0, 0, 0, 0, 0};  // k1 k2 p1 p2 k3 k4 k5 k6
  for (size_t i = 0; i < d.coefficients.size() && i < 8; ++i) k[i] = d.coefficients[i];
  const double x = (pixel.x() - camera.cx) / camera.fx;
  const double y = (pixel.y() - camera.cy) / camera.fy;
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double radial = (1.0 + k[0] * r2 + k[1] * r4 + k[4] * r6) / (1.0 + k[5] * r2 + k[6] * r4 + k[7] * r6);
  const double xd = x * radial + 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x);
  const double yd = y * radial + k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y;
  return Eigen::Vector2d(camera.fx * xd + camera.cx, camera.fy * yd + camera.cy);
}

void Undistorter::setCalibration(const PinholeCamera& camera, const LensDistortion& distortion) {
  if (configured_ && sameCamera(camera, camera_) && distortion == distortion_) return;
  camera.validate();
  distortion.validate();
  camera_ = camera;
  distortion_ = distortion;
  configured_ = true;
  active_ = !distortion.isZero();
  map_x_.release();
  map_y_.release();
  map_fixed_.release();
  map_frac_.release();
  if (!active_) return;
  const cv::Matx33d K(camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0);
  // R = identity, the new camera = K: each rectified pixel's raw position.
  cv::initUndistortRectifyMap(K, distortion.coefficients, cv::noArray(), K, cv::Size(camera.width, camera.height),
                              CV_32FC1, map_x_, map_y_);
  cv::convertMaps(map_x_, map_y_, map_fixed_, map_frac_, CV_16SC2);
  ++table_builds_;
}

void Undistorter::checkSize(const cv::Mat& image, const char* what) const {
  if (!configured_) throw std::invalid_argument(std::string("Undistorter: ") + what + " before setCalibration()");
  if (image.cols != camera_.width || image.rows != camera_.height) {
    throw std::invalid_argument(std::string("Undistorter: ") + what + " is " + std::to_string(image.cols) + "x" +
                                std::to_string(image.rows) + ", the camera " + std::to_string(camera_.width) +
                                "x" + std::to_string(camera_.height));
  }
}

cv::Mat Undistorter::rectifyColour(const cv::Mat& image) const {
  checkSize(image, "colour image");
  if (!active_) return image;
  cv::Mat out;
  cv::remap(image, out, map_fixed_, map_frac_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

cv::Mat Undistorter::rectifyDepth(const cv::Mat& depth_m) const {
  checkSize(depth_m, "depth image");
  if (depth_m.type() != CV_32FC1) throw std::invalid_argument("Undistorter: depth must be CV_32FC1 (metres)");
  if (!active_) return depth_m;
  cv::Mat out;
  // Nearest: cv::remap rounds each float position to the nearest raw pixel.
  cv::remap(depth_m, out, map_x_, map_y_, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  sanitizeDepth(out);
  return out;
}

}  // namespace groundfusion
