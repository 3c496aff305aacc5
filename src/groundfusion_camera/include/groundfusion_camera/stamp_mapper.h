// Device clock -> host (ROS) time.
//
// TickUnwrapper turns a wrapping hardware counter (the Kinect v1's 32-bit,
// 60 MHz frame timestamp wraps every 71.6 s) into monotonic microseconds.
//
// StampMapper estimates the offset between the device clock and the host
// clock from (device capture time, host arrival time) pairs. An arrival is the
// capture plus a transport delay that is never negative and only sometimes
// large (USB scheduling, a busy host), so the offset is the smallest
// host-minus-device difference over a sliding window of window_s of device
// time (a lower envelope, robust to jitter and to stalls; the window follows a
// clock drift of tens of ppm within window_s x drift). A stamp is then
// device time + offset - fixed_latency_s: the capture time on the host clock,
// never later than the arrival.
//
// A device whose clock restarts (a reset, a replugged camera, a looping
// recording) resets the model: at once when the device time goes back (by
// more than 1 ms) or when a sample is more than reset_threshold_s earlier than
// the model (an arrival cannot precede its capture); after
// reset_confirm_samples samples in a row more than reset_threshold_s later
// than the model (one late sample is a host stall, mapped with the model).
// Not thread-safe.
#pragma once

#include <cstdint>
#include <deque>

namespace groundfusion_camera {

class TickUnwrapper {
 public:
  /// A counter of `bits` bits (1..63) counting ticks_per_s ticks a second.
  TickUnwrapper(int bits, int64_t ticks_per_s);
  /// Ticks since the first call, continued across wraps. A step back of less
  /// than half the counter's range is taken as an earlier time (colour and
  /// depth interleave), not as a wrap.
  int64_t unwrap(uint64_t raw);
  /// unwrap() in microseconds.
  int64_t toMicroseconds(uint64_t raw);
  int64_t wraps() const { return wraps_; }
  void reset() { started_ = false; }

 private:
  uint64_t mask_;
  uint64_t half_;
  int64_t ticks_per_s_;
  bool started_ = false;
  uint64_t last_raw_ = 0;
  int64_t acc_ = 0;
  int64_t wraps_ = 0;
};

struct StampMapperConfig {
  double window_s = 10.0;
  double reset_threshold_s = 0.5;
  int reset_confirm_samples = 3;
  double fixed_latency_s = 0.0;
  /// Throws std::invalid_argument naming the field (by its ROS parameter name).
  void validate() const;
};

class StampMapper {
 public:
  using Config = StampMapperConfig;

  explicit StampMapper(const Config& config = Config());

  /// Adds a sample and returns the host time of `device_time_us`.
  double update(int64_t device_time_us, double host_time_s);
  /// The host time of a device time under the current model (initialised() only).
  double map(int64_t device_time_us) const;
  bool initialised() const { return initialised_; }
  void reset();

  double offsetS() const { return offset_s_; }
  int resets() const { return resets_; }          // model restarts after the first sample
  int64_t lateSamples() const { return late_; }   // samples mapped with the model, not added
  int64_t samples() const { return samples_; }

 private:
  struct Sample {
    double device_s;
    double offset_s;  // host - device
  };
  void restart(const Sample& s);
  void add(const Sample& s);

  Config config_;
  bool initialised_ = false;
  std::deque<Sample> window_;  // increasing device time and offset: the minimum is at the front
  double offset_s_ = 0.0;
  double last_device_s_ = 0.0;
  int late_in_row_ = 0;
  int resets_ = 0;
  int64_t late_ = 0;
  int64_t samples_ = 0;
};

}  // namespace groundfusion_camera
