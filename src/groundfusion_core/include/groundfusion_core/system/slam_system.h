// The SLAM system of DESIGN.md 2.2-2.4: dense frame-to-model tracking
// (VisualFrontEnd) with the base odometry turned into camera motions through
// the extrinsic and fused in every Gauss-Newton iteration (OdometryFusionHook),
// plus tracking-failure detection and recovery.
//
// Per frame:
//  1. odometry: the base poses at the reference time (the frame the current
//     prediction was rendered for) and at the frame time are interpolated from
//     the OdometryBuffer; their camera motion T_odo is the initial guess (all
//     modes but `visual`) and the fusion target. If odometry is unavailable
//     (none yet, stale, a gap, a jump, time going backwards) the frame is
//     tracked visually and the result says so (odometry_message);
//  2. tracking: `odometry` mode places the frame at the odometry pose without
//     tracking; the other modes track with the hook;
//  3. failure: a frame whose tracking fails (too few inliers, degenerate,
//     excessive motion) puts the system in kLost. While lost, poses are carried
//     on odometry (or kept, without odometry), nothing is fused into the map,
//     and the map is re-rendered at the carried pose so that the next frame is
//     tracked from there. `recover_after_frames` consecutive good frames
//     re-acquire tracking (kTracking again); frames tracked well while
//     recovering are not fused either. Every failure and recovery is counted
//     and reported in the frame result (events).
//  4. planar constraint (fusion.planar_weight > 0, modes that track with
//     odometry): the floor is fitted in each depth image near where the
//     extrinsic expects it (then in every planar_fit_every_frames-th frame);
//     once planar_min_frames fits agree, their mean normal defines the
//     manifold the tracked poses are constrained to (planar_motion.h), from
//     then on also in frames without floor or odometry.
//  5. sources (adaptive mode, fusion/source_monitor.h): the visual and the
//     odometry motion since the previous frame are compared on its depth
//     image; a frame whose images convict the odometry (wheel slip, a base
//     held while its wheels turn, a base carried) starts a fault during which
//     the odometry is not fused; a camera blind while the wheels stand still
//     is a lift, after which the map is not extended at a guessed pose until
//     vision re-acquires it. The faults are in the result (faults, events).
// Units: metres, radians, seconds. Threading: not thread-safe; one caller.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "groundfusion_core/fusion/odometry_fusion.h"
#include "groundfusion_core/fusion/source_monitor.h"
#include "groundfusion_core/io/trajectory_io.h"
#include "groundfusion_core/loop/loop_closer.h"
#include "groundfusion_core/odometry/camera_odometry.h"
#include "groundfusion_core/odometry/odometry_buffer.h"
#include "groundfusion_core/pipeline/visual_front_end.h"

namespace groundfusion {

struct SlamSystemConfig {
  VisualFrontEndConfig front_end;
  FusionConfig fusion;
  OdometryBufferConfig odometry;
  int recover_after_frames = 3;  // consecutive good frames to leave kLost
  /// While lost, with the pose carried on odometry: a frame that vision cannot
  /// track and of whose view the map holds less than this fraction (at the
  /// carried pose) is fused there, so that the map extends under a robot that
  /// drove on and tracking can re-acquire on it; without this a robot that
  /// left the mapped area while lost stayed lost. [0, 1], 0: never.
  double extend_below_coverage = 0.3;
  /// The confidence scale of those frames' measurements, (0, 1]: their surfels
  /// need 1 / this as many observations to become stable, and unstable ones
  /// that nothing confirms are removed by the map's unstable timeout.
  double extend_confidence = 0.25;
  /// Which source is wrong (the `sources:` block of fusion.yaml); adaptive mode.
  SourceMonitorConfig sources;
  /// Loop closure and relocalisation (loop/loop_closer.h; the `loop_closure:`
  /// block of slam.yaml); off unless enabled.
  LoopClosureConfig loop;
  /// While lost without a usable odometry motion (none, or the base lifted),
  /// relocalisation is tried on every this-many-th frame.
  int relocalise_every_frames = 3;
  /// Validates every part; throws std::invalid_argument naming the field.
  void validate() const;
};

/// Loads the `fusion:`, `odometry:` and `recovery:` sections of a YAML file
/// (config/fusion.yaml) onto `config`; the tracker/map sections are read by
/// loadVisualFrontEndConfig. Throws ConfigError (a std::runtime_error) naming the
/// file, line, key and what was expected, and then leaves `config` unchanged.
void loadFusionConfig(const std::string& path, SlamSystemConfig* config);

class ConfigReader;
/// Reads the recovery keys (the `recovery:` block of config/fusion.yaml) from
/// `reader` onto *config (absent keys keep its values).
void readRecoveryConfig(ConfigReader& reader, SlamSystemConfig* config);
/// Reads the sections of config/fusion.yaml (fusion, odometry, recovery) from
/// the file's top-level `reader` onto *config (fusion, odometry, recovery,
/// sources); unknown keys are reported by
/// reader.finish().
void readSlamSystemConfig(ConfigReader& reader, SlamSystemConfig* config);

enum class TrackingState {
  kInitializing,  // no frame yet
  kTracking,
  kLost,          // vision failed; pose carried on odometry
  kRecovering,    // vision good again, not yet for recover_after_frames frames
};
const char* toString(TrackingState state);

struct SlamFrameResult {
  VisualFrameResult front_end;   // the visual front end's result (status, health, times)
  TrackingState state = TrackingState::kInitializing;
  SE3 T_W_C;                     // the pose reported for this frame
  bool fused = false;            // the frame went into the map
  bool odometry_used = false;    // odometry gave the guess / fusion target
  std::string odometry_message;  // why odometry was not used (empty if it was)
  SE3 T_W_C_odometry;            // the odometry-only camera pose (if odometry_used)
  FusionRecord fusion;           // weight a, disagreement d, planar correction
  bool floor_found = false;      // the planar constraint found the floor in this frame
  unsigned faults = 0;           // SourceFault bits active after this frame (faultsToString)
  bool odometry_distrusted = false;  // the odometry was not fused: a fault of the base (faults)
  MotionEvidence source_evidence;    // vision's motion (a) against the odometry's (b), when compared
  std::vector<std::string> events;  // failures, recoveries, odometry problems, fault starts / ends
  bool keyframe = false;         // the frame became a loop-closure keyframe
  bool loop_corrected = false;   // a loop-closure correction was applied before this frame
  bool relocalised = false;      // the pose of this frame comes from relocalisation
  /// Loop closure's time on the caller's thread for this frame (ms): the
  /// correction applied before it, the keyframe handed over (with the
  /// worker inline, its whole processing), relocalisation. Not in
  /// front_end.times.
  double loop_ms = 0.0;
  double correction_ms = 0.0;    // of which applying a correction
};

struct SlamSystemStats {
  int frames = 0;
  int frames_rejected = 0;   // bad input, skipped
  int frames_tracked_ok = 0;
  int frames_lost = 0;       // frames spent in kLost or kRecovering
  int failures = 0;          // transitions into kLost
  int recoveries = 0;        // transitions back to kTracking
  int odometry_unavailable = 0;  // frames without usable odometry (in a fused mode)
  int odometry_events = 0;   // jumps, time resets, invalid samples
  int frames_track_only = 0; // tracked but, at the caller's request, not fused or rendered
  int floor_fits = 0;        // frames whose floor went into the planar constraint's normal
  int floor_refused = 0;     // floor fits far from the mean normal (a ramp, a low table)
  int frames_fused_at_odometry = 0;  // lost frames fused at the carried pose (extend_below_coverage)
  int frames_odometry_distrusted = 0;  // frames tracked visually during a fault of the base
  int source_faults = 0;     // wheel_slip, stuck and lifted faults started
  int loop_corrections = 0;  // loop-closure corrections applied to the map
  int relocalisations = 0;   // lost frames placed by relocalisation
  double max_correction_ms = 0.0;  // longest application of a correction (between two frames)
};

class SlamSystem {
 public:
  /// T_B_C: camera optical frame in base_footprint (the extrinsic).
  SlamSystem(const SlamSystemConfig& config, const SE3& T_B_C);

  /// The floor normal of the planar constraint (camera frame = world at the
  /// first camera); ready() once planar_min_frames fits agree.
  const FloorNormalEstimator& floorNormal() const { return floor_; }

  /// Adds an odometry sample; problems are counted and returned.
  OdometryInsertResult addOdometry(const OdometrySample& sample);
  /// Processes one frame (see the file comment). Never throws on bad frames.
  /// update_map = false tracks the frame only (for a caller behind real
  /// time): it is neither fused nor rendered, and the next frame is tracked
  /// against the same reference; the first frame, and a frame after which
  /// tracking is lost (re-rendered at the carried pose), update it anyway.
  SlamFrameResult processFrame(const RgbdFrame& frame, bool update_map = true);

  void setFusionConfig(const FusionConfig& fusion);
  const FusionConfig& fusionConfig() const { return hook_.config(); }
  void reset();

  const VisualFrontEnd& frontEnd() const { return *front_end_; }
  const SurfelMap& map() const { return front_end_->map(); }
  TrackingState state() const { return state_; }
  const SlamSystemStats& stats() const { return stats_; }
  /// Reported pose per processed frame (rejected frames are not in it).
  const std::vector<StampedPose>& trajectory() const { return trajectory_; }
  const SE3& extrinsic() const { return camera_odometry_.cameraToBase(); }
  /// The odometry received so far (addOdometry).
  const OdometryBuffer& odometry() const { return odometry_; }
  const SourceMonitor& sources() const { return monitor_; }
  /// The loop closer (nullptr when loop closure is off).
  const LoopCloser* loopCloser() const { return loop_.get(); }
  /// Waits for the loop closer's worker, then applies what it found (offline
  /// runs call this before reading the final trajectory and map).
  void finishLoopClosure();

 private:
  bool odometryMotion(double t_ref, double t_cur, SE3* T_odo, SE3* T_odo_base,
                      std::string* why) const;
  // The steps of processFrame (see the file comment).
  // *odometry_known: the motion is known even when it is not used (distrusted).
  bool setOdometryTarget(const RgbdFrame& frame, bool first, SE3* T_odo, bool* odometry_known,
                         SlamFrameResult* out);
  bool updatePlanarConstraint(const RgbdFrame& frame, bool first, SlamFrameResult* out);
  FrontEndProcessOptions processOptions(bool first, bool have_odo, bool update_map) const;
  void updateTrackingState(const VisualFrameResult& fr, bool first, bool have_odo, SlamFrameResult* out);
  // What the frame was tracked against and the odometry said, for updateSources.
  struct SourceInputs {
    SE3 T_W_R;             // the reference pose
    cv::Mat reference_depth;  // the map's prediction there (empty: none)
    int reference_level = 0;  // its pyramid level (ModelPrediction::render_level)
    bool odometry_known = false;  // the odometry motion since the reference (even if distrusted)
    SE3 T_odo;             // camera motion reference -> frame
  };
  void updateSources(const RgbdFrame& frame, const VisualFrameResult& fr, const SourceInputs& in,
                     SlamFrameResult* out);
  void noteBlindFrame(const RgbdFrame& frame, SlamFrameResult* out);
  // Loop closure: the corrections the worker found, applied between frames.
  void applyLoopCorrections(SlamFrameResult* out);
  // While lost without odometry: the pose against the keyframes; true when found.
  bool tryRelocalise(const RgbdFrame& frame, bool have_odo, SlamFrameResult* out);
  // The frame was tracked well enough to count (after a lift: with
  // sources.reacquire_inlier_ratio of its pixels in agreement).
  bool visionOk(const VisualFrameResult& fr) const;

  SlamSystemConfig config_;
  std::unique_ptr<VisualFrontEnd> front_end_;
  OdometryBuffer odometry_;
  CameraOdometry camera_odometry_;
  OdometryFusionHook hook_;
  FloorNormalEstimator floor_;
  int frames_since_floor_fit_ = 0;
  TrackingState state_ = TrackingState::kInitializing;
  int good_frames_ = 0;
  double reference_time_s_ = 0.0;  // time of the frame the reference was rendered for
  SE3 reference_pose_;             // T_W_R
  SlamSystemStats stats_;
  std::vector<StampedPose> trajectory_;
  SourceMonitor monitor_;
  std::unique_ptr<LoopCloser> loop_;
  int lost_frames_ = 0;  // consecutive frames in kLost (relocalisation cadence)
  // The previous processed frame, for the source monitor's comparison.
  bool has_previous_ = false;
  double previous_time_s_ = 0.0;
  SE3 previous_visual_pose_;  // T_W_C of vision's own estimate (the reported pose if none)
  bool previous_visual_valid_ = false;  // false after a blind frame
};

}  // namespace groundfusion
