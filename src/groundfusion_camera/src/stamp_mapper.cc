#include "groundfusion_camera/stamp_mapper.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace groundfusion_camera {

namespace {
// Colour and depth of one frame may come a little out of order; more than this is a restart.
constexpr double kBackStepS = 1e-3;
}  // namespace

TickUnwrapper::TickUnwrapper(int bits, int64_t ticks_per_s) : ticks_per_s_(ticks_per_s) {
  if (bits < 1 || bits > 63) throw std::invalid_argument("TickUnwrapper: bits must be in 1..63");
  if (ticks_per_s <= 0) throw std::invalid_argument("TickUnwrapper: ticks_per_s must be > 0");
  mask_ = (uint64_t{1} << bits) - 1;
  half_ = uint64_t{1} << (bits - 1);
}

int64_t TickUnwrapper::unwrap(uint64_t raw) {
  raw &= mask_;
  if (!started_) {
    started_ = true;
    last_raw_ = raw;
    acc_ = static_cast<int64_t>(raw);
    return acc_;
  }
  const uint64_t forward = (raw - last_raw_) & mask_;
  if (forward < half_) {
    if (raw < last_raw_) ++wraps_;
    acc_ += static_cast<int64_t>(forward);
  } else {
    // A step back (an earlier image of the other stream), not a wrap.
    const uint64_t back = (last_raw_ - raw) & mask_;
    if (raw > last_raw_) --wraps_;
    acc_ -= static_cast<int64_t>(back);
  }
  last_raw_ = raw;
  return acc_;
}

int64_t TickUnwrapper::toMicroseconds(uint64_t raw) {
  const int64_t ticks = unwrap(raw);
  // Split to stay exact and clear of overflow for any run length.
  const int64_t whole_s = ticks / ticks_per_s_;
  const int64_t rest = ticks % ticks_per_s_;
  return whole_s * 1000000 + rest * 1000000 / ticks_per_s_;
}

void StampMapperConfig::validate() const {
  auto bad = [](const char* field, double v, const char* why) {
    std::ostringstream os;
    os << field << " = " << v << " is invalid: " << why;
    throw std::invalid_argument(os.str());
  };
  if (!std::isfinite(window_s) || window_s <= 0.0) bad("stamp_window_s", window_s, "must be > 0");
  if (!std::isfinite(reset_threshold_s) || reset_threshold_s <= 0.0) {
    bad("stamp_reset_threshold_s", reset_threshold_s, "must be > 0");
  }
  if (reset_confirm_samples < 1) bad("stamp_reset_confirm_samples", reset_confirm_samples, "must be >= 1");
  if (!std::isfinite(fixed_latency_s) || fixed_latency_s < 0.0 || fixed_latency_s >= reset_threshold_s) {
    bad("fixed_latency_s", fixed_latency_s, "must be >= 0 and below stamp_reset_threshold_s");
  }
}

StampMapper::StampMapper(const Config& config) : config_(config) { config_.validate(); }

void StampMapper::reset() {
  initialised_ = false;
  window_.clear();
  late_in_row_ = 0;
}

void StampMapper::restart(const Sample& s) {
  if (initialised_) ++resets_;
  last_device_s_ = s.device_s;
  initialised_ = true;
  window_.clear();
  late_in_row_ = 0;
  add(s);
}

void StampMapper::add(const Sample& s) {
  // Monotonic deque: drop the samples that can no longer be the minimum.
  while (!window_.empty() && window_.back().offset_s >= s.offset_s) window_.pop_back();
  window_.push_back(s);
  while (window_.front().device_s < s.device_s - config_.window_s) window_.pop_front();
  offset_s_ = window_.front().offset_s;
}

double StampMapper::update(int64_t device_time_us, double host_time_s) {
  ++samples_;
  const Sample s{device_time_us * 1e-6, host_time_s - device_time_us * 1e-6};
  if (!initialised_) {
    restart(s);
    last_device_s_ = s.device_s;
    return map(device_time_us);
  }
  const double residual = s.offset_s - offset_s_;
  if (s.device_s < last_device_s_ - kBackStepS) {
    // Device time went back: the device (or a looping recording) restarted.
    restart(s);
  } else if (residual < -config_.reset_threshold_s) {
    // Arrived before the model says it was captured: the device clock jumped ahead.
    restart(s);
  } else if (residual > config_.reset_threshold_s) {
    if (++late_in_row_ >= config_.reset_confirm_samples) {
      restart(s);  // the device clock went back (or stopped): a new model
    } else {
      ++late_;  // a host stall: the model still holds
    }
  } else {
    late_in_row_ = 0;
    add(s);
  }
  last_device_s_ = std::max(last_device_s_, s.device_s);
  return map(device_time_us);
}

double StampMapper::map(int64_t device_time_us) const {
  return device_time_us * 1e-6 + offset_s_ - config_.fixed_latency_s;
}

}  // namespace groundfusion_camera
