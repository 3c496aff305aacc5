// The mapping runtime that the robot's nodelet and the offline run_dataset
// both drive: it owns the SlamSystem (tracking, odometry fusion, failure and
// recovery), the keyframes, the placement of the map in the map frame, and the
// policy around them, so that a dataset gives the robot's outputs.
//
// Per frame (process()):
//  1. checks: the images against the running map's camera (types, sizes,
//     frame name), before anything else, so that a bad frame changes nothing;
//  2. time: a stamp not after the last processed frame is refused (out of
//     order, duplicated, stale). Time restarting (a looping bag, a restarted
//     simulator) resets the map, but only when more than one message says so
//     (see MapperConfig::time_reset_back_s); the before-reset hook is called
//     first, so that a driver can save the map;
//  3. the first frame of a map starts the SlamSystem with its camera and the
//     extrinsic (setExtrinsic; the camera's size and frame may not change
//     afterwards);
//  4. odometry: the pose at the frame's stamp from the samples given to
//     addOdometry(). In a fused mode a frame without it is, before the map's
//     first frame and for odometry_startup_wait_s of image time, a wait for
//     the base's first odometry (kWaitingForOdometry); after that it is
//     refused when require_odometry, else tracked visually;
//  5. the frame goes through the SlamSystem (with update_map = false it is
//     tracked only: see shouldUpdateMap);
//  6. a fused frame far enough from the last keyframe becomes one; the camera
//     pose goes into the map frame, and with odometry at the stamp the
//     map -> odom correction is updated.
// The map frame is the odometry frame at the map's first frame (z up, on the
// floor) when the extrinsic is known (setExtrinsic(T, true)); otherwise the
// first camera frame. reset() starts a new map at the current map -> odom
// correction, so the map frame does not jump.
// Units: metres, radians, seconds. Threading: not thread-safe; one caller at
// a time (a driver serialises process(), snapshot() and the setters).
#pragma once

#include <deque>
#include <functional>
#include <memory>
#include <limits>
#include <string>
#include <vector>

#include "groundfusion_core/io/json_writer.h"
#include "groundfusion_core/mapper/keyframe_store.h"
#include "groundfusion_core/mapper/map_export.h"
#include "groundfusion_core/mapper/map_snapshot.h"
#include "groundfusion_core/system/slam_system.h"

namespace groundfusion {

/// When a live driver tracks frames without updating the map to keep up with
/// the camera, and how many frames it may queue.
struct SchedulingConfig {
  /// A frame whose processing starts more than this after it arrived (the
  /// previous one took longer than the camera period) is tracked only, not
  /// fused nor rendered; <= 0: every frame updates the map.
  double track_only_backlog_s = 0.010;
  int max_track_only_frames = 8;   // then a frame updates the map whatever the backlog
  /// Frames waiting for processing; a frame arriving at a full queue drops
  /// the oldest. Fifteen absorb the bursts of a loaded machine.
  int max_queued_frames = 15;

  void validate() const;  // throws std::invalid_argument naming the field
};

struct MapperConfig {
  SlamSystemConfig system;
  KeyframeConfig keyframes;
  SchedulingConfig scheduling;
  MapExportConfig exports;
  /// In a fused mode (all but `visual`), a frame without odometry at its
  /// stamp is refused (true) or tracked visually (false).
  bool require_odometry = true;
  /// Before a map's first frame, frames without odometry are a wait for the
  /// base's first odometry for this long of image time, then refused.
  double odometry_startup_wait_s = 2.0;
  /// A frame stamped more than this before the last processed frame is a
  /// candidate for time restarting. It resets the map when the driver's clock
  /// went back too (MapperInput::clock_s), or when time_reset_confirm_frames
  /// such frames come in a row, each after the one before; otherwise it is a
  /// stale frame, refused like any frame not after the last one.
  double time_reset_back_s = 1.0;
  int time_reset_confirm_frames = 3;
  /// A frame stamped more than this after the driver's clock (when it has
  /// one) is refused: taken, it would make every later frame look stale.
  double max_future_s = 1.0;

  void validate() const;  // throws std::invalid_argument naming the field
};

/// One frame as a driver hands it over.
struct MapperInput {
  RgbdFrame frame;            // stamp, CV_8UC3 RGB colour, CV_32FC1 depth in metres
  PinholeCamera camera;       // of the depth image (registered to the colour)
  std::string camera_frame;   // the images' frame name (may be empty offline)
  /// The driver's clock when the frame is handed over (ROS time, simulated or
  /// not), in the stamps' time base; NaN when there is none (offline).
  double clock_s = std::numeric_limits<double>::quiet_NaN();
  bool update_map = true;     // false: track only (shouldUpdateMap)
  /// Why the driver had no odometry sample to give for this stamp (e.g. the
  /// TF lookup's error); added to the message when odometry is missing.
  std::string odometry_problem;
};

enum class MapperFrameStatus {
  kProcessed,           // went through the SlamSystem (tracked, or placed while lost)
  kWaitingForOdometry,  // skipped: the map's first frame waits for odometry
  kRejected,            // skipped: bad input, time order, no odometry; map untouched
};
const char* toString(MapperFrameStatus status);

/// Something worth telling the user, with how loudly; `throttle`: repeated
/// every frame while it lasts (print it at most now and then).
struct MapperEvent {
  enum class Level { kInfo, kWarning, kError };
  Level level = Level::kInfo;
  std::string text;
  bool throttle = false;
};

struct MapperFrameResult {
  MapperFrameStatus status = MapperFrameStatus::kRejected;
  std::string problem;              // why it was skipped (empty when processed)
  std::vector<MapperEvent> events;
  bool map_started = false;         // this frame started a map
  bool map_reset = false;           // time restarted: the map was reset before this frame
  SlamFrameResult slam;           // when processed
  SE3 T_map_C;                      // when processed: the camera in the map frame
  bool odometry_at_frame = false;   // odometry had a pose at the stamp
  SE3 T_O_B;                        // that pose
  SE3 T_map_odom;                   // when odometry_at_frame: map -> odom after this frame
  bool keyframe_added = false;

  bool processed() const { return status == MapperFrameStatus::kProcessed; }
};

/// Counts since the Mapper was made (across map resets).
struct MapperStats {
  unsigned long frames_in = 0;          // given to process()
  unsigned long frames_processed = 0;
  unsigned long frames_rejected = 0;
  unsigned long frames_waiting_for_odometry = 0;
  unsigned long frames_track_only = 0;  // processed with update_map = false
  unsigned long frames_dropped = 0;     // dropped by the driver's queue (noteDropped)
  unsigned long failures = 0;           // tracking lost
  unsigned long recoveries = 0;         // tracking re-acquired
  unsigned long map_resets = 0;         // by reset() or time going back
};

class Mapper {
 public:
  /// Throws std::invalid_argument naming the field of a bad config.
  explicit Mapper(const MapperConfig& config);

  /// The camera in the base frame, for the next map start. `known` false:
  /// no extrinsic exists (a handheld dataset), the map frame is the first
  /// camera's and the grid is not exported.
  void setExtrinsic(const SE3& T_B_C, bool known = true);
  bool hasExtrinsic() const { return has_extrinsic_; }
  /// A map is running (its SlamSystem exists); the extrinsic is fixed until reset().
  bool running() const { return system_ != nullptr; }

  /// An odometry sample (base in the odom frame). Returns the buffer's
  /// verdict (jumps, time going back, duplicates), which the caller reports.
  /// A sample more than time_reset_back_s before the last processed frame is
  /// kept aside (for the next map, should time have restarted), not given to
  /// the running map's buffer.
  OdometryInsertResult addOdometry(const OdometrySample& sample);

  /// Called when time restarted, before the map is reset (the map is still
  /// there, e.g. to save it); `why` says what was seen.
  using BeforeResetHook = std::function<void(const Mapper& mapper, const std::string& why)>;
  void setBeforeTimeReset(BeforeResetHook hook) { before_time_reset_ = std::move(hook); }

  /// Processes one frame (see the file comment). Never throws on bad input.
  MapperFrameResult process(const MapperInput& input);

  /// Whether a frame that waited backlog_s in the driver's queue should
  /// update the map (SchedulingConfig): false while behind, at most
  /// max_track_only_frames in a row.
  bool shouldUpdateMap(double backlog_s) const;
  /// Frames the driver's queue dropped (counted in the stats).
  void noteDropped(unsigned long n) { stats_.frames_dropped += n; }
  /// Counts a frame the driver could not even convert (bad encoding): a
  /// rejected frame in the stats.
  void noteRejected() {
    ++stats_.frames_in;
    ++stats_.frames_rejected;
  }

  /// Drops the map, keyframes and trajectory; the next frame starts a new map
  /// at the current map -> odom correction.
  void reset();
  /// Waits for loop closure's worker and applies its last corrections to the
  /// map and the keyframes (offline runs, before the final map is read).
  void finishLoopClosure();
  /// Validates (std::invalid_argument) and applies new fusion parameters,
  /// also to the running map.
  void setFusionConfig(const FusionConfig& fusion);

  /// A copy of the map (surfels only when with_surfels; the stable ones, or
  /// all with stable_only = false; the trajectory only when with_trajectory:
  /// one pose a frame, it grows with the run).
  MapSnapshot snapshot(bool with_surfels, bool stable_only = true, bool with_trajectory = true) const;
  /// The mapper's fields of a summary (mode, frame counts, tracking, map size).
  void addSummary(JsonObject* json) const;
  /// saveMap() of snapshot(true) with the exports' config, and summary.json
  /// (addSummary) beside the maps. Never throws.
  SaveResult save(const std::string& directory) const;

  const MapperConfig& config() const { return config_; }
  const MapperStats& stats() const { return stats_; }
  /// The running map's system (nullptr before the first frame and after a reset).
  const SlamSystem* system() const { return system_.get(); }
  const KeyframeStore& keyframes() const { return keyframes_; }
  const SE3& T_map_W() const { return T_map_W_; }
  const SE3& T_map_odom() const { return T_map_odom_; }
  const SE3& extrinsic() const { return T_B_C_; }
  /// A frame was processed since the last reset, and its stamp.
  bool hasProcessedFrame() const { return has_last_stamp_; }
  double lastStamp() const { return last_stamp_s_; }

 private:
  bool checkInput(const MapperInput& input, MapperFrameResult* result);
  bool checkTime(const MapperInput& input, MapperFrameResult* result);
  bool startSystem(const MapperInput& input, MapperFrameResult* result);
  bool checkOdometry(const MapperInput& input, const OdometryQuery& q, MapperFrameResult* result);
  void reportSystemEvents(const SlamFrameResult& r, MapperFrameResult* result);
  void reject(const std::string& why, MapperFrameResult* result);
  // After a loop-closure correction: the keyframes take their frames' new poses.
  void reposeKeyframes();

  MapperConfig config_;
  std::unique_ptr<SlamSystem> system_;
  KeyframeStore keyframes_;
  SE3 T_B_C_;
  bool has_extrinsic_ = false, extrinsic_known_ = false;
  bool map_level_ = false;         // the running map's frame is level
  PinholeCamera camera_;           // of the running map
  std::string camera_frame_;
  std::deque<OdometrySample> early_odometry_;  // received before the system started
  std::deque<OdometrySample> stale_odometry_;  // from before the last frame (time_reset_back_s)
  int stale_run_ = 0;                  // stale frames in a row, each after the one before
  double stale_last_s_ = 0.0;          // the last of them
  BeforeResetHook before_time_reset_;
  SE3 T_map_W_, T_map_odom_;
  double last_stamp_s_ = 0.0;          // last processed frame (when has_last_stamp_)
  bool has_last_stamp_ = false;
  double odometry_wait_start_s_ = -1;  // first frame that waited for odometry (< 0: none)
  int track_only_run_ = 0;
  TrackingState logged_state_ = TrackingState::kInitializing;
  unsigned long failures_base_ = 0, recoveries_base_ = 0;  // of systems before a reset
  MapperStats stats_;
};

}  // namespace groundfusion
