#include "groundfusion_core/system/slam_system.h"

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
      floor_(config.fusion.planar_min_frames) {
  config_.validate();
  front_end_ = std::make_unique<VisualFrontEnd>(config_.front_end);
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
bool SlamSystem::setOdometryTarget(const RgbdFrame& frame, bool first, SE3* T_odo, SlamFrameResult* out) {
  SE3 T_odo_base;
  bool have_odo = false;
  if (hook_.config().mode != FusionMode::kVisual && !first) {
    have_odo = odometryMotion(reference_time_s_, frame.timestamp_s, T_odo, &T_odo_base, &out->odometry_message);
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
  options.fuse = update_map && (first || state_ == TrackingState::kTracking);
  options.render = update_map;
  const bool lost = state_ == TrackingState::kLost || state_ == TrackingState::kRecovering;
  if (lost && have_odo && update_map) {
    options.fuse_failed_below_coverage = config_.extend_below_coverage;
    options.fuse_failed_confidence = static_cast<float>(config_.extend_confidence);
  }
  return options;
}

// 3. Failure and recovery: the state machine of the file comment.
void SlamSystem::updateTrackingState(const VisualFrameResult& fr, bool first, bool have_odo, SlamFrameResult* out) {
  const bool vision_ok = fr.ok();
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

SlamFrameResult SlamSystem::processFrame(const RgbdFrame& frame, bool update_map) {
  SlamFrameResult out;
  const FusionMode mode = hook_.config().mode;
  const bool first = state_ == TrackingState::kInitializing;
  if (first) update_map = true;
  SE3 T_odo;
  const bool have_odo = setOdometryTarget(frame, first, &T_odo, &out);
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
  if (!have_odo && mode != FusionMode::kVisual && !first) ++stats_.odometry_unavailable;

  out.fused = fr.fusion.measurements > 0 || fr.fusion.created > 0;
  out.T_W_C = fr.T_W_C;
  // While vision is unreliable, re-render the map at the carried pose so the
  // next frame is tracked from there (the front end keeps the last good
  // reference otherwise).
  const bool vision_ok = fr.ok();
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
  out.state = state_;
  out.front_end = fr;
  trajectory_.push_back({frame.timestamp_s, out.T_W_C});
  return out;
}

}  // namespace groundfusion
