// The visual front end: frame checks, pyramids, frame-to-model tracking
// against the surfel map's prediction, fusion, and the next prediction. It
// knows nothing of odometry: SlamSystem (system/slam_system.h) wraps it with
// the odometry fusion, and Mapper (mapper/mapper.h) wraps that with the
// scheduling, keyframes and exports.
//
// Per frame (process()):
//  1. the frame is validated (types, sizes, timestamp order, enough valid
//     depth); a bad frame is reported in VisualFrameResult::status/message and
//     skipped, leaving map and pose untouched;
//  2. depth is range-truncated and (optionally) bilateral-filtered for the
//     tracking vertices and the normals; fusion uses the unfiltered depth;
//  3. the frame is tracked against the prediction rendered after the previous
//     frame, from the given initial guess (default: the previous pose); a
//     TrackingHook, when given, is called in every Gauss-Newton iteration;
//  4. a tracked frame is fused into the map and the map is rendered at the
//     new pose (the reference for the next frame). A frame whose tracking
//     fails is not fused; its pose is the initial guess.
// The first frame is placed at the initial guess (default identity).
// Units: metres, seconds, milliseconds for the stage times.
// Threading: not thread-safe; one caller thread. OpenMP is used inside.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/camera/rgbd_frame.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/mapping/surfel_map.h"
#include "groundfusion_core/tracking/dense_tracker.h"
#include "groundfusion_core/prediction/model_prediction.h"

namespace groundfusion {

struct VisualFrontEndConfig {
  PinholeCamera camera;  // set from the dataset / camera_info, not from YAML
  DenseTrackerConfig tracker;
  SurfelMapConfig map;
  float min_depth_m = 0.3f;  // depth outside [min, max] is treated as invalid
  float max_depth_m = 4.0f;
  bool bilateral_filter = true;       // smooth depth for tracking vertices and normals
  int bilateral_diameter_px = 5;
  float bilateral_sigma_depth_m = 0.03f;
  float bilateral_sigma_space_px = 3.0f;
  int min_valid_pixels = 2000;        // frames with less valid depth are rejected
  int normal_level = 1;  // normals of finer levels taken from this pyramid level
  /// Pyramid level whose measurements are fused into the map: 0 fuses every
  /// pixel of the input; 1 fuses the 2x2-averaged raw depth (a quarter of the
  /// pixels, surfels twice as wide, half the noise each): the map has about
  /// 4 times fewer surfels, fusion and map upkeep are ~4 times cheaper, and
  /// the prediction is still rendered at the camera's full resolution.
  int fusion_level = 1;
  /// Pyramid level the map's prediction is rendered at (its surface images;
  /// the index image for fusion stays at full resolution): 0 renders every
  /// pixel of the camera; 1 renders a quarter of them (the surfels fused at
  /// fusion_level 1 are ~2 px apart at full resolution, one per pixel at
  /// half), and the tracker's finest level is aligned against it.
  int prediction_level = 1;

  /// Throws std::invalid_argument naming the first bad field (including the
  /// tracker's, the map's and the camera's).
  void validate() const;
};

enum class FrameStatus {
  kOk,
  kTrackingFailed,        // tracked poorly: not fused, pose = initial guess
  kInvalidDepth,          // depth missing, of the wrong type, or (almost) all invalid
  kInvalidColour,         // colour missing or of the wrong type
  kSizeMismatch,          // colour / depth / camera sizes disagree
  kTimestampOutOfOrder,   // timestamp not after the previous accepted frame
};
const char* toString(FrameStatus status);

/// Wall-clock time of each stage, milliseconds.
struct StageTimes {
  double preprocess_ms = 0.0;  // checks, filtering, pyramids, vertex/normal maps
  double tracking_ms = 0.0;
  double fusion_ms = 0.0;      // fusion and map maintenance
  double prediction_ms = 0.0;  // rendering and the reference pyramid
  double total_ms = 0.0;
};

struct VisualFrameResult {
  FrameStatus status = FrameStatus::kOk;
  std::string message;
  int frame_index = -1;       // index among accepted frames, -1 if rejected
  double timestamp_s = 0.0;
  SE3 T_W_C;                  // pose (estimate, or initial guess on failure)
  bool tracked = false;       // tracking ran (false for the first frame)
  /// Tracked frames: pixels the reference prediction covers / the frame's
  /// valid depth pixels (capped at 1); how much of the view the map holds at
  /// the reference pose.
  double reference_coverage = 0.0;
  /// Tracking failed and the frame was fused at its initial guess
  /// (FrontEndProcessOptions::fuse_failed_below_coverage).
  bool fused_at_guess = false;
  TrackingResult tracking;
  FusionStats fusion;
  size_t reactivated = 0;     // inactive surfels made active after a loop closure
  SurfelMapStats map;
  StageTimes times;
  bool ok() const { return status == FrameStatus::kOk; }
  /// True when the frame was rejected before processing (map untouched).
  bool rejected() const {
    return status != FrameStatus::kOk && status != FrameStatus::kTrackingFailed;
  }
};

struct TrajectoryEntry {
  double timestamp_s = 0.0;
  SE3 T_W_C;
  bool tracked_ok = true;
};

/// What VisualFrontEnd::process() does with an accepted frame.
struct FrontEndProcessOptions {
  bool track = true;  // false: place the frame at the initial guess, untracked
  bool fuse = true;   // false: leave the map unchanged (the map is still
                      // rendered at the frame's pose for the next frame)
  /// With fuse = false only: false also skips the rendering, so the next
  /// frame is tracked against the same reference (the prediction of an
  /// earlier frame, at its pose): tracking only, for a caller that is behind
  /// real time. Ignored when the frame is fused (the map must be re-rendered).
  bool render = true;
  /// A frame whose tracking failed is fused at its initial guess, whatever
  /// `fuse` says, when the reference prediction covered less than this
  /// fraction of its valid depth pixels: the map holds (almost) nothing of
  /// the view, so only the guess can place it (a robot that drove on while
  /// vision was lost). 0: never. The status stays kTrackingFailed.
  double fuse_failed_below_coverage = 0.0;
  /// The confidence_scale of such a fusion (SurfelMap::fuse), in (0, 1].
  float fuse_failed_confidence = 0.25f;
};

/// Step 2 of process(): the preprocessed images of one frame.
struct PreprocessedFrame {
  cv::Mat depth;          // CV_32FC1 range-truncated input depth (metres, 0 = invalid)
  int valid_pixels = 0;   // pixels of `depth` in [min_depth_m, max_depth_m]
  /// Tracking pyramid (vertices from the filtered depth when bilateral_filter
  /// is on); empty when valid_pixels < min_valid_pixels.
  TrackingFrame tracking;
};

class VisualFrontEnd {
 public:
  explicit VisualFrontEnd(const VisualFrontEndConfig& config);

  using ProcessOptions = FrontEndProcessOptions;

  /// The images of `frame` against the camera (types, sizes; not the stamp):
  /// kOk, or the status process() would reject it with and why.
  FrameStatus checkImages(const RgbdFrame& frame, std::string* why) const;

  /// Processes one frame. `T_W_C_guess` (optional) is the initial guess of
  /// the pose (default: the previous pose). Never throws on bad frames.
  VisualFrameResult process(const RgbdFrame& frame, const SE3* T_W_C_guess = nullptr,
                            TrackingHook* hook = nullptr,
                            const ProcessOptions& options = ProcessOptions());

  /// Range truncation, bilateral filter and tracking pyramid of a frame that
  /// passed the checks of process() (CV_32FC1 depth, CV_8UC3 colour, sizes of
  /// config.camera). Pure function; uses OpenMP inside.
  static PreprocessedFrame preprocess(const RgbdFrame& frame, const VisualFrontEndConfig& config);

  const SurfelMap& map() const { return map_; }
  SurfelMap& mutableMap() { return map_; }
  /// One entry per accepted frame.
  const std::vector<TrajectoryEntry>& trajectory() const { return trajectory_; }
  const ModelPrediction& lastPrediction() const { return prediction_; }
  const SE3& lastPose() const { return last_pose_; }
  const VisualFrontEndConfig& config() const { return config_; }
  void reset();
  /// Re-renders the tracking reference (the prediction the next frame is
  /// tracked against) at T_W_C, e.g. the pose carried on odometry while vision
  /// failed, and makes it the last pose. The map is unchanged.
  void renderReference(const SE3& T_W_C);
  /// Applies a loop-closure correction: every accepted frame's pose (the
  /// trajectory and the last pose) T becomes delta_of_frame(index) * T and
  /// the map's surfels move with their anchor frames (the active ones now,
  /// the inactive ones over the next fused frames: SurfelMap::correctPoses);
  /// the reference keeps its images at its corrected pose (see the .cc).
  /// Once every surfel has moved, the next fused frame makes the inactive
  /// surfels it sees active again (VisualFrameResult::reactivated).
  void applyCorrection(const std::function<SE3(int)>& delta_of_frame);

 private:
  // process()'s steps.
  // Step 1: kOk when the frame can be processed (its images, checkImages(),
  // and its stamp), else the reason in *why.
  FrameStatus checkFrame(const RgbdFrame& frame, std::string* why) const;
  // Step 3: tracks against the reference from *pose; true (and *pose the
  // estimate) when the tracking succeeded, else res->status says why.
  bool trackFrame(const PreprocessedFrame& pre, TrackingHook* hook, SE3* pose,
                  VisualFrameResult* res) const;
  // Step 4: fuses the frame at `pose`.
  void fuseFrame(const RgbdFrame& frame, const PreprocessedFrame& pre, const SE3& pose,
                 int frame_index, float confidence, VisualFrameResult* res);
  // Renders the map at T_W_C: the prediction and reference of the next frame.
  void renderPrediction(const SE3& T_W_C, int frame_index);
  // Records an accepted frame (trajectory, last pose and timestamp, index).
  void acceptFrame(double timestamp_s, const SE3& pose, bool tracked_ok, VisualFrameResult* res);

  VisualFrontEndConfig config_;
  DenseTracker tracker_;
  SurfelMap map_;
  ModelPrediction prediction_;
  std::vector<PredictionLevel> reference_;
  std::vector<TrajectoryEntry> trajectory_;
  SE3 last_pose_;
  double last_timestamp_s_ = 0.0;
  int next_frame_index_ = 0;
  bool reactivate_after_correction_ = false;  // applyCorrection() happened; see process()
};

}  // namespace groundfusion
