// One colour + depth pair as a FrameSource delivers it, before any conversion.
//
// Units: depth in millimetres (uint16, 0 = no reading), device times in
// microseconds on the device's own clock (unwrapped: monotonic while the device
// streams; it restarts when the device does), host time in seconds on the
// clock the source was given (ROS time in the nodelet).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>

namespace groundfusion_camera {

enum class ColourFormat {
  kRgb8,        // CV_8UC3, R G B byte order
  kBayerGrbg8,  // CV_8UC1 mosaic, row 0 = G R G R ..., row 1 = B G B G ... (the Kinect v1's)
};
const char* toString(ColourFormat format);

struct RawFrame {
  cv::Mat colour;
  ColourFormat colour_format = ColourFormat::kRgb8;
  cv::Mat depth;  // CV_16UC1, mm
  // Depth resampled into the colour camera (by the device or the driver):
  // pixel (u, v) of both images sees the same point.
  bool registered = false;
  int64_t colour_device_time_us = 0;
  int64_t depth_device_time_us = 0;
  // The device's depth frame counter, when it has one (consecutive frames
  // differ by one; a larger step means frames were lost on the way).
  bool has_frame_index = false;
  int64_t frame_index = 0;
  // When the later of the two images reached the host.
  double host_time_s = 0.0;
};

}  // namespace groundfusion_camera
