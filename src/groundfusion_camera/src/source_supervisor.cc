#include "groundfusion_camera/source_supervisor.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace groundfusion_camera {

const char* toString(SupervisorState state) {
  switch (state) {
    case SupervisorState::kWaiting: return "waiting";
    case SupervisorState::kStreaming: return "streaming";
    case SupervisorState::kFinished: return "finished";
  }
  return "unknown";
}

const char* toString(StepEvent event) {
  switch (event) {
    case StepEvent::kFrame: return "frame";
    case StepEvent::kNoFrame: return "no frame";
    case StepEvent::kOpened: return "opened";
    case StepEvent::kOpenFailed: return "open failed";
    case StepEvent::kLost: return "lost";
    case StepEvent::kIdle: return "idle";
    case StepEvent::kFinished: return "finished";
  }
  return "unknown";
}

void SupervisorConfig::validate() const {
  auto bad = [](const char* field, double v, const char* why) {
    std::ostringstream os;
    os << field << " = " << v << " is invalid: " << why;
    throw std::invalid_argument(os.str());
  };
  if (!std::isfinite(retry_period_s) || retry_period_s <= 0.0) bad("retry_period_s", retry_period_s, "must be > 0");
  if (!std::isfinite(grab_timeout_s) || grab_timeout_s <= 0.0 || grab_timeout_s > 10.0) {
    bad("grab_timeout_s", grab_timeout_s, "must be in (0, 10]");
  }
  if (!std::isfinite(no_frame_timeout_s) || no_frame_timeout_s < grab_timeout_s) {
    bad("no_frame_timeout_s", no_frame_timeout_s, "must be >= grab_timeout_s");
  }
}

SourceSupervisor::SourceSupervisor(const SupervisorConfig& config, std::unique_ptr<FrameSource> source,
                                   const SourceConfig& source_config)
    : config_(config), source_(std::move(source)), source_config_(source_config) {
  config_.validate();
  if (!source_) throw std::invalid_argument("SourceSupervisor: no source");
}

SourceSupervisor::~SourceSupervisor() { stop(); }

void SourceSupervisor::stop() {
  if (source_ && source_->isOpen()) source_->close();
  if (state_ == SupervisorState::kStreaming) state_ = SupervisorState::kWaiting;
}

StepResult SourceSupervisor::fail(StepEvent event, SourceStatus status, double now_s) {
  if (source_->isOpen()) source_->close();
  last_failure_ = status;
  StepResult r;
  r.event = event;
  r.status = std::move(status);
  if (r.status.error == SourceError::kEndOfRecording) {
    state_ = SupervisorState::kFinished;
    r.event = StepEvent::kFinished;
    r.wait_s = config_.retry_period_s;
    return r;
  }
  state_ = SupervisorState::kWaiting;
  next_attempt_s_ = now_s + config_.retry_period_s;
  r.wait_s = config_.retry_period_s;
  return r;
}

StepResult SourceSupervisor::step(double now_s, RawFrame* frame) {
  StepResult r;
  switch (state_) {
    case SupervisorState::kFinished:
      r.event = StepEvent::kIdle;
      r.wait_s = config_.retry_period_s;
      return r;
    case SupervisorState::kWaiting: {
      if (now_s < next_attempt_s_) {
        r.event = StepEvent::kIdle;
        r.wait_s = next_attempt_s_ - now_s;
        return r;
      }
      ++attempts_;
      SourceStatus s = source_->open(source_config_);
      if (!s.ok()) return fail(StepEvent::kOpenFailed, std::move(s), now_s);
      ++opens_;
      state_ = SupervisorState::kStreaming;
      last_frame_s_ = now_s;
      r.event = StepEvent::kOpened;
      return r;
    }
    case SupervisorState::kStreaming: {
      SourceStatus s = source_->grab(config_.grab_timeout_s, frame);
      if (s.ok()) {
        ++frames_;
        last_frame_s_ = now_s;
        r.event = StepEvent::kFrame;
        return r;
      }
      if (s.error == SourceError::kTimeout) {
        if (now_s - last_frame_s_ >= config_.no_frame_timeout_s) {
          ++losses_;
          std::ostringstream os;
          os << "no frames for " << (now_s - last_frame_s_) << " s (device unplugged or stalled)";
          return fail(StepEvent::kLost, SourceStatus::Fail(SourceError::kTimeout, os.str()), now_s);
        }
        r.event = StepEvent::kNoFrame;
        return r;
      }
      if (s.error != SourceError::kEndOfRecording) ++losses_;
      return fail(StepEvent::kLost, std::move(s), now_s);
    }
  }
  return r;
}

}  // namespace groundfusion_camera
