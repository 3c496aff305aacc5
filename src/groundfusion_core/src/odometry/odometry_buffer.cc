#include "groundfusion_core/odometry/odometry_buffer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace groundfusion {

namespace {
std::string fmt(const char* f, double a, double b = 0.0, double c = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), f, a, b, c);
  return buf;
}
double wrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }
}  // namespace

void OdometryBufferConfig::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("OdometryBufferConfig: ") + name + " must be > 0, got " +
                                  std::to_string(v));
    }
  };
  positive(max_interpolation_gap_s, "max_interpolation_gap_s");
  if (!(max_extrapolation_s >= 0.0)) {
    throw std::invalid_argument("OdometryBufferConfig: max_extrapolation_s must be >= 0");
  }
  positive(max_speed_mps, "max_speed_mps");
  positive(max_yaw_rate_radps, "max_yaw_rate_radps");
  positive(time_jump_back_s, "time_jump_back_s");
  positive(buffer_length_s, "buffer_length_s");
  if (buffer_length_s < max_interpolation_gap_s) {
    throw std::invalid_argument(
        "OdometryBufferConfig: buffer_length_s must be >= max_interpolation_gap_s");
  }
}

const char* toString(OdometryEvent event) {
  switch (event) {
    case OdometryEvent::kNone: return "none";
    case OdometryEvent::kDuplicate: return "duplicate";
    case OdometryEvent::kOutOfOrder: return "out_of_order";
    case OdometryEvent::kTooOld: return "too_old";
    case OdometryEvent::kTimeJumpBack: return "time_jump_back";
    case OdometryEvent::kPoseJump: return "pose_jump";
    case OdometryEvent::kInvalid: return "invalid";
  }
  return "unknown";
}

const char* toString(OdometryQueryStatus status) {
  switch (status) {
    case OdometryQueryStatus::kOk: return "ok";
    case OdometryQueryStatus::kEmpty: return "empty";
    case OdometryQueryStatus::kBeforeStart: return "before_start";
    case OdometryQueryStatus::kGap: return "gap";
    case OdometryQueryStatus::kStale: return "stale";
    case OdometryQueryStatus::kAcrossJump: return "across_jump";
  }
  return "unknown";
}

OdometryBuffer::OdometryBuffer(const OdometryBufferConfig& config) : config_(config) {
  config_.validate();
}

double OdometryBuffer::newestTime() const { return samples_.empty() ? 0.0 : samples_.back().s.t; }
double OdometryBuffer::oldestTime() const { return samples_.empty() ? 0.0 : samples_.front().s.t; }

std::vector<OdometrySample> OdometryBuffer::samples() const {
  std::vector<OdometrySample> out;
  out.reserve(samples_.size());
  for (const Entry& e : samples_) out.push_back(e.s);
  return out;
}

void OdometryBuffer::clear() {
  samples_.clear();
  segment_ = 0;
  jump_count_ = 0;
}

OdometryInsertResult OdometryBuffer::insert(const OdometrySample& s) {
  OdometryInsertResult r;
  if (!std::isfinite(s.t) || !std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.yaw)) {
    r.event = OdometryEvent::kInvalid;
    r.message = fmt("odometry sample at t = %.6f has non-finite values: dropped", s.t);
    return r;
  }
  if (samples_.empty()) {
    samples_.push_back({s, segment_});
    return r;
  }
  const double newest = samples_.back().s.t;
  if (s.t < newest - config_.time_jump_back_s) {
    r.event = OdometryEvent::kTimeJumpBack;
    r.message = fmt("odometry time jumped back from %.6f to %.6f s: buffer cleared", newest, s.t);
    samples_.clear();
    ++segment_;
    samples_.push_back({s, segment_});
    return r;
  }
  if (s.t < samples_.front().s.t) {
    r.event = OdometryEvent::kTooOld;
    r.message = fmt("odometry sample at t = %.6f is older than the buffer (oldest %.6f): dropped",
                    s.t, samples_.front().s.t);
    return r;
  }
  // Position of the new sample (usually at the end).
  auto it = std::lower_bound(samples_.begin(), samples_.end(), s.t,
                             [](const Entry& e, double t) { return e.s.t < t; });
  if (it != samples_.end() && it->s.t == s.t) {
    r.event = OdometryEvent::kDuplicate;
    r.message = fmt("odometry sample at t = %.6f duplicates a stored stamp: ignored", s.t);
    return r;
  }
  const bool in_order = it == samples_.end();
  // Jump check against the previous sample in time.
  int segment = in_order ? segment_ : (it == samples_.begin() ? it->segment : std::prev(it)->segment);
  if (it != samples_.begin()) {
    const OdometrySample& p = std::prev(it)->s;
    const double dt = s.t - p.t;
    const double dist = std::hypot(s.x - p.x, s.y - p.y);
    const double dyaw = std::abs(wrapAngle(s.yaw - p.yaw));
    // A small absolute allowance so that jitter over tiny dt is not a jump.
    if (dist > config_.max_speed_mps * dt + 0.01 || dyaw > config_.max_yaw_rate_radps * dt + 0.02) {
      if (!in_order) {
        r.event = OdometryEvent::kTooOld;
        r.message = fmt("out-of-order odometry sample at t = %.6f jumps %.3f m from its neighbour: dropped",
                        s.t, dist);
        return r;
      }
      ++segment_;
      ++jump_count_;
      segment = segment_;
      r.event = OdometryEvent::kPoseJump;
      r.message = fmt("odometry jumped %.3f m / %.3f rad in %.3f s (beyond the speed limits): "
                      "a new odometry segment starts",
                      dist, dyaw, dt);
    }
  }
  if (!in_order && r.event == OdometryEvent::kNone) {
    r.event = OdometryEvent::kOutOfOrder;
    r.message = fmt("odometry sample at t = %.6f arrived after t = %.6f: inserted in order", s.t, newest);
  }
  samples_.insert(it, {s, segment});
  while (!samples_.empty() && samples_.front().s.t < samples_.back().s.t - config_.buffer_length_s) {
    samples_.pop_front();
  }
  return r;
}

OdometryQuery OdometryBuffer::poseAt(double t) const {
  OdometryQuery q;
  if (samples_.empty()) {
    q.status = OdometryQueryStatus::kEmpty;
    q.message = "no odometry received yet";
    return q;
  }
  const auto& back = samples_.back();
  if (t > back.s.t) {
    const double ahead = t - back.s.t;
    if (ahead > config_.max_extrapolation_s) {
      q.status = OdometryQueryStatus::kStale;
      q.message = fmt("odometry is stale: newest sample at %.6f s, %.3f s before the query", back.s.t,
                      ahead);
      return q;
    }
    if (samples_.size() >= 2) {
      const auto& prev = samples_[samples_.size() - 2];
      const double dt = back.s.t - prev.s.t;
      if (prev.segment == back.segment && dt > 0.0 && dt <= config_.max_interpolation_gap_s) {
        // Constant-velocity extrapolation on the manifold.
        q.status = OdometryQueryStatus::kOk;
        q.T_O_B = interpolate(prev.s.pose(), back.s.pose(), (t - prev.s.t) / dt);
        q.segment = back.segment;
        return q;
      }
    }
    q.status = OdometryQueryStatus::kOk;
    q.T_O_B = back.s.pose();
    q.segment = back.segment;
    return q;
  }
  auto it = std::lower_bound(samples_.begin(), samples_.end(), t,
                             [](const Entry& e, double tt) { return e.s.t < tt; });
  if (it->s.t == t) {
    q.status = OdometryQueryStatus::kOk;
    q.T_O_B = it->s.pose();
    q.segment = it->segment;
    return q;
  }
  if (it == samples_.begin()) {
    q.status = OdometryQueryStatus::kBeforeStart;
    q.message = fmt("query at %.6f s is before the oldest odometry sample (%.6f s)", t, it->s.t);
    return q;
  }
  const Entry& a = *std::prev(it);
  const Entry& b = *it;
  if (a.segment != b.segment) {
    q.status = OdometryQueryStatus::kAcrossJump;
    q.message = fmt("query at %.6f s falls across an odometry jump (between %.6f and %.6f s)", t, a.s.t,
                    b.s.t);
    return q;
  }
  if (b.s.t - a.s.t > config_.max_interpolation_gap_s) {
    q.status = OdometryQueryStatus::kGap;
    q.message = fmt("odometry gap of %.3f s around %.6f s", b.s.t - a.s.t, t);
    return q;
  }
  q.status = OdometryQueryStatus::kOk;
  q.T_O_B = interpolate(a.s.pose(), b.s.pose(), (t - a.s.t) / (b.s.t - a.s.t));
  q.segment = a.segment;
  return q;
}

}  // namespace groundfusion
