// One registered RGB-D frame, in the image types of pinhole_camera.h.
//
// Depth is CV_32FC1 in metres with 0 for invalid (NaN, inf, negative and zero
// inputs all become 0); colour is CV_8UC3 in RGB order; intensity is CV_32FC1
// in [0, 1], computed from colour with the ITU-R BT.601 luma weights.
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace groundfusion {

struct RgbdFrame {
  double timestamp_s = 0.0;
  cv::Mat rgb;        // CV_8UC3, RGB order
  cv::Mat intensity;  // CV_32FC1, [0, 1]
  cv::Mat depth;      // CV_32FC1, metres, 0 = invalid

  int width() const { return depth.cols; }
  int height() const { return depth.rows; }
  /// Number of pixels with valid depth.
  int validDepthCount() const;
};

/// Converts raw depth to metres: 16-bit unsigned (value / depth_scale, 0
/// invalid) or 32-bit float already in metres. NaN, inf and values <= 0
/// become 0. Throws std::invalid_argument naming the type otherwise.
cv::Mat depthToMetres(const cv::Mat& raw, double depth_scale);

/// Sets every NaN / inf / negative pixel of a CV_32FC1 depth image to 0, in place.
void sanitizeDepth(cv::Mat& depth_m);

/// RGB (CV_8UC3) to intensity (CV_32FC1 in [0, 1]).
cv::Mat rgbToIntensity(const cv::Mat& rgb);

/// Loads a 16-bit depth PNG (metres = value / depth_scale). Throws
/// std::runtime_error naming the file if it is missing, unreadable or not 16-bit.
cv::Mat loadDepthPng(const std::string& path, double depth_scale);
/// Loads a colour image as RGB (CV_8UC3). Grey images are expanded to 3 channels.
cv::Mat loadRgb(const std::string& path);

/// Builds a frame from colour and depth, checking that their sizes agree.
/// Throws std::invalid_argument with both sizes if they do not.
RgbdFrame makeFrame(double timestamp_s, const cv::Mat& rgb, const cv::Mat& depth_m);

}  // namespace groundfusion
