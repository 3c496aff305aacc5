// Keeps a FrameSource streaming: opens it, grabs from it, and when it fails
// (no device, an unsupported mode, an unplug, no frame for no_frame_timeout_s)
// closes it and tries again every retry_period_s. The caller drives it with
// step(now) from one thread (the nodelet's grab thread) and waits for the
// returned wait_s between steps; times are seconds on a monotonic clock the
// caller passes in (tests step a virtual one). A recording that ends is not
// reopened (kFinished).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "groundfusion_camera/frame_source.h"

namespace groundfusion_camera {

struct SupervisorConfig {
  double retry_period_s = 2.0;
  double grab_timeout_s = 0.5;
  double no_frame_timeout_s = 3.0;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

enum class SupervisorState { kWaiting, kStreaming, kFinished };
const char* toString(SupervisorState state);

enum class StepEvent {
  kFrame,       // *frame holds a new frame
  kNoFrame,     // streaming, nothing within grab_timeout_s
  kOpened,      // the source opened (attempt() = the attempt that did)
  kOpenFailed,  // an attempt failed: status() says why; retried in wait_s
  kLost,        // the stream ended (unplug, driver error, no frames): closed, retried in wait_s
  kIdle,        // waiting for the next attempt (or finished): nothing done
  kFinished,    // a recording ended: closed for good
};
const char* toString(StepEvent event);

struct StepResult {
  StepEvent event = StepEvent::kIdle;
  SourceStatus status;  // the failure, for kOpenFailed / kLost / kFinished
  double wait_s = 0.0;  // how long the caller may sleep before the next step
};

class SourceSupervisor {
 public:
  SourceSupervisor(const SupervisorConfig& config, std::unique_ptr<FrameSource> source,
                   const SourceConfig& source_config);
  ~SourceSupervisor();

  StepResult step(double now_s, RawFrame* frame);
  /// Closes the source; step() reopens it after a retry period.
  void stop();

  SupervisorState state() const { return state_; }
  int attempts() const { return attempts_; }        // open() calls
  int opens() const { return opens_; }              // successful ones
  int losses() const { return losses_; }            // streams ended by a failure
  int64_t frames() const { return frames_; }
  const SourceStatus& lastFailure() const { return last_failure_; }
  FrameSource& source() { return *source_; }
  const FrameSource& source() const { return *source_; }
  const SupervisorConfig& config() const { return config_; }

 private:
  StepResult fail(StepEvent event, SourceStatus status, double now_s);

  SupervisorConfig config_;
  std::unique_ptr<FrameSource> source_;
  SourceConfig source_config_;
  SupervisorState state_ = SupervisorState::kWaiting;
  double next_attempt_s_ = -1e300;  // the first step attempts at once
  double last_frame_s_ = 0.0;
  int attempts_ = 0;
  int opens_ = 0;
  int losses_ = 0;
  int64_t frames_ = 0;
  SourceStatus last_failure_;
};

}  // namespace groundfusion_camera
