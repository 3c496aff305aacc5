// Frames from OpenNI2 (libopenni2): an Asus Xtion / PrimeSense device through
// the PS1080 driver, a device by URI, or an .oni recording (the file device).
//
// open(): OpenNI2 is initialised once per source (kept until destruction, so
// retries do not reload the drivers); the device is the URI / path in
// SourceConfig::device or the device_index-th one listed. Both streams get the
// configured mode (depth DEPTH_1_MM, colour RGB888, width x height @ fps) or
// open() fails with kUnsupportedMode listing the sensor's modes; mirroring is
// set as configured; depth-to-colour registration and frame sync are enabled
// where the device supports them (DeviceInfo::notes says what was not). A
// recording's mode is its own: it must match the configured size.
//
// grab(): waits on both streams, pairs colour and depth by capture time
// (FramePairer), copies the pixels out (the driver reuses its buffers). An
// unplugged device (OpenNI2's disconnect event) gives kDisconnected; the end of
// a recording without oni_loop gives kEndOfRecording. Device times are the
// frames' microsecond timestamps; the frame index is the depth stream's (none
// for a recording, whose frame numbers are the recorder's: its lost frames show
// as timestamp gaps).
// One thread at a time.
#pragma once

#include <memory>

#include "groundfusion_camera/frame_source.h"

namespace groundfusion_camera {

class OpenNI2Source : public FrameSource {
 public:
  explicit OpenNI2Source(Clock clock = systemClockSeconds);
  ~OpenNI2Source() override;

  const char* backend() const override { return "openni2"; }
  SourceStatus open(const SourceConfig& config) override;
  SourceStatus grab(double timeout_s, RawFrame* frame) override;
  void close() override;
  bool isOpen() const override;
  DeviceInfo deviceInfo() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace groundfusion_camera
