// Frames from a Kinect v1 through libfreenect (its asynchronous API).
//
// open(): the camera subdevice only (no motor, LED or audio), the
// device_index-th Kinect or the one with the serial in SourceConfig::device;
// depth in FREENECT_DEPTH_REGISTERED (millimetres, resampled into the colour
// camera by libfreenect from the device's registration tables) or, without
// depth_registration, FREENECT_DEPTH_MM; colour as the raw Bayer mosaic
// (colour_format "bayer", debayered later with OpenCV) or libfreenect's RGB.
// Only 640x480 at 30 Hz is offered with registered depth; any other mode is
// kUnsupportedMode naming the supported one.
//
// A thread of the source's own runs freenect_process_events; the callbacks copy
// each image (libfreenect reuses its buffers) into a FramePairer, which grab()
// takes pairs from. The 32-bit, 60 MHz frame timestamps are unwrapped into
// microseconds. A libusb error while streaming (the camera unplugged) ends the
// stream with kDisconnected. The public calls are for one thread at a time.
#pragma once

#include <memory>

#include "groundfusion_camera/frame_source.h"

namespace groundfusion_camera {

class FreenectSource : public FrameSource {
 public:
  explicit FreenectSource(Clock clock = systemClockSeconds);
  ~FreenectSource() override;

  const char* backend() const override { return "freenect"; }
  SourceStatus open(const SourceConfig& config) override;
  SourceStatus grab(double timeout_s, RawFrame* frame) override;
  void close() override;
  bool isOpen() const override;
  DeviceInfo deviceInfo() const override;

  /// The Kinect v1's nominal colour focal length at 640 px (libfreenect has no
  /// field-of-view query); the registered depth shares it.
  static constexpr double kColourFocalPx = 525.0;
  /// The IR (unregistered depth) camera's.
  static constexpr double kDepthFocalPx = 580.0;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace groundfusion_camera
