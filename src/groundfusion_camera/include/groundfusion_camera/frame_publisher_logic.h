// What the camera nodelet publishes for each RawFrame, decided without ROS:
//
//  - colour as rgb8 (CV_8UC3): copied, or debayered from the GRBG mosaic with
//    cv::cvtColor (bilinear or edge-aware);
//  - depth as 16UC1 millimetres, on depth_registered/ with the colour camera's
//    frame and camera_info when the frame is registered, else on depth/ with the
//    depth camera's (openni2_launch's convention);
//  - stamps: each image's device capture time mapped to the host clock by a
//    StampMapper (stamp_source "device"), or the arrival time ("host");
//    strictly increasing per image (a step back is clamped 1 us past the
//    previous stamp and counted);
//  - frames lost on the way: from the device's frame counter where it has one,
//    else from the depth capture times against the nominal rate;
//  - a frame of another size or pixel type than configured is rejected (the
//    caller skips it), with the reason.
// Images can be converted straight into the caller's memory (the messages'
// buffers): pass cv::Mat headers over it. Not thread-safe.
#pragma once

#include <cstdint>
#include <string>

#include "groundfusion_camera/camera_calibration.h"
#include "groundfusion_camera/frame_source.h"
#include "groundfusion_camera/raw_frame.h"
#include "groundfusion_camera/stamp_mapper.h"

namespace groundfusion_camera {

/// The camera's TF frames, openni2_launch's names by default.
struct CameraFrames {
  std::string link = "camera_link";
  std::string rgb = "camera_rgb_frame";
  std::string rgb_optical = "camera_rgb_optical_frame";
  std::string depth = "camera_depth_frame";
  std::string depth_optical = "camera_depth_optical_frame";
  /// Throws std::invalid_argument naming an empty or repeated frame.
  void validate() const;
};

struct PublisherConfig {
  int width = 640;  // the size every frame must have
  int height = 480;
  int fps = 30;     // nominal rate: lost frames without a frame counter
  std::string stamp_source = "device";  // "device" | "host"
  StampMapper::Config stamp;
  std::string debayer = "bilinear";  // "bilinear" | "edge_aware"
  CameraFrames frames;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// The two camera models: the colour camera's (also the registered depth's)
/// and the depth camera's, each from its YAML or the device's field of view.
struct CameraModels {
  CameraCalibration rgb;
  CameraCalibration depth;
  std::string rgb_source;    // the YAML's path, or "device field of view" / "nominal"
  std::string depth_source;
};

/// Reads the YAMLs ("" = none) or makes the models from `device`'s fields of
/// view. A YAML for another image size than width x height is refused:
/// std::invalid_argument naming the file and both sizes (ConfigError for a
/// malformed file).
CameraModels resolveCameraModels(const std::string& rgb_yaml, const std::string& depth_yaml,
                                 const DeviceInfo& device, int width, int height);

/// Where a frame's depth goes.
struct DepthOutput {
  const char* ns;        // "depth_registered" or "depth"
  std::string frame_id;  // rgb_optical or depth_optical
  const CameraCalibration* calibration;
};

struct FrameMeta {
  double rgb_stamp_s = 0.0;
  double depth_stamp_s = 0.0;
  bool depth_registered = false;
  int64_t dropped_before = 0;  // frames lost between the previous frame and this one
};

struct PublisherStats {
  int64_t frames = 0;    // accepted
  int64_t rejected = 0;  // malformed, skipped
  int64_t dropped = 0;   // lost before they reached us
  int64_t stamp_clamps = 0;
  int64_t index_restarts = 0;  // the frame counter went back (device restarted, recording looped)
  std::string last_rejection;
};

class FramePublisherLogic {
 public:
  explicit FramePublisherLogic(const PublisherConfig& config);

  /// false (and *why) when `raw` cannot be published: sizes, pixel types.
  bool check(const RawFrame& raw, std::string* why) const;
  /// check(), then the stamps and the lost-frame count; call once per frame.
  bool account(const RawFrame& raw, FrameMeta* meta, std::string* why);
  /// Colour as rgb8 into *rgb: written in place when *rgb already has the
  /// size and type (a header over a message buffer), else allocated.
  void convertColour(const RawFrame& raw, cv::Mat* rgb) const;
  /// Depth (16UC1, mm) into *depth, in place as convertColour.
  void convertDepth(const RawFrame& raw, cv::Mat* depth) const;
  DepthOutput depthOutput(bool registered, const CameraModels& models) const;

  const PublisherStats& stats() const { return stats_; }
  const StampMapper& stampMapper() const { return mapper_; }
  const PublisherConfig& config() const { return config_; }
  /// Forgets the previous frame (after a reconnect: the device's counter and
  /// clock start afresh), keeping the counts.
  void restart();

 private:
  double monotonic(double stamp, double* last);

  PublisherConfig config_;
  StampMapper mapper_;
  PublisherStats stats_;
  bool have_previous_ = false;
  int64_t last_index_ = 0;
  int64_t last_depth_device_us_ = 0;
  double last_rgb_stamp_ = -1e300, last_depth_stamp_ = -1e300;
};

}  // namespace groundfusion_camera
