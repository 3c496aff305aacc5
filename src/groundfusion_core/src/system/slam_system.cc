#include "groundfusion_core/system/slam_system.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace groundfusion {

const char* toString(TrackingState state) {
  switch (state) {
    case TrackingState::kInitializing:
      return "initializing";
    case TrackingState::kTracking:
      return "tracking";
    case TrackingState::kLost:
      return "lost";
    case TrackingState::kRecovering:
      return "recovering";
  }
  return "unknown";
}

void SlamSystemConfig::validate() const {
  front_end.validate();
  fusion.validate();
  odometry.validate();
  sources.validate();
  loop.validate();
  if (relocalise_every_frames < 1) {
    throw std::invalid_argument("SlamSystemConfig: relocalise_every_frames must be >= 1, got " +
                                std::to_string(relocalise_every_frames));
  }
  if (recover_after_frames < 1) {
    throw std::invalid_argument("SlamSystemConfig: recover_after_frames must be >= 1, got " +
                                std::to_string(recover_after_frames));
  }
  if (!(extend_below_coverage >= 0.0 && extend_below_coverage <= 1.0)) {
    throw std::invalid_argument("SlamSystemConfig: extend_below_coverage must be in [0, 1], got " +
                                std::to_string(extend_below_coverage));
  }
  if (!(extend_confidence > 0.0 && extend_confidence <= 1.0)) {
    throw std::invalid_argument("SlamSystemConfig: extend_confidence must be in (0, 1], got " +
                                std::to_string(extend_confidence));
  }
}

SlamSystem::SlamSystem(const SlamSystemConfig& config, const SE3& T_B_C)
    : config_(config),
      odometry_(config.odometry),
      camera_odometry_(T_B_C),
      hook_(config.fusion),
      floor_(config.fusion.planar_min_frames),
      monitor_(config.sources) {
  config_.validate();
  front_end_ = std::make_unique<VisualFrontEnd>(config_.front_end);
  if (config_.loop.enabled) {
    loop_ = std::make_unique<LoopCloser>(config_.loop, config_.front_end.camera, config_.front_end.tracker);
  }
}

void SlamSystem::reset() {
  front_end_->reset();
  odometry_.clear();
  camera_odometry_ = CameraOdometry(camera_odometry_.cameraToBase());
  floor_.reset();
  frames_since_floor_fit_ = 0;
  state_ = TrackingState::kInitializing;
  good_frames_ = 0;
  stats_ = SlamSystemStats();
  trajectory_.clear();
  monitor_.reset();
  has_previous_ = false;
  lost_frames_ = 0;
  if (loop_) {
    loop_.reset();
    loop_ = std::make_unique<LoopCloser>(config_.loop, config_.front_end.camera, config_.front_end.tracker);
  }
}

void SlamSystem::setFusionConfig(const FusionConfig& fusion) {
  hook_.setConfig(fusion);  // validates
  if (fusion.planar_min_frames != config_.fusion.planar_min_frames) {
    floor_ = FloorNormalEstimator(fusion.planar_min_frames);
  }
  config_.fusion = fusion;
}

OdometryInsertResult SlamSystem::addOdometry(const OdometrySample& sample) {
  OdometryInsertResult r = odometry_.insert(sample);
  if (r.event == OdometryEvent::kPoseJump || r.event == OdometryEvent::kTimeJumpBack ||
      r.event == OdometryEvent::kInvalid) {
    ++stats_.odometry_events;
  }
  return r;
}

bool SlamSystem::odometryMotion(double t_ref, double t_cur, SE3* T_odo, SE3* T_odo_base,
                                std::string* why) const {
  const OdometryQuery a = odometry_.poseAt(t_ref);
  if (!a.ok()) {
    *why = std::string("odometry unavailable at the reference frame (") + toString(a.status) +
           "): " + a.message;
    return false;
  }
  const OdometryQuery b = odometry_.poseAt(t_cur);
  if (!b.ok()) {
    *why = std::string("odometry unavailable (") + toString(b.status) + "): " + b.message;
    return false;
  }
  if (a.segment != b.segment) {
    // A jump (a teleport, an odometry reset) lies between the two frames: the
    // motion between poses on either side of it is not the base's.
    *why = "odometry jumped between the reference frame and this one (segment " + std::to_string(a.segment) +
           " -> " + std::to_string(b.segment) + "): its motion is not used";
    return false;
  }
  *T_odo_base = a.T_O_B.inverse() * b.T_O_B;
  *T_odo = camera_odometry_.cameraMotion(a.T_O_B, b.T_O_B);
  return true;
}

// 1. The odometry motion since the reference frame: the initial guess and the
// fusion target. False (and the reason in out) when there is none.
bool SlamSystem::setOdometryTarget(const RgbdFrame& frame, bool first, SE3* T_odo, bool* odometry_known,
                                   SlamFrameResult* out) {
  SE3 T_odo_base;
  bool have_odo = false;
  *odometry_known = false;
  if (hook_.config().mode != FusionMode::kVisual && !first) {
    have_odo = odometryMotion(reference_time_s_, frame.timestamp_s, T_odo, &T_odo_base, &out->odometry_message);
    *odometry_known = have_odo;
    if (have_odo && monitor_.odometryDistrusted()) {
      // A fault of the base (its images convicted the odometry): vision alone
      // until the two agree again.
      have_odo = false;
      out->odometry_distrusted = true;
      ++stats_.frames_odometry_distrusted;
      hook_.clearOdometryMotion();
      hook_.resetRecord();
      return false;
    }
    if (!have_odo) {
      out->odometry_message += "; tracking visually";
      out->events.push_back(out->odometry_message);
    }
  }
  out->odometry_used = have_odo;
  if (have_odo) {
    hook_.setOdometryMotion(*T_odo, T_odo_base, camera_odometry_.cameraToBase(),
                            frame.timestamp_s - reference_time_s_);
  } else {
    hook_.clearOdometryMotion();
    hook_.resetRecord();
  }
  return have_odo;
}

// 1b. The planar constraint: the floor of this image (while the normal is not
// ready, then every planar_fit_every_frames-th frame) and the mean normal.
// True when the constraint applies to this frame.
bool SlamSystem::updatePlanarConstraint(const RgbdFrame& frame, bool first, SlamFrameResult* out) {
  const FusionConfig& fc = hook_.config();
  const bool planar_mode =
      fc.planar_weight > 0.0 && fc.mode != FusionMode::kVisual && fc.mode != FusionMode::kOdometry;
  if (planar_mode && (!floor_.ready() || ++frames_since_floor_fit_ >= fc.planar_fit_every_frames)) {
    frames_since_floor_fit_ = 0;
    Eigen::Vector3d n_expected;
    double h_expected;
    expectedFloor(camera_odometry_.cameraToBase(), &n_expected, &h_expected);
    const FloorPlane floor = fitFloorPlane(frame.depth, config_.front_end.camera, n_expected, h_expected, fc.floor);
    if (floor.ok) {
      const int refused = floor_.refused();
      out->floor_found = floor_.add(floor);
      if (out->floor_found) ++stats_.floor_fits;
      if (floor_.refused() > refused) ++stats_.floor_refused;
    }
  }
  const bool planar = planar_mode && !first && floor_.ready();
  if (planar) {
    hook_.setPlanarConstraint(reference_pose_, floor_.normal());
  } else {
    hook_.clearPlanarConstraint();
  }
  return planar;
}

// 2. What the front end does with the frame: track (not in the odometry mode),
// fuse only while tracking well, and while lost extend the map where it
// holds little of the view.
FrontEndProcessOptions SlamSystem::processOptions(bool first, bool have_odo, bool update_map) const {
  VisualFrontEnd::ProcessOptions options;
  options.track = !(hook_.config().mode == FusionMode::kOdometry && have_odo);
  options.fuse = update_map && (first || state_ == TrackingState::kTracking) && !monitor_.poseUncertain();
  options.render = update_map;
  const bool lost = state_ == TrackingState::kLost || state_ == TrackingState::kRecovering;
  // After a lift the pose is a guess until vision re-acquires the map: nothing
  // is fused at it.
  if (lost && have_odo && update_map && !monitor_.poseUncertain()) {
    options.fuse_failed_below_coverage = config_.extend_below_coverage;
    options.fuse_failed_confidence = static_cast<float>(config_.extend_confidence);
  }
  return options;
}

// 3. Failure and recovery: the state machine of the file comment.
bool SlamSystem::visionOk(const VisualFrameResult& fr) const {
  return fr.ok() && (!monitor_.poseUncertain() ||
                     fr.tracking.health.icp_inlier_ratio >= config_.sources.reacquire_inlier_ratio);
}

void SlamSystem::updateTrackingState(const VisualFrameResult& fr, bool first, bool have_odo, SlamFrameResult* out) {
  const bool vision_ok = visionOk(fr);
  if (vision_ok) ++stats_.frames_tracked_ok;
  if (first) return;
  switch (state_) {
    case TrackingState::kTracking:
      if (!vision_ok) {
        state_ = TrackingState::kLost;
        ++stats_.failures;
        out->events.push_back(std::string("tracking lost: ") + fr.message +
                              (have_odo ? "; carrying the pose on odometry" : "; keeping the last pose"));
      }
      break;
    case TrackingState::kLost:
    case TrackingState::kRecovering:
      if (vision_ok) {
        ++good_frames_;
        state_ = good_frames_ >= config_.recover_after_frames ? TrackingState::kTracking
                                                              : TrackingState::kRecovering;
        if (state_ == TrackingState::kTracking) {
          ++stats_.recoveries;
          good_frames_ = 0;
          out->events.push_back("tracking re-acquired");
        }
      } else {
        good_frames_ = 0;
        state_ = TrackingState::kLost;
      }
      break;
    case TrackingState::kInitializing:
      break;
  }
}

// 5. Which source is wrong: vision's motion since the previous frame against
// the odometry's, on the two depth images (adaptive mode), and the camera
// blind while the wheels stand still (every mode).
void SlamSystem::updateSources(const RgbdFrame& frame, const VisualFrameResult& fr, const SourceInputs& in,
                               SlamFrameResult* out) {
  SourceObservation obs;
  obs.t_s = frame.timestamp_s;
  obs.vision_ok = visionOk(fr) && fr.tracked;
  obs.tracking = state_ == TrackingState::kTracking;
  obs.vision_degenerate = fr.tracking.health.weak_axes_mask != 0;
  obs.inlier_ratio = fr.tracking.health.icp_inlier_ratio;
  obs.valid_fraction = validDepthFraction(frame.depth, config_.sources.pixel_stride);
  const SE3 T_W_vis = out->fusion.has_visual ? in.T_W_R * out->fusion.T_R_C_visual : fr.T_W_C;
  if (has_previous_ && hook_.config().mode != FusionMode::kVisual) {
    // The motions since the previous frame (what each source says the base did).
    SE3 T_odo_cam, T_odo_base;
    std::string why;
    obs.has_odometry = odometryMotion(previous_time_s_, frame.timestamp_s, &T_odo_cam, &T_odo_base, &why);
    obs.odometry_motion = T_odo_base;
    obs.interval_s = frame.timestamp_s - previous_time_s_;
    if (obs.vision_ok && previous_visual_valid_ && hook_.config().mode == FusionMode::kAdaptive) {
      const SE3& T_B_C = camera_odometry_.cameraToBase();
      obs.has_visual_motion = true;
      obs.visual_motion = T_B_C * (previous_visual_pose_.inverse() * T_W_vis) * T_B_C.inverse();
      // The evidence: both poses of this frame against the map's reference,
      // the odometry's taking vision's in the directions vision does not
      // observe (the same change applied to its base motion).
      if (obs.has_odometry && in.odometry_known && !in.reference_depth.empty()) {
        const SE3 T_R_vis = in.T_W_R.inverse() * T_W_vis;
        const TrackingHealth& h = fr.tracking.health;
        const double ratio = config_.sources.observable_eigenvalue_ratio;
        // The frame's motions: the odometry's camera motion differs from
        // vision's by D (at the current camera); vision's pose moved by D is
        // judged in the tracker's coordinates, and the base motion follows.
        const SE3 M_vis = T_B_C.inverse() * obs.visual_motion * T_B_C;
        const SE3 D = M_vis.inverse() * (T_B_C.inverse() * obs.odometry_motion * T_B_C);
        const SE3 T_R_moved =
            observableOdometryPose(T_R_vis, T_R_vis * D, h.eigenvalues, h.eigenvectors, ratio,
                                   &obs.unobserved_directions);
        if (obs.unobserved_directions > 0) {
          obs.odometry_motion = obs.visual_motion * (T_B_C * (T_R_vis.inverse() * T_R_moved) * T_B_C.inverse());
        }
        if (monitor_.disagree(obs.visual_motion, obs.odometry_motion)) {
          // The pose the odometry gives this frame from the reference, judged alike.
          const SE3 T_R_odo = observableOdometryPose(T_R_vis, in.T_odo, h.eigenvalues, h.eigenvectors, ratio);
          // At the prediction's resolution, with as many samples as at full.
          const int level = in.reference_level;
          cv::Mat depth = frame.depth;
          for (int l = 0; l < level; ++l) depth = downsampleDepth(depth);
          SourceMonitorConfig sources = config_.sources;
          sources.pixel_stride = std::max(1, sources.pixel_stride >> level);
          obs.evidence = compareMotions(in.reference_depth, depth, config_.front_end.camera.level(level), T_R_vis,
                                        T_R_odo, sources);
        }
      }
    }
  }
  const unsigned before = monitor_.faults();
  const SourceVerdict v = monitor_.update(obs);
  for (unsigned bit : {kFaultWheelSlip, kFaultStuck, kFaultLifted}) {
    if ((v.faults & bit) && !(before & bit)) ++stats_.source_faults;
  }
  out->faults = v.faults;
  out->source_evidence = obs.evidence;
  out->events.insert(out->events.end(), v.events.begin(), v.events.end());
  has_previous_ = true;
  previous_time_s_ = frame.timestamp_s;
  previous_visual_pose_ = obs.vision_ok ? T_W_vis : fr.T_W_C;
  previous_visual_valid_ = true;
}

// A frame without depth enough to track (a covered lens, a blackout): the
// monitor's lift test sees it with the odometry since the previous frame.
void SlamSystem::noteBlindFrame(const RgbdFrame& frame, SlamFrameResult* out) {
  SourceObservation obs;
  obs.t_s = frame.timestamp_s;
  obs.tracking = state_ == TrackingState::kTracking;
  obs.valid_fraction = validDepthFraction(frame.depth, config_.sources.pixel_stride);
  if (has_previous_ && hook_.config().mode != FusionMode::kVisual) {
    SE3 T_odo_cam;
    std::string why;
    obs.has_odometry = odometryMotion(previous_time_s_, frame.timestamp_s, &T_odo_cam, &obs.odometry_motion, &why);
    obs.interval_s = frame.timestamp_s - previous_time_s_;
  }
  const bool was_lifted = monitor_.poseUncertain();
  const SourceVerdict v = monitor_.update(obs);
  out->faults = v.faults;
  out->events.insert(out->events.end(), v.events.begin(), v.events.end());
  if (monitor_.poseUncertain() && !was_lifted && state_ == TrackingState::kTracking) {
    // Tracking is lost: the map is re-acquired by vision, not assumed.
    state_ = TrackingState::kLost;
    good_frames_ = 0;
    ++stats_.failures;
    ++stats_.source_faults;
    out->events.push_back("tracking lost: the base was lifted; the pose is uncertain until vision re-acquires the map");
  }
  has_previous_ = true;
  previous_time_s_ = frame.timestamp_s;
  previous_visual_valid_ = false;  // no visual pose at this time
}

// Between two frames: the corrections the loop closer's worker published move
// the map, the trajectory and the tracking reference.
void SlamSystem::applyLoopCorrections(SlamFrameResult* out) {
  LoopCorrection c;
  while (loop_->takeCorrection(&c)) {
    const auto t0 = std::chrono::steady_clock::now();
    auto delta = [&](int frame) { return loop_->frameDelta(c, frame); };
    // The worker's node poses before the correction are this trajectory's at
    // the nodes' frames; a difference would mean the two worlds parted.
    double part_m = 0.0, part_rad = 0.0;
    int part_node = -1;
    for (size_t k = 0; k < c.before.size(); ++k) {
      const int f = loop_->firstFrameOf(static_cast<int>(k));
      if (f < 0 || static_cast<size_t>(f) >= trajectory_.size()) continue;
      const double dt = translationDistance(c.before[k], trajectory_[f].T);
      const double dr = rotationDistance(c.before[k], trajectory_[f].T);
      if (dt > part_m || dr > part_rad) part_node = static_cast<int>(k);
      part_m = std::max(part_m, dt);
      part_rad = std::max(part_rad, dr);
    }
    if (part_m > 1e-3 || part_rad > 1e-3) {
      char why[200];
      std::snprintf(why, sizeof(why), "loop closure: the graph's node poses differ from the trajectory's by up to "
                    "%.4f m / %.3f deg (node %d)", part_m, part_rad * 180.0 / M_PI, part_node);
      out->events.push_back(why);
    }
    const SE3 last_before = trajectory_.empty() ? SE3() : trajectory_.back().T;
    front_end_->applyCorrection(delta);
    for (size_t i = 0; i < trajectory_.size(); ++i) {
      trajectory_[i].T = delta(static_cast<int>(i)) * trajectory_[i].T;
    }
    const int last = static_cast<int>(trajectory_.size()) - 1;
    const SE3 d_last = delta(last);
    reference_pose_ = front_end_->lastPrediction().T_W_C;
    previous_visual_pose_ = d_last * previous_visual_pose_;
    ++stats_.loop_corrections;
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    stats_.max_correction_ms = std::max(stats_.max_correction_ms, ms);
    out->correction_ms += ms;
    out->loop_ms += ms;
    out->loop_corrected = true;
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "loop closure: map corrected (%d loop edges; nodes moved up to %.3f m; the current pose "
                  "moved %.3f m; %zu inactive surfels follow over the next frames; %.1f ms)",
                  c.loop_edges, c.max_shift_m, translationDistance(d_last * last_before, last_before),
                  map().correctionPending(), ms);
    out->events.push_back(buf);
  }
}

void SlamSystem::finishLoopClosure() {
  if (!loop_) return;
  loop_->waitIdle();
  SlamFrameResult ignored;
  applyLoopCorrections(&ignored);
}

// While lost and odometry cannot bridge the gap (none, or the base was lifted):
// the frame against the keyframes. Found: the frame is placed there and the
// map seen from there becomes the tracking reference.
bool SlamSystem::tryRelocalise(const RgbdFrame& frame, bool have_odo, SlamFrameResult* out) {
  if (!loop_ || state_ != TrackingState::kLost) return false;
  if (have_odo && !monitor_.poseUncertain()) return false;
  if (lost_frames_ % config_.relocalise_every_frames != 0) return false;
  SE3 T;
  LoopDetection d;
  if (!loop_->relocalise(frame.rgb, frame.depth, frame.timestamp_s, &T, &d)) return false;
  front_end_->mutableMap().reactivate(config_.front_end.camera, T);
  front_end_->renderReference(T);  // the reactivated surfels are the reference
  reference_pose_ = T;
  reference_time_s_ = frame.timestamp_s;
  previous_visual_pose_ = T;
  out->T_W_C = T;
  out->relocalised = true;
  ++stats_.relocalisations;
  char buf[200];
  std::snprintf(buf, sizeof(buf),
                "relocalised against keyframe %d (frame %d; %d feature inliers, dense residual %.1f mm): "
                "tracking from there",
                d.match_node, d.match_frame, d.inliers, 1000.0 * d.dense_rmse_m);
  out->events.push_back(buf);
  return true;
}

SlamFrameResult SlamSystem::processFrame(const RgbdFrame& frame, bool update_map) {
  SlamFrameResult out;
  const FusionMode mode = hook_.config().mode;
  const bool first = state_ == TrackingState::kInitializing;
  if (loop_ && !first) applyLoopCorrections(&out);
  if (first) update_map = true;
  SourceInputs sources;
  sources.T_W_R = reference_pose_;  // what the hook's visual estimate is relative to
  if (!first && mode == FusionMode::kAdaptive && config_.sources.enabled) {
    // The prediction is re-rendered in place by process(): its depth is kept.
    sources.reference_depth = front_end_->lastPrediction().depth.clone();
    sources.reference_level = front_end_->lastPrediction().render_level;
  }
  SE3& T_odo = sources.T_odo;
  const bool have_odo = setOdometryTarget(frame, first, &T_odo, &sources.odometry_known, &out);
  const bool planar = updatePlanarConstraint(frame, first, &out);

  SE3 guess = have_odo ? reference_pose_ * T_odo : front_end_->lastPose();
  // While lost the pose is carried on odometry alone, whose motion goes through
  // the nominal extrinsic: over a turn its tilt drifts off the plane the camera
  // moves on (1.1 deg after a 1.5 rad turn on office_loop), and a map extended
  // there would be tilted against the constraint that tracking then applies.
  // Put on the manifold, as every tracked pose is.
  if (planar && have_odo && state_ != TrackingState::kTracking) {
    guess = projectToPlanarMotion(guess, floor_.normal());
  }
  VisualFrameResult fr = front_end_->process(frame, &guess, have_odo || planar ? &hook_ : nullptr,
                                      processOptions(first, have_odo, update_map));
  out.fusion = hook_.record();
  if (fr.rejected()) {
    if (fr.status == FrameStatus::kInvalidDepth && !first) noteBlindFrame(frame, &out);
    ++stats_.frames_rejected;
    out.front_end = fr;
    out.state = state_;
    out.T_W_C = front_end_->lastPose();
    out.events.push_back(std::string("frame rejected (") + toString(fr.status) + "): " + fr.message);
    return out;
  }
  ++stats_.frames;
  if (fr.fused_at_guess) {
    ++stats_.frames_fused_at_odometry;
    std::ostringstream os;
    os.precision(2);
    os << "lost where the map holds " << 100.0 * fr.reference_coverage
       << " % of the view: fused at the odometry pose (confidence x" << config_.extend_confidence << ")";
    out.events.push_back(os.str());
  }
  if (first) {
    const OdometryQuery q = odometry_.poseAt(frame.timestamp_s);
    if (q.ok()) camera_odometry_.setOrigin(q.T_O_B);
    state_ = TrackingState::kTracking;
  }
  updateTrackingState(fr, first, have_odo, &out);
  if (state_ != TrackingState::kTracking) ++stats_.frames_lost;
  if (!have_odo && !out.odometry_distrusted && mode != FusionMode::kVisual && !first) ++stats_.odometry_unavailable;
  updateSources(frame, fr, sources, &out);

  out.fused = fr.fusion.measurements > 0 || fr.fusion.created > 0;
  out.T_W_C = fr.T_W_C;
  // While vision is unreliable, re-render the map at the carried pose so the
  // next frame is tracked from there (the front end keeps the last good
  // reference otherwise).
  const bool vision_ok = visionOk(fr);
  if (!vision_ok && !first && !fr.fused_at_guess) front_end_->renderReference(out.T_W_C);
  if (update_map || !vision_ok) {
    reference_pose_ = out.T_W_C;  // the front end's prediction is rendered there
    reference_time_s_ = frame.timestamp_s;
  } else {
    ++stats_.frames_track_only;  // the reference stays that of an earlier frame
  }
  if (have_odo) {
    const OdometryQuery q = odometry_.poseAt(frame.timestamp_s);
    if (q.ok() && camera_odometry_.hasOrigin()) out.T_W_C_odometry = camera_odometry_.cameraPose(q.T_O_B);
  }
  lost_frames_ = state_ == TrackingState::kLost ? lost_frames_ + 1 : 0;
  if (loop_) {
    const auto t_loop = std::chrono::steady_clock::now();
    if (!tryRelocalise(frame, have_odo, &out) && state_ == TrackingState::kTracking && fr.ok() &&
        !fr.fused_at_guess && (fr.fusion.measurements > 0 || fr.fusion.created > 0)) {
      const Eigen::Vector3d n = floor_.ready() ? floor_.normal() : Eigen::Vector3d::Zero();
      const LoopFrameInfo info = loop_->addFrame(fr.frame_index, frame.timestamp_s, out.T_W_C, frame.rgb, frame.depth,
                                                 floor_.ready() ? &n : nullptr);
      out.keyframe = info.keyframe;
    }
    out.loop_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_loop).count();
  }
  out.state = state_;
  out.front_end = fr;
  trajectory_.push_back({frame.timestamp_s, out.T_W_C});
  return out;
}

}  // namespace groundfusion
