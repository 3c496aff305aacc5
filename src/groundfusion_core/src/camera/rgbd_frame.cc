#include "groundfusion_core/camera/rgbd_frame.h"

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace groundfusion {

int RgbdFrame::validDepthCount() const {
  if (depth.empty()) return 0;
  return cv::countNonZero(depth > 0.0f);
}

void sanitizeDepth(cv::Mat& depth_m) {
  if (depth_m.type() != CV_32FC1) throw std::invalid_argument("sanitizeDepth: depth is not CV_32FC1");
  for (int y = 0; y < depth_m.rows; ++y) {
    float* d = depth_m.ptr<float>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      if (!(d[x] > 0.0f) || !std::isfinite(d[x])) d[x] = 0.0f;
    }
  }
}

cv::Mat depthToMetres(const cv::Mat& raw, double depth_scale) {
  if (raw.empty()) throw std::invalid_argument("depthToMetres: empty depth image");
  cv::Mat out;
  if (raw.type() == CV_16UC1) {
    if (!(depth_scale > 0.0) || !std::isfinite(depth_scale)) {
      throw std::invalid_argument("depthToMetres: depth_scale must be > 0, got " +
                                  std::to_string(depth_scale));
    }
    raw.convertTo(out, CV_32FC1, 1.0 / depth_scale);
  } else if (raw.type() == CV_32FC1) {
    out = raw.clone();
    sanitizeDepth(out);
  } else {
    throw std::invalid_argument("depthToMetres: unsupported depth type " + std::to_string(raw.type()) +
                                " (expected 16-bit unsigned or 32-bit float, one channel)");
  }
  return out;
}

cv::Mat rgbToIntensity(const cv::Mat& rgb) {
  if (rgb.type() != CV_8UC3) throw std::invalid_argument("rgbToIntensity: colour is not CV_8UC3");
  cv::Mat grey, out;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  grey.convertTo(out, CV_32FC1, 1.0 / 255.0);
  return out;
}

cv::Mat loadDepthPng(const std::string& path, double depth_scale) {
  const cv::Mat raw = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (raw.empty()) throw std::runtime_error(path + ": cannot read depth image (missing or corrupt)");
  if (raw.type() != CV_16UC1) {
    throw std::runtime_error(path + ": depth image is not 16-bit single channel (type " +
                             std::to_string(raw.type()) + ")");
  }
  return depthToMetres(raw, depth_scale);
}

cv::Mat loadRgb(const std::string& path) {
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::runtime_error(path + ": cannot read colour image (missing or corrupt)");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

RgbdFrame makeFrame(double timestamp_s, const cv::Mat& rgb, const cv::Mat& depth_m) {
  if (depth_m.type() != CV_32FC1) throw std::invalid_argument("makeFrame: depth is not CV_32FC1 metres");
  if (rgb.type() != CV_8UC3) throw std::invalid_argument("makeFrame: colour is not CV_8UC3 RGB");
  if (rgb.size() != depth_m.size()) {
    throw std::invalid_argument("makeFrame: colour is " + std::to_string(rgb.cols) + "x" +
                                std::to_string(rgb.rows) + " but depth is " +
                                std::to_string(depth_m.cols) + "x" + std::to_string(depth_m.rows));
  }
  RgbdFrame f;
  f.timestamp_s = timestamp_s;
  f.rgb = rgb;
  f.depth = depth_m.clone();
  sanitizeDepth(f.depth);
  f.intensity = rgbToIntensity(rgb);
  return f;
}

}  // namespace groundfusion
