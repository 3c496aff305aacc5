// Writes OpenNI2 recordings (.oni) without a device, for tests: uncompressed
// depth (DEPTH_1_MM) and colour (RGB888) streams in the record layout of
// OpenNI2's own recorder, plus the cropping and mirroring properties its file
// device needs to deliver frames (a recording of Debian's DummyDevice lacks
// the cropping property, and its playback delivers nothing).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace groundfusion_camera {
namespace testing {

// The file numbers its frames 1, 2, ... itself, as OpenNI2's recorder does (its
// player delivers no frame numbered beyond the count): a frame lost while
// recording shows as a gap in the timestamps only.
struct OniFrame {
  cv::Mat depth;  // CV_16UC1, mm
  cv::Mat rgb;    // CV_8UC3, RGB
  uint64_t timestamp_us = 0;  // increasing
};

/// Throws std::runtime_error when the file cannot be written or the frames
/// are not all of one size.
void writeOniFile(const std::string& path, int fps, const std::vector<OniFrame>& frames);

}  // namespace testing
}  // namespace groundfusion_camera
