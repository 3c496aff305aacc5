#include "groundfusion_camera/synthetic_source.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace groundfusion_camera {

namespace {

constexpr int kBarWidth = 40;
const cv::Vec3b kBars[6] = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {255, 255, 0}, {0, 255, 255}, {255, 0, 255}};

template <typename T>
[[noreturn]] void bad(const char* field, const T& value, const char* why) {
  std::ostringstream os;
  os << "synthetic_" << field << " = " << value << " is invalid: " << why;
  throw std::invalid_argument(os.str());
}

}  // namespace

void SyntheticConfig::validate() const {
  if (!std::isfinite(device_start_s) || device_start_s < 0.0) bad("device_start_s", device_start_s, "must be >= 0");
  if (!std::isfinite(clock_drift_ppm) || std::abs(clock_drift_ppm) > 1000.0) {
    bad("clock_drift_ppm", clock_drift_ppm, "must be within +-1000");
  }
  if (!std::isfinite(colour_delay_s) || std::abs(colour_delay_s) > 1.0) {
    bad("colour_delay_s", colour_delay_s, "must be within +-1 s");
  }
  if (!std::isfinite(latency_s) || latency_s < 0.0 || latency_s > 10.0) bad("latency_s", latency_s, "must be in 0..10");
  if (drop_every < 0 || drop_every == 1) bad("drop_every", drop_every, "must be 0 (none) or >= 2");
  if (fail_opens < 0) bad("fail_opens", fail_opens, "must be >= 0");
  if (disconnect_after_frames < 0) bad("disconnect_after_frames", disconnect_after_frames, "must be >= 0");
  if (!std::isfinite(hfov_rad) || hfov_rad < 0.0 || hfov_rad >= M_PI) bad("hfov_rad", hfov_rad, "must be in [0, pi)");
}

SyntheticSource::SyntheticSource(const SyntheticConfig& config, Clock clock)
    : config_(config), clock_(std::move(clock)) {
  config_.validate();
}

cv::Mat SyntheticSource::colourPattern(int64_t index, int width, int height) {
  cv::Mat rgb(height, width, CV_8UC3);
  for (int u = 0; u < width; ++u) {
    const int64_t x = u - index;  // the bars move right one pixel per frame
    const int64_t bar = ((x % (6 * kBarWidth)) + 6 * kBarWidth) % (6 * kBarWidth) / kBarWidth;
    const cv::Vec3b c = kBars[bar];
    for (int v = 0; v < height; ++v) rgb.at<cv::Vec3b>(v, u) = c;
  }
  return rgb;
}

cv::Mat SyntheticSource::depthPattern(int64_t index, int width, int height) {
  cv::Mat depth(height, width, CV_16UC1, cv::Scalar(2000));
  const int box = std::max(1, std::min(width, height) / 4);
  const int u0 = static_cast<int>(((index % width) + width) % width);
  const int v0 = (height - box) / 2;
  for (int v = v0; v < v0 + box; ++v) {
    for (int k = 0; k < box; ++k) depth.at<uint16_t>(v, (u0 + k) % width) = 1000;
  }
  depth.colRange(0, std::min(8, width)).setTo(0);
  return depth;
}

cv::Mat SyntheticSource::mosaicGrbg(const cv::Mat& rgb) {
  cv::Mat bayer(rgb.rows, rgb.cols, CV_8UC1);
  for (int v = 0; v < rgb.rows; ++v) {
    for (int u = 0; u < rgb.cols; ++u) {
      const cv::Vec3b& p = rgb.at<cv::Vec3b>(v, u);
      // G R / B G
      const int channel = (v % 2 == 0) ? (u % 2 == 0 ? 1 : 0) : (u % 2 == 0 ? 2 : 1);
      bayer.at<uint8_t>(v, u) = p[channel];
    }
  }
  return bayer;
}

SourceStatus SyntheticSource::open(const SourceConfig& config) {
  ++open_calls_;
  try {
    config.validate();
  } catch (const std::invalid_argument& e) {
    return SourceStatus::Fail(SourceError::kInvalidConfig, e.what());
  }
  if (open_calls_ <= config_.fail_opens) {
    return SourceStatus::Fail(SourceError::kNoDevice, "no device found: the synthetic source fails its first " +
                                                          std::to_string(config_.fail_opens) + " opens (attempt " +
                                                          std::to_string(open_calls_) + ")");
  }
  source_ = config;
  t0_ = clock_();
  next_k_ = 0;
  delivered_ = 0;
  open_ = true;
  return SourceStatus::Ok();
}

SourceStatus SyntheticSource::grab(double timeout_s, RawFrame* frame) {
  if (!open_) return SourceStatus::Fail(SourceError::kDriver, "the synthetic source is not open");
  if (config_.disconnect_after_frames > 0 && delivered_ >= config_.disconnect_after_frames) {
    open_ = false;
    return SourceStatus::Fail(SourceError::kDisconnected,
                              "device unplugged: the synthetic source disconnects after " +
                                  std::to_string(config_.disconnect_after_frames) + " frames");
  }
  int64_t k = next_k_;
  while (config_.drop_every > 0 && k % config_.drop_every == config_.drop_every - 1) ++k;  // lost on the way
  const double period = source_.framePeriodS();
  const double capture_host = t0_ + k * period;
  const double arrival = capture_host + config_.latency_s + std::max(0.0, config_.colour_delay_s);
  double host_time = arrival;
  if (config_.realtime) {
    const double now = clock_();
    if (arrival - now > timeout_s) {
      if (timeout_s > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(timeout_s));
      return SourceStatus::Fail(SourceError::kTimeout, "no frame within the timeout");
    }
    if (arrival > now) std::this_thread::sleep_for(std::chrono::duration<double>(arrival - now));
    host_time = std::max(arrival, clock_());
  }
  next_k_ = k + 1;
  ++delivered_;
  const double rate = 1.0 + config_.clock_drift_ppm * 1e-6;
  const double depth_device_s = config_.device_start_s + k * period * rate;
  frame->depth = depthPattern(k, source_.width, source_.height);
  const cv::Mat rgb = colourPattern(k, source_.width, source_.height);
  if (config_.bayer) {
    frame->colour = mosaicGrbg(rgb);
    frame->colour_format = ColourFormat::kBayerGrbg8;
  } else {
    frame->colour = rgb;
    frame->colour_format = ColourFormat::kRgb8;
  }
  frame->registered = config_.registered && source_.depth_registration;
  frame->depth_device_time_us = static_cast<int64_t>(std::llround(depth_device_s * 1e6));
  frame->colour_device_time_us =
      static_cast<int64_t>(std::llround((depth_device_s + config_.colour_delay_s * rate) * 1e6));
  frame->has_frame_index = config_.with_frame_index;
  frame->frame_index = config_.with_frame_index ? k + 1 : 0;
  frame->host_time_s = host_time;
  return SourceStatus::Ok();
}

DeviceInfo SyntheticSource::deviceInfo() const {
  DeviceInfo d;
  d.backend = "synthetic";
  d.name = "synthetic pattern";
  d.uri = "synthetic";
  d.registration_supported = config_.registered;
  d.registered = config_.registered && source_.depth_registration;
  d.colour_hfov_rad = d.depth_hfov_rad = config_.hfov_rad;
  return d;
}

}  // namespace groundfusion_camera
