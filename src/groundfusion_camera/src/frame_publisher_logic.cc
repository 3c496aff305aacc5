#include "groundfusion_camera/frame_publisher_logic.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <map>
#include <stdexcept>

namespace groundfusion_camera {

void CameraFrames::validate() const {
  const std::pair<const char*, const std::string*> all[] = {{"camera_link_frame", &link},
                                                            {"rgb_frame", &rgb},
                                                            {"rgb_optical_frame", &rgb_optical},
                                                            {"depth_frame", &depth},
                                                            {"depth_optical_frame", &depth_optical}};
  std::map<std::string, const char*> seen;  // frame -> the parameter naming it
  for (const auto& [name, value] : all) {
    if (value->empty()) throw std::invalid_argument(std::string(name) + " is invalid: empty");
    if (value->front() == '/') {
      throw std::invalid_argument(std::string(name) + " = '" + *value + "' is invalid: tf2 frames have no leading /");
    }
    const auto [it, fresh] = seen.emplace(*value, name);
    if (!fresh) {
      throw std::invalid_argument(std::string(name) + " = '" + *value + "' is invalid: " + it->second +
                                  " names the same frame");
    }
  }
}

void PublisherConfig::validate() const {
  if (width <= 0) throw std::invalid_argument("width = " + std::to_string(width) + " is invalid: must be > 0");
  if (height <= 0) throw std::invalid_argument("height = " + std::to_string(height) + " is invalid: must be > 0");
  if (fps <= 0) throw std::invalid_argument("fps = " + std::to_string(fps) + " is invalid: must be > 0");
  if (stamp_source != "device" && stamp_source != "host") {
    throw std::invalid_argument("stamp_source = '" + stamp_source + "' is invalid: must be device or host");
  }
  if (debayer != "bilinear" && debayer != "edge_aware") {
    throw std::invalid_argument("debayer = '" + debayer + "' is invalid: must be bilinear or edge_aware");
  }
  stamp.validate();
  frames.validate();
}

CameraModels resolveCameraModels(const std::string& rgb_yaml, const std::string& depth_yaml,
                                 const DeviceInfo& device, int width, int height) {
  CameraModels m;
  auto load = [&](const std::string& path, const char* param, CameraCalibration* out, std::string* source) {
    *out = readCameraCalibrationYaml(path);
    if (out->width != width || out->height != height) {
      throw std::invalid_argument(std::string(param) + " = '" + path + "' is invalid: it calibrates " +
                                  std::to_string(out->width) + "x" + std::to_string(out->height) +
                                  " images, the camera streams " + std::to_string(width) + "x" +
                                  std::to_string(height));
    }
    *source = path;
  };
  auto fromDevice = [&](double hfov, const char* name, CameraCalibration* out, std::string* source) {
    *out = calibrationFromFieldOfView(width, height, hfov, name);
    *source = hfov > 0.0 ? "the device's field of view" : "the nominal 525 px focal length (no field of view known)";
  };
  if (!rgb_yaml.empty()) {
    load(rgb_yaml, "rgb_calibration_file", &m.rgb, &m.rgb_source);
  } else {
    fromDevice(device.colour_hfov_rad, "rgb", &m.rgb, &m.rgb_source);
  }
  if (!depth_yaml.empty()) {
    load(depth_yaml, "depth_calibration_file", &m.depth, &m.depth_source);
  } else {
    fromDevice(device.depth_hfov_rad, "depth", &m.depth, &m.depth_source);
  }
  return m;
}

FramePublisherLogic::FramePublisherLogic(const PublisherConfig& config) : config_(config), mapper_(config.stamp) {
  config_.validate();
}

bool FramePublisherLogic::check(const RawFrame& raw, std::string* why) const {
  const int w = config_.width, h = config_.height;
  auto fail = [&](const std::string& s) {
    if (why != nullptr) *why = s;
    return false;
  };
  const int want_type = raw.colour_format == ColourFormat::kRgb8 ? CV_8UC3 : CV_8UC1;
  if (raw.colour.empty() || raw.colour.type() != want_type) {
    return fail(std::string("colour is not ") + toString(raw.colour_format) + " (" +
                (raw.colour.empty() ? "empty" : "OpenCV type " + std::to_string(raw.colour.type())) + ")");
  }
  if (raw.colour.cols != w || raw.colour.rows != h) {
    return fail("colour is " + std::to_string(raw.colour.cols) + "x" + std::to_string(raw.colour.rows) +
                ", the camera is configured for " + std::to_string(w) + "x" + std::to_string(h));
  }
  if (raw.colour_format == ColourFormat::kBayerGrbg8 && (w % 2 != 0 || h % 2 != 0)) {
    return fail("a Bayer mosaic needs an even width and height");
  }
  if (raw.depth.empty() || raw.depth.type() != CV_16UC1) return fail("depth is not 16UC1 millimetres");
  if (raw.depth.cols != w || raw.depth.rows != h) {
    return fail("depth is " + std::to_string(raw.depth.cols) + "x" + std::to_string(raw.depth.rows) +
                ", the camera is configured for " + std::to_string(w) + "x" + std::to_string(h));
  }
  return true;
}

double FramePublisherLogic::monotonic(double stamp, double* last) {
  if (stamp <= *last) {
    ++stats_.stamp_clamps;
    stamp = *last + 1e-6;
  }
  *last = stamp;
  return stamp;
}

bool FramePublisherLogic::account(const RawFrame& raw, FrameMeta* meta, std::string* why) {
  std::string reason;
  if (!check(raw, &reason)) {
    ++stats_.rejected;
    stats_.last_rejection = reason;
    if (why != nullptr) *why = reason;
    return false;
  }
  FrameMeta m;
  m.depth_registered = raw.registered;
  // Frames lost on the way.
  if (have_previous_) {
    if (raw.has_frame_index) {
      const int64_t step = raw.frame_index - last_index_;
      if (step > 1) {
        m.dropped_before = step - 1;
      } else if (step <= 0) {
        ++stats_.index_restarts;
      }
    } else {
      const double dt_s = (raw.depth_device_time_us - last_depth_device_us_) * 1e-6;
      const int64_t periods = std::llround(dt_s * config_.fps);
      if (periods > 1) m.dropped_before = periods - 1;
    }
  }
  have_previous_ = true;
  last_index_ = raw.frame_index;
  last_depth_device_us_ = raw.depth_device_time_us;
  stats_.dropped += m.dropped_before;
  // Stamps.
  double rgb_stamp = raw.host_time_s, depth_stamp = raw.host_time_s;
  if (config_.stamp_source == "device") {
    // The later capture arrived last: its sample bounds the offset best.
    const int64_t later = std::max(raw.colour_device_time_us, raw.depth_device_time_us);
    mapper_.update(later, raw.host_time_s);
    rgb_stamp = mapper_.map(raw.colour_device_time_us);
    depth_stamp = mapper_.map(raw.depth_device_time_us);
  }
  m.rgb_stamp_s = monotonic(rgb_stamp, &last_rgb_stamp_);
  m.depth_stamp_s = monotonic(depth_stamp, &last_depth_stamp_);
  ++stats_.frames;
  *meta = m;
  return true;
}

void FramePublisherLogic::convertColour(const RawFrame& raw, cv::Mat* rgb) const {
  if (raw.colour_format == ColourFormat::kRgb8) {
    raw.colour.copyTo(*rgb);
    return;
  }
  // OpenCV names a Bayer pattern by the second row's second and third pixels:
  // GRBG (G R / B G) is its "GB" (image_proc maps bayer_grbg8 the same way).
  const int code = config_.debayer == "edge_aware" ? cv::COLOR_BayerGB2RGB_EA : cv::COLOR_BayerGB2RGB;
  cv::cvtColor(raw.colour, *rgb, code);
}

void FramePublisherLogic::convertDepth(const RawFrame& raw, cv::Mat* depth) const { raw.depth.copyTo(*depth); }

DepthOutput FramePublisherLogic::depthOutput(bool registered, const CameraModels& models) const {
  if (registered) return {"depth_registered", config_.frames.rgb_optical, &models.rgb};
  return {"depth", config_.frames.depth_optical, &models.depth};
}

void FramePublisherLogic::restart() {
  have_previous_ = false;
  mapper_.reset();
}

}  // namespace groundfusion_camera
