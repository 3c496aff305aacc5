// The frame-source interface behind the camera nodelet, with its common
// configuration, status and device description. Implementations: OpenNI2Source
// (Asus Xtion / PrimeSense, .oni recordings), FreenectSource (Kinect v1) and
// SyntheticSource (tests, demos without a camera).
//
// A source is used from one thread (the nodelet's grab thread): open(), then
// grab() until it fails, then close(); open() again to retry. Every failure is
// a SourceStatus whose message names what failed ("no device found: ...",
// "device unplugged: ...", "mode 640x480@30 not supported: supported modes ...").
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "groundfusion_camera/raw_frame.h"

namespace groundfusion_camera {

enum class SourceError {
  kNone,
  kNoDevice,         // nothing to open (no device attached, unknown URI / serial, missing recording)
  kUnsupportedMode,  // the device cannot deliver the configured size, rate or format
  kDisconnected,     // the device went away while streaming
  kTimeout,          // no frame within the grab timeout (not an error by itself)
  kEndOfRecording,   // a recording played to its end
  kDriver,           // the driver library failed otherwise
  kInvalidConfig,    // the SourceConfig failed validate()
};
const char* toString(SourceError error);

struct SourceStatus {
  SourceError error = SourceError::kNone;
  std::string message;

  bool ok() const { return error == SourceError::kNone; }
  static SourceStatus Ok() { return {}; }
  static SourceStatus Fail(SourceError error, std::string message) { return {error, std::move(message)}; }
};

/// What to open and how. Each field says which backends read it.
struct SourceConfig {
  // openni2: a device URI, an .oni recording's path, or "" for the
  // device_index-th device found; freenect: a camera serial, or "" for the
  // device_index-th Kinect. synthetic: ignored.
  std::string device;
  int device_index = 0;
  // Image size (colour and depth alike) and frame rate.
  int width = 640;
  int height = 480;
  int fps = 30;
  // Depth resampled into the colour camera by the device (openni2: hardware
  // registration where supported; freenect: its registered-depth mode).
  bool depth_registration = true;
  // openni2: the device's depth / colour frame synchronisation where supported.
  bool frame_sync = true;
  // openni2: image mirroring (off: the scene as the camera sees it).
  bool mirror = false;
  // freenect: "bayer" (the raw mosaic, debayered on the host with OpenCV) or
  // "rgb" (libfreenect's own demosaicing).
  std::string colour_format = "bayer";
  // The largest colour-to-depth capture time difference paired into one frame,
  // seconds; 0: half the frame period.
  double max_pair_dt_s = 0.0;
  // .oni recordings: loop at the end; playback speed (1 = as recorded, 0 = as
  // fast as frames are read); whether its depth was registered when recorded
  // (a recording does not say).
  bool oni_loop = false;
  double oni_speed = 1.0;
  bool oni_depth_registered = false;

  /// Throws std::invalid_argument naming the field and its value.
  void validate() const;
  double framePeriodS() const { return 1.0 / fps; }
  double pairToleranceS() const { return max_pair_dt_s > 0.0 ? max_pair_dt_s : 0.5 / fps; }
  std::string modeString() const;  // "640x480@30"
};

/// What the opened device is and what could be applied.
struct DeviceInfo {
  std::string backend;  // "openni2", "freenect", "synthetic"
  std::string name;     // vendor and model, as the driver reports them
  std::string uri;      // the URI / path / serial opened
  bool is_recording = false;
  bool registration_supported = false;
  bool registered = false;  // depth frames will come registered to colour
  // Fields of view in radians; 0 = unknown (a nominal focal length is used).
  double colour_hfov_rad = 0.0, colour_vfov_rad = 0.0;
  double depth_hfov_rad = 0.0, depth_vfov_rad = 0.0;
  // Requests that could not be applied (mirroring, sync, registration), for the log.
  std::vector<std::string> notes;
};

class FrameSource {
 public:
  /// The host clock the sources stamp arrivals with, seconds.
  using Clock = std::function<double()>;

  virtual ~FrameSource() = default;
  /// "openni2", "freenect" or "synthetic".
  virtual const char* backend() const = 0;
  /// Opens the device and starts streaming. On failure nothing stays open.
  virtual SourceStatus open(const SourceConfig& config) = 0;
  /// Waits up to timeout_s for the next colour + depth pair. kTimeout when
  /// none came; kDisconnected / kDriver / kEndOfRecording end the stream (close()
  /// and open() again to retry).
  virtual SourceStatus grab(double timeout_s, RawFrame* frame) = 0;
  virtual void close() = 0;
  virtual bool isOpen() const = 0;
  /// Valid after a successful open().
  virtual DeviceInfo deviceInfo() const = 0;
};

/// std::chrono::system_clock in seconds (ROS wall time).
double systemClockSeconds();

}  // namespace groundfusion_camera
