#include "groundfusion_ros/slam_status.h"

#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <vector>

namespace gf = groundfusion;

namespace groundfusion_ros {

groundfusion_msgs::TrackingHealth healthMessage(const gf::Mapper& mapper, const SlamStatus& s,
                                                const std::string& map_frame, const ros::Time& stamp,
                                                const std::string& problem) {
  groundfusion_msgs::TrackingHealth h;
  h.header.stamp = stamp;
  h.header.frame_id = map_frame;
  h.fusion_mode = gf::toString(mapper.config().system.fusion.mode);
  const gf::SlamSystem* system = mapper.system();
  h.state = system ? gf::toString(system->state()) : "initializing";
  h.problem = problem;
  if (system) {
    h.faults = gf::faultsToString(system->sources().faults());
    h.odometry_distrusted = system->sources().odometryDistrusted();
  }
  if (problem.empty()) {
    const gf::TrackingHealth& th = s.last.front_end.tracking.health;
    h.weight = s.last.fusion.weight;
    h.distance = s.last.fusion.distance;
    h.icp_inlier_ratio = th.icp_inlier_ratio;
    h.icp_rmse_m = th.icp_rmse_m;
    h.odometry_used = s.last.odometry_used;
    h.fused = s.last.fused;
    h.processing_time_s = s.last.front_end.times.total_ms * 1e-3;
    h.latency_s = s.latency_s;
    h.arrival_delay_s = s.arrival_delay_s;
    h.queue_wait_s = s.queue_wait_s;
  }
  const gf::MapperStats& st = mapper.stats();
  h.frames_in = static_cast<uint32_t>(st.frames_in);
  h.frames_processed = static_cast<uint32_t>(st.frames_processed);
  h.frames_dropped = static_cast<uint32_t>(st.frames_dropped);
  h.frames_track_only = static_cast<uint32_t>(st.frames_track_only);
  h.frames_rejected = static_cast<uint32_t>(st.frames_rejected);
  h.frames_waiting_for_odometry = static_cast<uint32_t>(st.frames_waiting_for_odometry);
  h.failures = static_cast<uint32_t>(st.failures);
  h.recoveries = static_cast<uint32_t>(st.recoveries);
  if (system) {
    const gf::SurfelMapStats ms = system->map().stats();
    h.surfels = ms.active + ms.inactive;
  }
  return h;
}

visualization_msgs::Marker healthText(const groundfusion_msgs::TrackingHealth& h, const gf::SE3& T_map_C) {
  visualization_msgs::Marker m;
  m.header = h.header;
  m.ns = "health";
  m.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.position.x = T_map_C.translation().x();
  m.pose.position.y = T_map_C.translation().y();
  m.pose.position.z = T_map_C.translation().z() + 0.4;
  m.pose.orientation.w = 1.0;
  m.scale.z = 0.12;
  m.color.a = 1.0f;
  const bool ok = h.problem.empty() && h.state == "tracking";
  m.color.r = ok ? 0.6f : 1.0f;
  m.color.g = ok ? 1.0f : 0.4f;
  m.color.b = ok ? 0.6f : 0.3f;
  char text[256];
  std::snprintf(text, sizeof(text),
                "%s | %s a=%.2f d=%.3f | ICP inliers %.2f rmse %.1f mm | %.0f ms\n%u in, %u done (%u track-only), "
                "%u dropped, %u bad",
                h.state.c_str(), h.fusion_mode.c_str(), h.weight, h.distance, h.icp_inlier_ratio, h.icp_rmse_m * 1e3,
                h.processing_time_s * 1e3, h.frames_in, h.frames_processed, h.frames_track_only, h.frames_dropped,
                h.frames_rejected);
  m.text = h.problem.empty() ? text : "skipped: " + h.problem;
  if (!h.faults.empty()) m.text += "\nfault: " + h.faults;
  return m;
}

namespace {
std::mutex heap_mutex;
HeapStats heap_cache;
double heap_stamp_s = -1e9;
}  // namespace

void refreshHeapStats(double period_s) {
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
  const double now = ros::WallTime::now().toSec();
  {
    std::lock_guard<std::mutex> lock(heap_mutex);
    if (now - heap_stamp_s < period_s) return;
    heap_stamp_s = now;
  }
  const struct mallinfo2 mi = mallinfo2();
  std::lock_guard<std::mutex> lock(heap_mutex);
  heap_cache.valid = true;
  heap_cache.in_use_bytes = static_cast<double>(mi.uordblks + mi.hblkhd);
  heap_cache.mmapped_bytes = static_cast<double>(mi.hblkhd);
  heap_cache.free_held_bytes = static_cast<double>(mi.fordblks);
#else
  (void)period_s;
#endif
}

HeapStats heapStats() {
  std::lock_guard<std::mutex> lock(heap_mutex);
  return heap_cache;
}

namespace {

using diagnostic_updater::DiagnosticStatusWrapper;
using Level = diagnostic_msgs::DiagnosticStatus;

void add(DiagnosticStatusWrapper& s, const std::string& k, const std::string& v) { s.add(k, v); }

std::string mb(double bytes) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", bytes / 1048576.0);
  return buf;
}

std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", s);
  return buf;
}

// What the map holds (its arrays' allocated capacity, the keyframes' images)
// beside what the process's allocator holds: in use, and freed but kept from
// the system (glibc's mallinfo2; RSS above in-use + mmapped is fragmentation).
void addMemory(DiagnosticStatusWrapper& track, const gf::Mapper& mapper) {
  if (const gf::SlamSystem* system = mapper.system()) {
    const gf::SurfelMapStats ms = system->map().stats();
    add(track, "surfels_active", std::to_string(ms.active));
    add(track, "surfels_inactive", std::to_string(ms.inactive));
    add(track, "map_active_blocks", std::to_string(ms.active_blocks));
    add(track, "map_memory_mb", mb(static_cast<double>(ms.memory_bytes)));
  }
  double kf_bytes = 0.0;
  for (const gf::KeyframeDepth& k : mapper.keyframes().keyframes()) {
    kf_bytes += static_cast<double>(k.depth_m.total() * k.depth_m.elemSize());
  }
  add(track, "keyframes_memory_mb", mb(kf_bytes));
  const HeapStats h = heapStats();
  if (h.valid) {
    add(track, "heap_in_use_mb", mb(h.in_use_bytes));
    add(track, "heap_mmapped_mb", mb(h.mmapped_bytes));
    add(track, "heap_free_held_mb", mb(h.free_held_bytes));
  }
}

}  // namespace

void configurationDiagnostics(const SlamNodeConfig* config, const std::string& config_error,
                              DiagnosticStatusWrapper& s) {
  if (!config) {
    s.summary(Level::ERROR, config_error);
    return;
  }
  s.summary(Level::OK, "configured");
  for (const auto& [key, value] : config->effective) add(s, key, value);
}

void trackingDiagnostics(const gf::Mapper& mapper, const SlamStatus& st, DiagnosticStatusWrapper& track) {
  const gf::SlamSystem* system = mapper.system();
  if (!system) {
    track.summary(Level::WARN, st.last_problem.empty() ? "waiting for RGB-D input" : st.last_problem);
  } else {
    const unsigned faults = system->sources().faults();
    const bool ok = system->state() == gf::TrackingState::kTracking && faults == 0;
    std::string message = gf::toString(system->state());
    if (faults) message += std::string(", fault ") + gf::faultsToString(faults);
    track.summary(ok ? Level::OK : Level::WARN, message);
    add(track, "faults", faults ? gf::faultsToString(faults) : "none");
    for (unsigned bit = 1; bit <= gf::kFaultVisualLost; bit <<= 1) {
      if (faults & bit) {
        add(track, std::string("fault_") + gf::faultName(bit) + "_since_s", std::to_string(system->sources().since(bit)));
      }
    }
    add(track, "odometry_distrusted", system->sources().odometryDistrusted() ? "true" : "false");
    add(track, "frames_odometry_distrusted", std::to_string(system->stats().frames_odometry_distrusted));
    add(track, "source_faults", std::to_string(system->stats().source_faults));
    const gf::TrackingHealth& h = st.last.front_end.tracking.health;
    add(track, "state", gf::toString(system->state()));
    add(track, "fusion_weight", std::to_string(st.last.fusion.weight));
    add(track, "fusion_distance", std::to_string(st.last.fusion.distance));
    add(track, "fusion_interval_periods", std::to_string(st.last.fusion.interval_periods));
    add(track, "icp_inlier_ratio", std::to_string(h.icp_inlier_ratio));
    add(track, "icp_rmse_m", std::to_string(h.icp_rmse_m));
    add(track, "odometry_used", st.last.odometry_used ? "true" : "false");
    add(track, "frames_fused_at_odometry", std::to_string(system->stats().frames_fused_at_odometry));
    add(track, "floor_tilt_deg", st.floor.ok ? std::to_string(st.floor.tilt_deg) : "n/a (no floor fit yet)");
    if (system->fusionConfig().planar_weight > 0.0) {
      add(track, "planar_constraint",
          st.last.fusion.planar ? "on" : (system->floorNormal().ready() ? "ready" : "waiting for floor fits"));
      add(track, "planar_floor_fits", std::to_string(system->stats().floor_fits));
      add(track, "planar_floor_refused", std::to_string(system->stats().floor_refused));
      add(track, "planar_correction_m", std::to_string(st.last.fusion.planar_correction_m));
    } else {
      add(track, "planar_constraint", "off");
    }
    if (const gf::LoopCloser* lc = system->loopCloser()) {
      const gf::LoopClosureStats ls = lc->stats();
      add(track, "loop_closure", "on");
      add(track, "loop_keyframes", std::to_string(ls.keyframes));
      add(track, "loops_accepted", std::to_string(ls.loops_accepted));
      add(track, "loop_corrections", std::to_string(system->stats().loop_corrections));
      add(track, "relocalisations", std::to_string(system->stats().relocalisations));
    } else {
      add(track, "loop_closure", "off");
    }
  }
  const gf::MapperStats& ms = mapper.stats();
  add(track, "failures", std::to_string(ms.failures));
  add(track, "recoveries", std::to_string(ms.recoveries));
  add(track, "keyframes", std::to_string(mapper.keyframes().size()));
  addMemory(track, mapper);
  if (!st.last_problem.empty()) add(track, "last_problem", st.last_problem);
}

void framesDiagnostics(const gf::MapperStats& st, const FramesReport& r, DiagnosticStatusWrapper& s) {
  const unsigned long dropped = st.frames_dropped - std::min(st.frames_dropped, r.dropped_at_last_report);
  char text[160];
  std::snprintf(text, sizeof(text), "%lu fused, %lu tracked only, %lu dropped, %lu rejected", r.frames_fused,
                st.frames_track_only, st.frames_dropped, st.frames_rejected);
  if (dropped > 0) {
    s.summaryf(Level::WARN, "%lu frames dropped since the last report (processing behind the camera); %s", dropped,
               text);
  } else {
    s.summary(Level::OK, text);
  }
  add(s, "queue_depth", std::to_string(r.queue_depth));
  add(s, "queue_capacity", std::to_string(r.queue_capacity));
  add(s, "frames_in", std::to_string(st.frames_in));
  add(s, "frames_processed", std::to_string(st.frames_processed));
  add(s, "frames_fused", std::to_string(r.frames_fused));
  add(s, "frames_track_only", std::to_string(st.frames_track_only));
  add(s, "frames_dropped_busy", std::to_string(st.frames_dropped));
  add(s, "frames_rejected", std::to_string(st.frames_rejected));
  add(s, "frames_waiting_for_odometry", std::to_string(st.frames_waiting_for_odometry));
  add(s, "rectification", r.rectification);
}

void odometryDiagnostics(const OdometryReport& r, DiagnosticStatusWrapper& s) {
  add(s, "transform", r.transform);
  add(s, "odometry_age_s", r.available ? seconds(r.age_s) : "n/a");
  add(s, "fused", r.used ? "true" : "false (visual mode)");
  add(s, "require_odometry", r.required ? "true" : "false");
  if (!r.available) {
    add(s, "odometry_problem", r.problem);
    if (!r.used) {
      s.summary(Level::OK, "no " + r.transform + " in TF (the visual mode does not need it; map -> odom stays put)");
    } else {
      s.summary(r.required ? Level::ERROR : Level::WARN, "no " + r.transform + " in TF: " + r.problem);
    }
    return;
  }
  if (r.used && r.age_s > OdometryReport::kStaleS) {
    s.summaryf(Level::WARN, "stale: the newest %s is %.2f s old", r.transform.c_str(), r.age_s);
  } else {
    s.summaryf(Level::OK, "%s %.3f s old", r.transform.c_str(), r.age_s);
  }
}

void transformDiagnostics(const TransformReport& r, DiagnosticStatusWrapper& s) {
  add(s, "transform", r.transform);
  add(s, "transform_publish_period", seconds(r.period_s));
  add(s, "map_to_odom_age_s", r.published ? seconds(r.age_s) : "n/a");
  add(s, "map_to_odom_since_last_s", r.published ? seconds(r.since_last_s) : "n/a");
  add(s, "extrinsic_source", r.extrinsic_source);
  add(s, "extrinsic", r.extrinsic_known ? "known" : "not yet (looked up in TF at the first frame)");
  // The timer broadcasts every period; a gap of 5 periods (1 s at least) is a
  // stalled timer or clock. Per frame (period <= 0) it follows the frames.
  const double late_s = std::max(1.0, 5.0 * r.period_s);
  if (r.period_s > 0.0 && (!r.published || r.since_last_s > late_s)) {
    s.summary(Level::WARN, r.published ? r.transform + " not broadcast for " + seconds(r.since_last_s) + " s"
                                       : r.transform + " not broadcast yet");
  } else if (r.period_s <= 0.0 && !r.published) {
    s.summary(Level::WARN, r.transform + " not broadcast yet (once per processed frame)");
  } else if (!r.extrinsic_known) {
    s.summary(Level::WARN, "no camera extrinsic yet (" + r.extrinsic_source + ")");
  } else {
    s.summaryf(Level::OK, "%s stamped %.3f s %s now", r.transform.c_str(), std::abs(r.age_s),
               r.age_s <= 0.0 ? "ahead of" : "behind");
  }
}

bool ProblemThrottle::shouldLog(const std::string& why) {
  const std::string kind = why.substr(0, why.find_first_of(":0123456789"));
  const ros::WallTime now = ros::WallTime::now();
  if (logged_.size() >= kMaxKinds) {
    // Bounded: kinds not logged within the throttle period are forgotten
    // (messages that name changing frame ids would otherwise grow it).
    for (auto e = logged_.begin(); e != logged_.end();) {
      e = (now - e->second).toSec() >= kThrottleS ? logged_.erase(e) : std::next(e);
    }
    if (logged_.size() >= kMaxKinds) logged_.clear();
  }
  auto it = logged_.find(kind);
  if (it != logged_.end() && (now - it->second).toSec() < kThrottleS) return false;
  logged_[kind] = now;
  return true;
}

void InputWatchdog::seen(Input input) {
  std::lock_guard<std::mutex> lock(mutex_);
  seen_[input] = ros::WallTime::now();
}

std::string InputWatchdog::problem(const SlamRosConfig& c) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const ros::WallTime now = ros::WallTime::now();
  auto recent = [&](Input i) { return !seen_[i].isZero() && (now - seen_[i]).toSec() < kSilentS; };
  if (recent(kSynced) || !(recent(kRgb) || recent(kDepth) || recent(kInfo))) return "";
  std::vector<std::string> silent;
  if (!recent(kRgb)) silent.push_back("colour (" + c.rgb_topic + ")");
  if (!recent(kDepth)) silent.push_back("depth (" + c.depth_topic + ")");
  if (!recent(kInfo)) silent.push_back("camera_info (" + c.camera_info_topic + ")");
  if (silent.empty()) {
    return "colour, depth and camera_info arrive but never synchronise (stamps differ by more than "
           "max_sync_dt_s = " + std::to_string(c.max_sync_dt_s) + " s?)";
  }
  std::string p = "no synchronised frame for " + std::to_string(kSilentS) + " s: nothing on";
  for (size_t i = 0; i < silent.size(); ++i) p += (i ? ", " : " ") + silent[i];
  return p;
}

}  // namespace groundfusion_ros
