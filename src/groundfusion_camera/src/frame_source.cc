#include "groundfusion_camera/frame_source.h"

#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace groundfusion_camera {

const char* toString(SourceError error) {
  switch (error) {
    case SourceError::kNone: return "ok";
    case SourceError::kNoDevice: return "no device";
    case SourceError::kUnsupportedMode: return "unsupported mode";
    case SourceError::kDisconnected: return "disconnected";
    case SourceError::kTimeout: return "timeout";
    case SourceError::kEndOfRecording: return "end of recording";
    case SourceError::kDriver: return "driver error";
    case SourceError::kInvalidConfig: return "invalid configuration";
  }
  return "unknown";
}

namespace {

template <typename T>
[[noreturn]] void bad(const char* field, const T& value, const std::string& why) {
  std::ostringstream os;
  os << field << " = " << value << " is invalid: " << why;
  throw std::invalid_argument(os.str());
}

}  // namespace

void SourceConfig::validate() const {
  if (device_index < 0) bad("device_index", device_index, "must be >= 0");
  if (width <= 0 || width > 4096) bad("width", width, "must be in 1..4096");
  if (height <= 0 || height > 4096) bad("height", height, "must be in 1..4096");
  if (fps <= 0 || fps > 240) bad("fps", fps, "must be in 1..240");
  if (colour_format != "bayer" && colour_format != "rgb") {
    bad("colour_format", "'" + colour_format + "'", "must be 'bayer' or 'rgb'");
  }
  if (!std::isfinite(max_pair_dt_s) || max_pair_dt_s < 0.0) bad("max_pair_dt_s", max_pair_dt_s, "must be >= 0");
  if (!std::isfinite(oni_speed) || oni_speed < 0.0) bad("oni_speed", oni_speed, "must be >= 0 (0: as fast as read)");
}

std::string SourceConfig::modeString() const {
  return std::to_string(width) + "x" + std::to_string(height) + "@" + std::to_string(fps);
}

double systemClockSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace groundfusion_camera
