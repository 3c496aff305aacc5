// A frame source without a camera: colour bars and a depth scene that move one
// pixel per frame, on a device clock of its own, with injectable faults (lost
// frames, failed opens, an unplug, clock offset and drift, Bayer output). For
// the tests and for running the nodelet without hardware.
//
// Frame k (k = 0, 1, ... since open) is captured at host time t0 + k / fps,
// where t0 is the clock's time at open(). Its device time is
// device_start_s + (k / fps) (1 + clock_drift_ppm 1e-6) for depth, plus
// colour_delay_s for colour, and it arrives latency_s after capture. With
// `realtime`, grab() waits on the clock until the frame has arrived; without
// it grab() returns at once and the host time is the computed arrival (a
// deterministic virtual clock). Not thread-safe.
#pragma once

#include <cstdint>

#include "groundfusion_camera/frame_source.h"

namespace groundfusion_camera {

struct SyntheticConfig {
  bool realtime = true;
  bool bayer = false;       // colour as a GRBG mosaic, as the Kinect v1's raw mode
  bool registered = true;   // depth flagged as registered to colour
  bool with_frame_index = true;
  double device_start_s = 1000.0;  // device clock at the first frame
  double clock_drift_ppm = 0.0;    // device clock rate error
  double colour_delay_s = 0.004;   // colour captured after depth (unsynchronised sensors)
  double latency_s = 0.02;         // capture to arrival
  int drop_every = 0;   // every drop_every-th frame is lost (its index skipped); 0: none
  int fail_opens = 0;   // the first fail_opens open() calls fail with "no device found"
  int disconnect_after_frames = 0;  // after this many frames grab() reports an unplug; 0: never
  double hfov_rad = 0.0;            // reported field of view; 0: unknown

  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

class SyntheticSource : public FrameSource {
 public:
  explicit SyntheticSource(const SyntheticConfig& config = SyntheticConfig(),
                           Clock clock = systemClockSeconds);

  const char* backend() const override { return "synthetic"; }
  SourceStatus open(const SourceConfig& config) override;
  SourceStatus grab(double timeout_s, RawFrame* frame) override;
  void close() override { open_ = false; }
  bool isOpen() const override { return open_; }
  DeviceInfo deviceInfo() const override;

  int openCalls() const { return open_calls_; }

  /// The pattern of frame `index`: RGB colour bars (6 saturated colours, 40 px
  /// wide, moving right one pixel per frame) and a depth scene (a wall at 2 m,
  /// a 1 m box moving with the bars, no reading in the 8 leftmost columns), mm.
  static cv::Mat colourPattern(int64_t index, int width, int height);
  static cv::Mat depthPattern(int64_t index, int width, int height);
  /// The GRBG mosaic of an RGB image (each pixel keeps the channel its filter passes).
  static cv::Mat mosaicGrbg(const cv::Mat& rgb);

 private:
  SyntheticConfig config_;
  Clock clock_;
  SourceConfig source_;
  bool open_ = false;
  int open_calls_ = 0;
  double t0_ = 0.0;
  int64_t next_k_ = 0;         // the next frame to capture
  int64_t delivered_ = 0;      // frames delivered since open
};

}  // namespace groundfusion_camera
