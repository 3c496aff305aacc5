#include "groundfusion_camera/openni2_source.h"

#include <OpenNI.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <mutex>
#include <sstream>
#include <thread>

#include "groundfusion_camera/frame_pairer.h"

namespace groundfusion_camera {

namespace {

std::string extendedError() {
  std::string e = openni::OpenNI::getExtendedError();
  // OpenNI2 indents with tabs and ends with newlines.
  e.erase(std::remove(e.begin(), e.end(), '\t'), e.end());
  std::replace(e.begin(), e.end(), '\n', ' ');
  while (!e.empty() && e.back() == ' ') e.pop_back();
  return e.empty() ? "no detail from OpenNI2" : e;
}

const char* formatName(openni::PixelFormat f) {
  switch (f) {
    case openni::PIXEL_FORMAT_DEPTH_1_MM: return "DEPTH_1_MM";
    case openni::PIXEL_FORMAT_DEPTH_100_UM: return "DEPTH_100_UM";
    case openni::PIXEL_FORMAT_SHIFT_9_2: return "SHIFT_9_2";
    case openni::PIXEL_FORMAT_SHIFT_9_3: return "SHIFT_9_3";
    case openni::PIXEL_FORMAT_RGB888: return "RGB888";
    case openni::PIXEL_FORMAT_YUV422: return "YUV422";
    case openni::PIXEL_FORMAT_GRAY8: return "GRAY8";
    case openni::PIXEL_FORMAT_GRAY16: return "GRAY16";
    case openni::PIXEL_FORMAT_JPEG: return "JPEG";
    case openni::PIXEL_FORMAT_YUYV: return "YUYV";
  }
  return "?";
}

std::string modeName(const openni::VideoMode& m) {
  return std::to_string(m.getResolutionX()) + "x" + std::to_string(m.getResolutionY()) + "@" +
         std::to_string(m.getFps()) + " " + formatName(m.getPixelFormat());
}

bool endsWithOni(const std::string& s) {
  if (s.size() < 4) return false;
  std::string tail = s.substr(s.size() - 4);
  std::transform(tail.begin(), tail.end(), tail.begin(), ::tolower);
  return tail == ".oni";
}

std::string listDevices(const openni::Array<openni::DeviceInfo>& list) {
  if (list.getSize() == 0) return "OpenNI2 lists no devices";
  std::ostringstream os;
  os << "OpenNI2 lists " << list.getSize() << " device(s):";
  for (int i = 0; i < list.getSize(); ++i) {
    os << (i ? "," : "") << " #" << i << " " << list[i].getUri() << " (" << list[i].getVendor() << " "
       << list[i].getName() << ")";
  }
  return os.str();
}

}  // namespace

struct OpenNI2Source::Impl : public openni::OpenNI::DeviceDisconnectedListener {
  explicit Impl(Clock c) : clock(std::move(c)) {}

  void onDeviceDisconnected(const openni::DeviceInfo* info) override {
    std::lock_guard<std::mutex> lock(mutex);
    if (info != nullptr && uri == info->getUri()) disconnected = true;
  }

  SourceStatus open(const SourceConfig& config);
  SourceStatus openStream(openni::VideoStream* stream, openni::SensorType type, openni::PixelFormat format,
                          const char* what);
  SourceStatus grab(double timeout_s, RawFrame* frame);
  void close();

  Clock clock;
  bool initialised = false;
  bool is_open = false;
  bool listening = false;
  SourceConfig config;
  DeviceInfo info;
  openni::Device device;
  openni::VideoStream depth, colour;
  FramePairer pairer;
  int recording_frames = 0;  // depth frames in a recording, 0 if unknown
  int depth_frames_read = 0;
  std::mutex mutex;  // uri, disconnected (the listener runs on OpenNI2's thread)
  std::string uri;
  bool disconnected = false;
};

SourceStatus OpenNI2Source::Impl::openStream(openni::VideoStream* stream, openni::SensorType type,
                                             openni::PixelFormat format, const char* what) {
  if (!device.hasSensor(type)) {
    return SourceStatus::Fail(SourceError::kUnsupportedMode, std::string("the device has no ") + what + " sensor");
  }
  if (stream->create(device, type) != openni::STATUS_OK) {
    return SourceStatus::Fail(SourceError::kDriver,
                              std::string("cannot create the ") + what + " stream: " + extendedError());
  }
  const openni::VideoMode current = stream->getVideoMode();
  if (info.is_recording) {
    // A recording's mode is its own.
    if (current.getResolutionX() != config.width || current.getResolutionY() != config.height) {
      return SourceStatus::Fail(SourceError::kUnsupportedMode,
                                std::string("mode ") + config.modeString() + " not in the recording: its " + what +
                                    " stream is " + modeName(current) + " (set width and height to match)");
    }
    return SourceStatus::Ok();
  }
  const openni::SensorInfo& sensor = stream->getSensorInfo();
  const openni::Array<openni::VideoMode>& modes = sensor.getSupportedVideoModes();
  const openni::VideoMode* match = nullptr;
  std::string supported;
  for (int i = 0; i < modes.getSize(); ++i) {
    const openni::VideoMode& m = modes[i];
    supported += (i ? ", " : "") + modeName(m);
    if (m.getResolutionX() == config.width && m.getResolutionY() == config.height && m.getFps() == config.fps &&
        m.getPixelFormat() == format && match == nullptr) {
      match = &m;
    }
  }
  if (match == nullptr) {
    return SourceStatus::Fail(SourceError::kUnsupportedMode,
                              "mode " + config.modeString() + " " + formatName(format) + " not supported by the " +
                                  what + " sensor: supported modes " + (supported.empty() ? "none" : supported));
  }
  const bool same = current.getResolutionX() == match->getResolutionX() &&
                    current.getResolutionY() == match->getResolutionY() && current.getFps() == match->getFps() &&
                    current.getPixelFormat() == match->getPixelFormat();
  // Some drivers refuse any mode change, even to the current mode.
  if (!same && stream->setVideoMode(*match) != openni::STATUS_OK) {
    return SourceStatus::Fail(SourceError::kUnsupportedMode, "mode " + modeName(*match) + " listed but refused by the " +
                                                                 what + " sensor: " + extendedError());
  }
  if (stream->isPropertySupported(openni::STREAM_PROPERTY_MIRRORING)) {
    if (stream->setMirroringEnabled(config.mirror) != openni::STATUS_OK) {
      info.notes.push_back(std::string(what) + " mirroring could not be set: " + extendedError());
    }
  } else {
    info.notes.push_back(std::string(what) + " mirroring cannot be set on this device (left as the driver has it)");
  }
  return SourceStatus::Ok();
}

SourceStatus OpenNI2Source::Impl::open(const SourceConfig& c) {
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    return SourceStatus::Fail(SourceError::kInvalidConfig, e.what());
  }
  config = c;
  info = DeviceInfo();
  info.backend = "openni2";
  if (!initialised) {
    if (openni::OpenNI::initialize() != openni::STATUS_OK) {
      return SourceStatus::Fail(SourceError::kDriver, "OpenNI2 could not be initialised: " + extendedError());
    }
    initialised = true;
  }
  std::string target = config.device;
  info.is_recording = endsWithOni(target);
  if (info.is_recording) {
    struct stat st;
    if (::stat(target.c_str(), &st) != 0) {
      return SourceStatus::Fail(SourceError::kNoDevice,
                                "no device found: the recording '" + target + "' does not exist");
    }
  } else if (target.empty()) {
    openni::Array<openni::DeviceInfo> list;
    openni::OpenNI::enumerateDevices(&list);
    if (list.getSize() == 0) {
      return SourceStatus::Fail(SourceError::kNoDevice,
                                "no device found: OpenNI2 lists no devices (its drivers reach the Asus Xtion and "
                                "PrimeSense cameras; a Kinect v1 needs backend freenect)");
    }
    if (config.device_index >= list.getSize()) {
      return SourceStatus::Fail(SourceError::kNoDevice, "no device found at device_index " +
                                                            std::to_string(config.device_index) + ": " +
                                                            listDevices(list));
    }
    target = list[config.device_index].getUri();
  }
  if (device.open(target.c_str()) != openni::STATUS_OK) {
    std::string why = extendedError();
    if (info.is_recording) {
      return SourceStatus::Fail(SourceError::kDriver, "cannot play the recording '" + target + "': " + why);
    }
    openni::Array<openni::DeviceInfo> list;
    openni::OpenNI::enumerateDevices(&list);
    return SourceStatus::Fail(SourceError::kNoDevice,
                              "no device found with URI '" + target + "' (" + why + "); " + listDevices(list));
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    uri = device.getDeviceInfo().getUri();
    disconnected = false;
  }
  info.uri = target;
  info.name = std::string(device.getDeviceInfo().getVendor()) + " " + device.getDeviceInfo().getName();
  SourceStatus s = openStream(&depth, openni::SENSOR_DEPTH, openni::PIXEL_FORMAT_DEPTH_1_MM, "depth");
  if (s.ok()) s = openStream(&colour, openni::SENSOR_COLOR, openni::PIXEL_FORMAT_RGB888, "colour");
  if (!s.ok()) {
    close();
    return s;
  }
  if (info.is_recording) {
    info.registration_supported = false;
    info.registered = config.oni_depth_registered;
    openni::PlaybackControl* playback = device.getPlaybackControl();
    if (playback != nullptr) {
      playback->setRepeatEnabled(config.oni_loop);
      playback->setSpeed(static_cast<float>(config.oni_speed));
      recording_frames = playback->getNumberOfFrames(depth);
    }
  } else {
    const openni::ImageRegistrationMode wanted =
        config.depth_registration ? openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR : openni::IMAGE_REGISTRATION_OFF;
    info.registration_supported = device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR);
    if (info.registration_supported) {
      if (device.setImageRegistrationMode(wanted) != openni::STATUS_OK) {
        info.notes.push_back("depth-to-colour registration could not be set: " + extendedError());
      }
      info.registered = device.getImageRegistrationMode() == openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR;
    } else if (config.depth_registration) {
      info.notes.push_back("the device has no depth-to-colour registration: depth comes unregistered");
    }
    if (config.frame_sync && device.setDepthColorSyncEnabled(true) != openni::STATUS_OK) {
      info.notes.push_back("depth / colour frame sync could not be enabled: " + extendedError());
    }
    recording_frames = 0;
  }
  info.depth_hfov_rad = depth.getHorizontalFieldOfView();
  info.depth_vfov_rad = depth.getVerticalFieldOfView();
  info.colour_hfov_rad = colour.getHorizontalFieldOfView();
  info.colour_vfov_rad = colour.getVerticalFieldOfView();
  if (openni::OpenNI::addDeviceDisconnectedListener(this) == openni::STATUS_OK) listening = true;
  if (depth.start() != openni::STATUS_OK || colour.start() != openni::STATUS_OK) {
    s = SourceStatus::Fail(SourceError::kDriver, "cannot start the streams: " + extendedError());
    close();
    return s;
  }
  pairer = FramePairer(config.pairToleranceS());
  depth_frames_read = 0;
  is_open = true;
  return SourceStatus::Ok();
}

SourceStatus OpenNI2Source::Impl::grab(double timeout_s, RawFrame* frame) {
  if (!is_open) return SourceStatus::Fail(SourceError::kDriver, "the OpenNI2 source is not open");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  openni::VideoStream* streams[2] = {&depth, &colour};
  while (true) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (disconnected) {
        return SourceStatus::Fail(SourceError::kDisconnected,
                                  "device unplugged: OpenNI2 reports " + uri + " disconnected");
      }
    }
    const double left_ms =
        std::chrono::duration<double, std::milli>(deadline - std::chrono::steady_clock::now()).count();
    if (left_ms <= 0.0) return SourceStatus::Fail(SourceError::kTimeout, "no frame within the timeout");
    // Short waits, so that a disconnect is noticed within 100 ms.
    int ready = -1;
    const openni::Status rc = openni::OpenNI::waitForAnyStream(streams, 2, &ready, std::min(100, int(left_ms) + 1));
    if (rc == openni::STATUS_TIME_OUT) {
      // A recording that delivered all its depth frames and went quiet has ended.
      if (info.is_recording && !config.oni_loop && recording_frames > 0 && depth_frames_read >= recording_frames) {
        return SourceStatus::Fail(SourceError::kEndOfRecording, "end of the recording " + info.uri + " (" +
                                                                    std::to_string(recording_frames) + " frames)");
      }
      continue;
    }
    if (rc != openni::STATUS_OK || ready < 0 || ready > 1) {
      return SourceStatus::Fail(SourceError::kDriver, "waiting for frames failed: " + extendedError());
    }
    openni::VideoFrameRef ref;
    if (streams[ready]->readFrame(&ref) != openni::STATUS_OK || !ref.isValid()) {
      return SourceStatus::Fail(SourceError::kDriver, "reading a frame failed: " + extendedError());
    }
    const double host = clock();
    const int w = ref.getWidth(), h = ref.getHeight();
    const int stride = ref.getStrideInBytes();
    const auto* data = static_cast<const uint8_t*>(ref.getData());
    if (ready == 0) {
      cv::Mat d(h, w, CV_16UC1);
      for (int v = 0; v < h; ++v) std::memcpy(d.ptr(v), data + v * stride, w * sizeof(uint16_t));
      // A recording numbers its frames itself (1, 2, ...): a frame lost while
      // recording shows in the timestamps only, so they count the losses.
      pairer.pushDepth(d, static_cast<int64_t>(ref.getTimestamp()), host, !info.is_recording, ref.getFrameIndex());
      ++depth_frames_read;
    } else {
      cv::Mat c(h, w, CV_8UC3);
      for (int v = 0; v < h; ++v) std::memcpy(c.ptr(v), data + v * stride, w * 3);
      pairer.pushColour(c, ColourFormat::kRgb8, static_cast<int64_t>(ref.getTimestamp()), host);
    }
    if (pairer.pop(frame)) {
      frame->registered = info.registered;
      return SourceStatus::Ok();
    }
  }
}

void OpenNI2Source::Impl::close() {
  is_open = false;
  if (listening) {
    openni::OpenNI::removeDeviceDisconnectedListener(this);
    listening = false;
  }
  const bool had_streams = depth.isValid() || colour.isValid();
  if (depth.isValid()) depth.stop();
  if (colour.isValid()) colour.stop();
  // Some drivers (Debian's DummyDevice among them) end their frame threads only
  // at the next frame; destroying the streams earlier frees what they still use.
  if (had_streams) std::this_thread::sleep_for(std::chrono::duration<double>(2.0 * config.framePeriodS() + 0.01));
  depth.destroy();
  colour.destroy();
  if (device.isValid()) device.close();
  pairer.clear();
}

OpenNI2Source::OpenNI2Source(Clock clock) : impl_(std::make_unique<Impl>(std::move(clock))) {}

OpenNI2Source::~OpenNI2Source() {
  impl_->close();
  if (impl_->initialised) openni::OpenNI::shutdown();
}

SourceStatus OpenNI2Source::open(const SourceConfig& config) {
  if (impl_->is_open) impl_->close();
  return impl_->open(config);
}

SourceStatus OpenNI2Source::grab(double timeout_s, RawFrame* frame) {
  SourceStatus s = impl_->grab(timeout_s, frame);
  if (!s.ok() && s.error != SourceError::kTimeout) impl_->close();
  return s;
}

void OpenNI2Source::close() { impl_->close(); }
bool OpenNI2Source::isOpen() const { return impl_->is_open; }
DeviceInfo OpenNI2Source::deviceInfo() const { return impl_->info; }

}  // namespace groundfusion_camera
