#include "groundfusion_camera/freenect_source.h"

#include <libfreenect.h>
#include <sys/time.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "groundfusion_camera/frame_pairer.h"
#include "groundfusion_camera/stamp_mapper.h"

namespace groundfusion_camera {

namespace {

// The Kinect v1's frame timestamps: 32 bits at 60 MHz.
constexpr int kTimestampBits = 32;
constexpr int64_t kTimestampHz = 60000000;
constexpr int kLibusbErrorInterrupted = -10;

const char* kSupportedModes =
    "supported modes 640x480@30 (colour Bayer or RGB, depth registered or in millimetres; "
    "libfreenect registers depth at this size only)";

}  // namespace

struct FreenectSource::Impl {
  explicit Impl(Clock c) : clock(std::move(c)), unwrapper(kTimestampBits, kTimestampHz) {}

  SourceStatus open(const SourceConfig& config);
  SourceStatus grab(double timeout_s, RawFrame* frame);
  void close();
  void eventLoop();
  std::string lastLog() {
    std::lock_guard<std::mutex> lock(mutex);
    return log_message.empty() ? "" : " (libfreenect: " + log_message + ")";
  }

  static void onDepth(freenect_device* dev, void* data, uint32_t timestamp);
  static void onVideo(freenect_device* dev, void* data, uint32_t timestamp);
  static void onLog(freenect_context* ctx, freenect_loglevel level, const char* msg);

  Clock clock;
  SourceConfig config;
  DeviceInfo info;
  freenect_context* ctx = nullptr;
  freenect_device* dev = nullptr;
  bool depth_started = false, video_started = false;
  bool is_open = false;
  std::thread events;
  std::atomic<bool> running{false};

  std::mutex mutex;  // everything below: shared with the event thread
  std::condition_variable ready;
  FramePairer pairer;
  TickUnwrapper unwrapper;
  bool failed = false;
  std::string failure;
  std::string log_message;
};

namespace {

// libfreenect's log callback carries the context only; one context per source,
// so a small registry finds the source.
std::mutex g_registry_mutex;
std::vector<std::pair<freenect_context*, void*>> g_registry;  // the Impl of each context

}  // namespace

void FreenectSource::Impl::onLog(freenect_context* ctx, freenect_loglevel level, const char* msg) {
  if (level > FREENECT_LOG_WARNING || msg == nullptr) return;
  std::lock_guard<std::mutex> lock(g_registry_mutex);
  for (auto& [c, p] : g_registry) {
    if (c != ctx) continue;
    auto* impl = static_cast<Impl*>(p);
    std::lock_guard<std::mutex> l(impl->mutex);
    impl->log_message = msg;
    while (!impl->log_message.empty() && (impl->log_message.back() == '\n' || impl->log_message.back() == ' ')) {
      impl->log_message.pop_back();
    }
  }
}

void FreenectSource::Impl::onDepth(freenect_device* dev, void* data, uint32_t timestamp) {
  auto* self = static_cast<Impl*>(freenect_get_user(dev));
  const freenect_frame_mode mode = freenect_get_current_depth_mode(dev);
  cv::Mat depth(mode.height, mode.width, CV_16UC1);
  std::memcpy(depth.data, data, static_cast<size_t>(mode.width) * mode.height * sizeof(uint16_t));
  const double host = self->clock();
  std::lock_guard<std::mutex> lock(self->mutex);
  self->pairer.pushDepth(depth, self->unwrapper.toMicroseconds(timestamp), host);
  self->ready.notify_all();
}

void FreenectSource::Impl::onVideo(freenect_device* dev, void* data, uint32_t timestamp) {
  auto* self = static_cast<Impl*>(freenect_get_user(dev));
  const freenect_frame_mode mode = freenect_get_current_video_mode(dev);
  const bool bayer = mode.video_format == FREENECT_VIDEO_BAYER;
  cv::Mat colour(mode.height, mode.width, bayer ? CV_8UC1 : CV_8UC3);
  std::memcpy(colour.data, data, colour.total() * colour.elemSize());
  const double host = self->clock();
  std::lock_guard<std::mutex> lock(self->mutex);
  self->pairer.pushColour(colour, bayer ? ColourFormat::kBayerGrbg8 : ColourFormat::kRgb8,
                          self->unwrapper.toMicroseconds(timestamp), host);
  self->ready.notify_all();
}

void FreenectSource::Impl::eventLoop() {
  while (running) {
    timeval tv{0, 100000};
    const int rc = freenect_process_events_timeout(ctx, &tv);
    if (rc < 0 && rc != kLibusbErrorInterrupted) {
      std::lock_guard<std::mutex> lock(mutex);
      failed = true;
      failure = "device unplugged or USB failure: libfreenect's event loop failed (libusb error " +
                std::to_string(rc) + ")" + (log_message.empty() ? "" : " (libfreenect: " + log_message + ")");
      ready.notify_all();
      return;
    }
  }
}

SourceStatus FreenectSource::Impl::open(const SourceConfig& c) {
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    return SourceStatus::Fail(SourceError::kInvalidConfig, e.what());
  }
  config = c;
  info = DeviceInfo();
  info.backend = "freenect";
  info.name = "Microsoft Kinect v1 (libfreenect)";
  if (config.width != 640 || config.height != 480 || config.fps != 30) {
    return SourceStatus::Fail(SourceError::kUnsupportedMode,
                              "mode " + config.modeString() + " not supported by the Kinect v1: " + kSupportedModes);
  }
  if (freenect_init(&ctx, nullptr) < 0 || ctx == nullptr) {
    ctx = nullptr;
    return SourceStatus::Fail(SourceError::kDriver, "libfreenect could not be initialised (libusb unavailable?)");
  }
  {
    std::lock_guard<std::mutex> lock(g_registry_mutex);
    g_registry.emplace_back(ctx, static_cast<void*>(this));
  }
  freenect_set_log_level(ctx, FREENECT_LOG_WARNING);
  freenect_set_log_callback(ctx, &Impl::onLog);
  freenect_select_subdevices(ctx, FREENECT_DEVICE_CAMERA);
  const int n = freenect_num_devices(ctx);
  if (n < 0) {
    close();
    return SourceStatus::Fail(SourceError::kDriver, "libfreenect cannot list devices (libusb error " +
                                                        std::to_string(n) + ")");
  }
  if (n == 0) {
    close();
    return SourceStatus::Fail(SourceError::kNoDevice,
                              "no device found: libfreenect sees no Kinect v1 (check its USB cable and its "
                              "power supply; `lsusb` lists the camera as 045e:02ae)");
  }
  int rc = 0;
  if (!config.device.empty()) {
    rc = freenect_open_device_by_camera_serial(ctx, &dev, config.device.c_str());
    if (rc < 0) {
      dev = nullptr;
      const std::string why = lastLog();
      close();
      return SourceStatus::Fail(SourceError::kNoDevice, "no device found with serial '" + config.device + "': " +
                                                            std::to_string(n) + " Kinect(s) seen" + why);
    }
    info.uri = config.device;
  } else {
    if (config.device_index >= n) {
      close();
      return SourceStatus::Fail(SourceError::kNoDevice, "no device found at device_index " +
                                                            std::to_string(config.device_index) + ": libfreenect sees " +
                                                            std::to_string(n) + " Kinect(s)");
    }
    rc = freenect_open_device(ctx, &dev, config.device_index);
    if (rc < 0) {
      dev = nullptr;
      const std::string why = lastLog();
      close();
      return SourceStatus::Fail(SourceError::kDriver, "cannot open Kinect #" + std::to_string(config.device_index) +
                                                          " (error " + std::to_string(rc) +
                                                          "; permissions? a udev rule for 045e:02ae)" + why);
    }
    info.uri = "#" + std::to_string(config.device_index);
  }
  const bool bayer = config.colour_format == "bayer";
  const freenect_frame_mode video =
      freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM, bayer ? FREENECT_VIDEO_BAYER : FREENECT_VIDEO_RGB);
  const freenect_frame_mode depth = freenect_find_depth_mode(
      FREENECT_RESOLUTION_MEDIUM, config.depth_registration ? FREENECT_DEPTH_REGISTERED : FREENECT_DEPTH_MM);
  if (!video.is_valid || !depth.is_valid || freenect_set_video_mode(dev, video) < 0 ||
      freenect_set_depth_mode(dev, depth) < 0) {
    const std::string why = lastLog();
    close();
    return SourceStatus::Fail(SourceError::kUnsupportedMode, "mode " + config.modeString() + " (colour " +
                                                                 config.colour_format + ", depth " +
                                                                 (config.depth_registration ? "registered" : "mm") +
                                                                 ") refused by the Kinect: " + kSupportedModes + why);
  }
  info.registration_supported = true;
  info.registered = config.depth_registration;
  const double colour_hfov = 2.0 * std::atan(0.5 * config.width / kColourFocalPx);
  const double colour_vfov = 2.0 * std::atan(0.5 * config.height / kColourFocalPx);
  info.colour_hfov_rad = colour_hfov;
  info.colour_vfov_rad = colour_vfov;
  info.depth_hfov_rad = config.depth_registration ? colour_hfov : 2.0 * std::atan(0.5 * config.width / kDepthFocalPx);
  info.depth_vfov_rad =
      config.depth_registration ? colour_vfov : 2.0 * std::atan(0.5 * config.height / kDepthFocalPx);
  {
    std::lock_guard<std::mutex> lock(mutex);
    pairer = FramePairer(config.pairToleranceS());
    unwrapper.reset();
    failed = false;
    failure.clear();
  }
  freenect_set_user(dev, this);
  freenect_set_depth_callback(dev, &Impl::onDepth);
  freenect_set_video_callback(dev, &Impl::onVideo);
  depth_started = freenect_start_depth(dev) >= 0;
  video_started = freenect_start_video(dev) >= 0;
  if (!depth_started || !video_started) {
    const std::string why = lastLog();
    close();
    return SourceStatus::Fail(SourceError::kDriver, "cannot start the Kinect's streams" + why);
  }
  running = true;
  events = std::thread(&Impl::eventLoop, this);
  is_open = true;
  return SourceStatus::Ok();
}

SourceStatus FreenectSource::Impl::grab(double timeout_s, RawFrame* frame) {
  if (!is_open) return SourceStatus::Fail(SourceError::kDriver, "the freenect source is not open");
  std::unique_lock<std::mutex> lock(mutex);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (true) {
    if (failed) return SourceStatus::Fail(SourceError::kDisconnected, failure);
    if (pairer.pop(frame)) {
      frame->registered = info.registered;
      return SourceStatus::Ok();
    }
    if (ready.wait_until(lock, deadline) == std::cv_status::timeout) {
      if (failed) return SourceStatus::Fail(SourceError::kDisconnected, failure);
      if (pairer.pop(frame)) {
        frame->registered = info.registered;
        return SourceStatus::Ok();
      }
      return SourceStatus::Fail(SourceError::kTimeout, "no frame within the timeout");
    }
  }
}

void FreenectSource::Impl::close() {
  is_open = false;
  running = false;
  if (events.joinable()) events.join();
  if (dev != nullptr) {
    if (depth_started) freenect_stop_depth(dev);
    if (video_started) freenect_stop_video(dev);
    freenect_close_device(dev);
    dev = nullptr;
  }
  depth_started = video_started = false;
  if (ctx != nullptr) {
    freenect_shutdown(ctx);
    std::lock_guard<std::mutex> lock(g_registry_mutex);
    for (auto it = g_registry.begin(); it != g_registry.end(); ++it) {
      if (it->first == ctx) {
        g_registry.erase(it);
        break;
      }
    }
    ctx = nullptr;
  }
  std::lock_guard<std::mutex> lock(mutex);
  pairer.clear();
}

FreenectSource::FreenectSource(Clock clock) : impl_(std::make_unique<Impl>(std::move(clock))) {}
FreenectSource::~FreenectSource() { impl_->close(); }

SourceStatus FreenectSource::open(const SourceConfig& config) {
  if (impl_->is_open) impl_->close();
  return impl_->open(config);
}

SourceStatus FreenectSource::grab(double timeout_s, RawFrame* frame) {
  SourceStatus s = impl_->grab(timeout_s, frame);
  if (!s.ok() && s.error != SourceError::kTimeout) impl_->close();
  return s;
}

void FreenectSource::close() { impl_->close(); }
bool FreenectSource::isOpen() const { return impl_->is_open; }
DeviceInfo FreenectSource::deviceInfo() const { return impl_->info; }

}  // namespace groundfusion_camera
