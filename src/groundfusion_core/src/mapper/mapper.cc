#include "groundfusion_core/mapper/mapper.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace groundfusion {

namespace {

std::string stamp(double t) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6f", t);
  return buf;
}

MapperEvent event(MapperEvent::Level level, const std::string& text, bool throttle = false) {
  MapperEvent e;
  e.level = level;
  e.text = text;
  e.throttle = throttle;
  return e;
}

}  // namespace

const char* toString(MapperFrameStatus status) {
  switch (status) {
    case MapperFrameStatus::kProcessed: return "processed";
    case MapperFrameStatus::kWaitingForOdometry: return "waiting_for_odometry";
    case MapperFrameStatus::kRejected: return "rejected";
  }
  return "unknown";
}

void SchedulingConfig::validate() const {
  auto fail = [](const std::string& w) { throw std::invalid_argument("SchedulingConfig: " + w); };
  if (!std::isfinite(track_only_backlog_s)) fail("track_only_backlog_s must be finite (<= 0 disables)");
  if (max_track_only_frames < 1) fail("max_track_only_frames must be >= 1");
  if (max_queued_frames < 1 || max_queued_frames > 30) fail("max_queued_frames must be in [1, 30]");
}

void MapperConfig::validate() const {
  system.validate();
  keyframes.validate();
  scheduling.validate();
  exports.validate();
  if (!(odometry_startup_wait_s >= 0.0) || !std::isfinite(odometry_startup_wait_s)) {
    throw std::invalid_argument("MapperConfig: odometry_startup_wait_s must be >= 0");
  }
  if (!(time_reset_back_s > 0.0) || !std::isfinite(time_reset_back_s)) {
    throw std::invalid_argument("MapperConfig: time_reset_back_s must be > 0");
  }
  if (!(max_future_s > 0.0) || !std::isfinite(max_future_s)) {
    throw std::invalid_argument("MapperConfig: max_future_s must be > 0");
  }
  if (time_reset_confirm_frames < 1) {
    throw std::invalid_argument("MapperConfig: time_reset_confirm_frames must be >= 1, got " +
                                std::to_string(time_reset_confirm_frames));
  }
}

Mapper::Mapper(const MapperConfig& config) : config_(config), keyframes_(config.keyframes) {
  config_.validate();
}

void Mapper::setExtrinsic(const SE3& T_B_C, bool known) {
  if (system_) return;  // fixed for the running map
  T_B_C_ = T_B_C;
  has_extrinsic_ = true;
  extrinsic_known_ = known;
}

OdometryInsertResult Mapper::addOdometry(const OdometrySample& sample) {
  if (system_ && has_last_stamp_ && sample.t < last_stamp_s_ - config_.time_reset_back_s) {
    // Not for the running map (whose buffer would clear itself on it): kept
    // for the next one, should time have restarted.
    if (!stale_odometry_.empty() && sample.t <= stale_odometry_.back().t) stale_odometry_.clear();
    stale_odometry_.push_back(sample);
    while (stale_odometry_.front().t < sample.t - config_.system.odometry.buffer_length_s) {
      stale_odometry_.pop_front();
    }
    OdometryInsertResult r;
    r.message = "odometry sample at " + stamp(sample.t) + " is before the last processed frame (" +
                stamp(last_stamp_s_) + "): kept aside";
    return r;
  }
  if (system_) return system_->addOdometry(sample);
  // Before the map starts: kept (as long as the buffer would keep them) and
  // handed to the system when it starts; checked then.
  OdometryInsertResult r;
  if (!early_odometry_.empty() && sample.t < early_odometry_.back().t - config_.system.odometry.time_jump_back_s) {
    early_odometry_.clear();
  }
  early_odometry_.push_back(sample);
  while (early_odometry_.front().t < sample.t - config_.system.odometry.buffer_length_s) {
    early_odometry_.pop_front();
  }
  return r;
}

void Mapper::reset() {
  if (system_) {
    failures_base_ += system_->stats().failures;
    recoveries_base_ += system_->stats().recoveries;
    // The odometry received so far serves the next map's first frame (after
    // time went back, the buffer holds only the new time line: it clears
    // itself on a jump back).
    const std::vector<OdometrySample> kept = system_->odometry().samples();
    early_odometry_.assign(kept.begin(), kept.end());
  }
  system_.reset();
  keyframes_.clear();
  last_stamp_s_ = 0.0;
  has_last_stamp_ = false;
  odometry_wait_start_s_ = -1.0;
  track_only_run_ = 0;
  logged_state_ = TrackingState::kInitializing;
  ++stats_.map_resets;
}

void Mapper::setFusionConfig(const FusionConfig& fusion) {
  fusion.validate();
  if (system_) system_->setFusionConfig(fusion);
  config_.system.fusion = fusion;
}

bool Mapper::shouldUpdateMap(double backlog_s) const {
  const SchedulingConfig& s = config_.scheduling;
  return s.track_only_backlog_s <= 0.0 || backlog_s <= s.track_only_backlog_s ||
         track_only_run_ >= s.max_track_only_frames;
}

bool Mapper::checkInput(const MapperInput& in, MapperFrameResult* result) {
  if (!std::isfinite(in.frame.timestamp_s)) {
    reject("image stamp " + stamp(in.frame.timestamp_s) + " is not a finite time", result);
    return false;
  }
  try {
    in.camera.validate();
  } catch (const std::invalid_argument& e) {
    reject(std::string("camera: ") + e.what(), result);
    return false;
  }
  if (!system_) return true;  // the rest is checked against the running map's camera
  if (in.camera.width != camera_.width || in.camera.height != camera_.height) {
    reject("the camera changed size from " + camera_.toString() + " to " + in.camera.toString(), result);
    return false;
  }
  if (in.camera_frame != camera_frame_) {
    reject("the images' frame changed from '" + camera_frame_ + "' to '" + in.camera_frame + "'", result);
    return false;
  }
  const auto differs = [](double a, double b) { return std::abs(a - b) > 1e-6 * std::max(1.0, std::abs(b)); };
  if (differs(in.camera.fx, camera_.fx) || differs(in.camera.fy, camera_.fy) || differs(in.camera.cx, camera_.cx) ||
      differs(in.camera.cy, camera_.cy)) {
    reject("the camera's intrinsics changed from " + camera_.toString() + " to " + in.camera.toString() +
               " (a running map keeps its camera; reset to change it)",
           result);
    return false;
  }
  std::string why;
  if (system_->frontEnd().checkImages(in.frame, &why) != FrameStatus::kOk) {
    reject(why, result);
    return false;
  }
  return true;
}

bool Mapper::checkTime(const MapperInput& in, MapperFrameResult* result) {
  const double t = in.frame.timestamp_s;
  if (std::isfinite(in.clock_s) && t > in.clock_s + config_.max_future_s) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.3f", t - in.clock_s);
    reject("image stamp " + stamp(t) + " is " + buf + " s after the clock (" + stamp(in.clock_s) +
               "): a frame from the future, dropped",
           result);
    return false;
  }
  if (!has_last_stamp_) return true;
  const double back_s = last_stamp_s_ - t;
  if (back_s <= config_.time_reset_back_s) {
    stale_run_ = 0;
    if (t > last_stamp_s_) return true;
    reject("image stamp " + stamp(t) + " is not after the last processed " + stamp(last_stamp_s_) +
               " (time going backwards)",
           result);
    return false;
  }
  // A candidate for time restarting: one message is not enough to drop a map.
  const bool clock_back = std::isfinite(in.clock_s) && in.clock_s < last_stamp_s_ - config_.time_reset_back_s;
  stale_run_ = stale_run_ > 0 && t > stale_last_s_ ? stale_run_ + 1 : 1;
  stale_last_s_ = t;
  const int n = config_.time_reset_confirm_frames;
  if (!clock_back && stale_run_ < n) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.3f", back_s);
    reject("image stamp " + stamp(t) + " is " + buf + " s before the last processed " + stamp(last_stamp_s_) +
               " (time going backwards): a stale frame, dropped; the map is reset only if the clock goes back "
               "too or " + std::to_string(n) + " such frames come in a row",
           result);
    return false;
  }
  const std::string why = "time went backwards from " + stamp(last_stamp_s_) + " to " + stamp(t) + " (" +
                          (clock_back ? std::string("the clock too") : std::to_string(n) + " frames in a row") +
                          "; e.g. a looping rosbag or a restarted simulator)";
  if (before_time_reset_) before_time_reset_(*this, why);
  const std::deque<OdometrySample> next = std::move(stale_odometry_);
  reset();
  early_odometry_.assign(next.begin(), next.end());  // the new time line's odometry
  stale_odometry_.clear();
  stale_run_ = 0;
  T_map_odom_ = SE3();  // a new session: the odometry restarts with the bag
  result->map_reset = true;
  result->events.push_back(event(MapperEvent::Level::kError, why + ": map reset"));
  return true;
}

void Mapper::reject(const std::string& why, MapperFrameResult* result) {
  ++stats_.frames_rejected;
  result->status = MapperFrameStatus::kRejected;
  result->problem = why;
}

bool Mapper::startSystem(const MapperInput& in, MapperFrameResult* result) {
  if (system_) return true;
  if (!has_extrinsic_) {
    reject("no camera extrinsic (camera-to-base transform) to start the map with", result);
    return false;
  }
  SlamSystemConfig c = config_.system;
  c.front_end.camera = in.camera;
  try {
    system_ = std::make_unique<SlamSystem>(c, T_B_C_);
  } catch (const std::exception& e) {
    reject(std::string("cannot start the SLAM system: ") + e.what(), result);
    return false;
  }
  for (const OdometrySample& s : early_odometry_) system_->addOdometry(s);
  early_odometry_.clear();
  camera_ = in.camera;
  camera_frame_ = in.camera_frame;
  map_level_ = extrinsic_known_;
  result->events.push_back(event(MapperEvent::Level::kInfo,
                                 "SLAM started: camera " + in.camera.toString() +
                                     (in.camera_frame.empty() ? "" : " in frame " + in.camera_frame) +
                                     ", fusion mode " + toString(c.fusion.mode)));
  return true;
}

bool Mapper::checkOdometry(const MapperInput& in, const OdometryQuery& q, MapperFrameResult* result) {
  if (q.ok() || config_.system.fusion.mode == FusionMode::kVisual) return true;
  const std::string why = std::string("no odometry at the image stamp (") + toString(q.status) + "): " + q.message +
                          (in.odometry_problem.empty() ? "" : "; " + in.odometry_problem);
  const double t = in.frame.timestamp_s;
  if (!has_last_stamp_ && config_.require_odometry) {
    // Start-up: the camera often streams before the base's first odometry.
    if (odometry_wait_start_s_ < 0.0) odometry_wait_start_s_ = t;
    if (t - odometry_wait_start_s_ <= config_.odometry_startup_wait_s) {
      ++stats_.frames_waiting_for_odometry;
      result->status = MapperFrameStatus::kWaitingForOdometry;
      result->problem = "waiting for odometry before the first frame: " + why;
      result->events.push_back(event(MapperEvent::Level::kWarning, result->problem, true));
      return false;
    }
  }
  if (config_.require_odometry) {
    reject(why, result);
    return false;
  }
  return true;  // tracked visually; the SlamSystem says so in its events
}

void Mapper::reportSystemEvents(const SlamFrameResult& r, MapperFrameResult* result) {
  // A change of tracking state (lost, re-acquired) is always told; the events
  // of other frames (odometry unavailable, every frame while it lasts) are
  // throttled. One throttled channel for both would swallow a re-acquisition
  // that comes soon after the failure.
  const bool changed = r.state != logged_state_;
  for (const std::string& e : r.events) {
    const bool good = changed && r.state == TrackingState::kTracking;
    result->events.push_back(event(good ? MapperEvent::Level::kInfo : MapperEvent::Level::kWarning, e, !changed));
  }
  logged_state_ = r.state;
}

MapperFrameResult Mapper::process(const MapperInput& in) {
  MapperFrameResult result;
  ++stats_.frames_in;
  const double t = in.frame.timestamp_s;
  if (!checkInput(in, &result) || !checkTime(in, &result)) return result;
  const bool first = !system_ || !has_last_stamp_;
  if (!startSystem(in, &result)) return result;
  const OdometryQuery q = system_->odometry().poseAt(t);
  if (!checkOdometry(in, q, &result)) return result;
  result.odometry_at_frame = q.ok();
  if (q.ok()) result.T_O_B = q.T_O_B;
  if (first) {
    // A new map continues from the current map -> odom correction (identity at the start).
    T_map_W_ = T_map_odom_ * (q.ok() ? q.T_O_B : SE3()) * T_B_C_;
    result.map_started = true;
  }

  const SlamFrameResult r = system_->processFrame(in.frame, in.update_map);
  if (r.front_end.rejected()) {
    result.slam = r;
    reject(r.front_end.message, &result);
    // What the system noticed meanwhile (a blind camera: a lift starts); the
    // rejection itself is told by reject().
    for (const std::string& e : r.events) {
      if (e.rfind("frame rejected", 0) != 0) result.events.push_back(event(MapperEvent::Level::kWarning, e));
    }
    return result;
  }
  result.status = MapperFrameStatus::kProcessed;
  result.slam = r;
  reportSystemEvents(r, &result);
  ++stats_.frames_processed;
  if (in.update_map || first) {
    track_only_run_ = 0;
  } else {
    ++track_only_run_;
    ++stats_.frames_track_only;
  }
  stats_.failures = failures_base_ + system_->stats().failures;
  stats_.recoveries = recoveries_base_ + system_->stats().recoveries;
  last_stamp_s_ = t;
  has_last_stamp_ = true;
  stale_odometry_.clear();
  odometry_wait_start_s_ = -1.0;
  if (r.loop_corrected) reposeKeyframes();
  if (r.fused) {
    result.keyframe_added = keyframes_.maybeAdd(r.T_W_C, camera_, in.frame.depth, r.front_end.frame_index);
  }
  result.T_map_C = T_map_W_ * r.T_W_C;
  if (q.ok()) {
    // map -> odom such that map -> odom -> base equals the SLAM estimate.
    T_map_odom_ = result.T_map_C * T_B_C_.inverse() * q.T_O_B.inverse();
    result.T_map_odom = T_map_odom_;
  }
  return result;
}

void Mapper::reposeKeyframes() {
  const std::vector<StampedPose>& traj = system_->trajectory();
  keyframes_.repose([&](int f, const SE3& old) {
    return f >= 0 && static_cast<size_t>(f) < traj.size() ? traj[f].T : old;
  });
}

void Mapper::finishLoopClosure() {
  if (!system_ || !system_->loopCloser()) return;
  system_->finishLoopClosure();
  reposeKeyframes();
}

MapSnapshot Mapper::snapshot(bool with_surfels, bool stable_only, bool with_trajectory) const {
  MapSnapshot s;
  s.T_map_W = T_map_W_;
  s.map_frame_is_level = map_level_;
  s.keyframes = keyframes_.keyframes();  // shallow cv::Mat copies: stored keyframes are never written
  if (!system_) return s;
  const SurfelMapStats ms = system_->map().stats();
  s.surfels_total = ms.active + ms.inactive;
  if (with_surfels) s.surfels = copySurfels(system_->map(), stable_only);
  if (!with_trajectory) return s;
  s.trajectory_map.reserve(system_->trajectory().size());
  for (const StampedPose& p : system_->trajectory()) s.trajectory_map.push_back({p.t, T_map_W_ * p.T});
  return s;
}

void Mapper::addSummary(JsonObject* json) const {
  json->add("mode", toString(config_.system.fusion.mode))
      .add("frames_in", stats_.frames_in)
      .add("frames_processed", stats_.frames_processed)
      .add("frames_rejected", stats_.frames_rejected)
      .add("frames_waiting_for_odometry", stats_.frames_waiting_for_odometry)
      .add("frames_track_only", stats_.frames_track_only)
      .add("frames_dropped", stats_.frames_dropped)
      .add("failures", stats_.failures)
      .add("recoveries", stats_.recoveries)
      .add("map_resets", stats_.map_resets)
      .add("keyframes", static_cast<unsigned long>(keyframes_.size()));
  if (!system_) return;
  const SlamSystemStats& st = system_->stats();
  const SurfelMapStats ms = system_->map().stats();
  json->add("frames_lost", st.frames_lost)
      .add("frames_fused_at_odometry", st.frames_fused_at_odometry)
      .add("frames_without_odometry", st.odometry_unavailable)
      .add("odometry_events", st.odometry_events)
      .add("frames_odometry_distrusted", st.frames_odometry_distrusted)
      .add("source_faults", st.source_faults)
      .add("floor_fits", st.floor_fits)
      .add("loop_corrections", st.loop_corrections)
      .add("relocalisations", st.relocalisations)
      .add("max_correction_ms", st.max_correction_ms)
      .add("surfels_active", static_cast<unsigned long>(ms.active))
      .add("surfels_inactive", static_cast<unsigned long>(ms.inactive))
      .add("surfels_stable_active", static_cast<unsigned long>(ms.stable_active))
      .add("memory_mb", ms.memory_bytes / 1048576.0);
  const LoopCloser* lc = system_->loopCloser();
  json->add("loop_closure", lc != nullptr);
  if (!lc) return;
  const LoopClosureStats ls = lc->stats();
  json->add("loop_keyframes", ls.keyframes)
      .add("loop_candidates_verified", ls.candidates_verified)
      .add("loops_accepted", ls.loops_accepted)
      .add("loops_rejected_by_graph", ls.loops_rejected_by_graph)
      .add("loop_last_optimise_ms", ls.last_optimise_ms)
      .add("loop_keyframes_mb", ls.memory_bytes / 1048576.0);
}

SaveResult Mapper::save(const std::string& directory) const {
  JsonObject summary;
  addSummary(&summary);
  return saveMap(directory, snapshot(true), config_.exports, {{"summary.json", summary.str()}});
}

}  // namespace groundfusion
