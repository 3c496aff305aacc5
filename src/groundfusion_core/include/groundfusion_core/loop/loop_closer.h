// Loop closure and relocalisation (DESIGN.md 2.6-2.7): keyframes, place
// recognition gated by the pose, geometric and dense verification, a pose
// graph optimised with Ceres, and the corrections that move the map.
//
// The caller (SlamSystem) gives every fused, well-tracked frame to addFrame().
// A frame becomes a keyframe (a node of the pose graph) when the camera moved
// keyframe_distance_m or turned keyframe_angle_deg since the last one; the
// frames from one keyframe to the next belong to its node, and so do the
// surfels they created (their anchor frames), so a correction of the node moves
// them. Each keyframe is processed by a worker (a background thread, or inline
// when `background` is false, for deterministic offline runs):
//  1. its features: ORB keypoints with their 3D points and a global descriptor
//     (place_recognition.h), and its half-resolution depth and intensity;
//  2. a sequential edge to the previous node, the motion measured by tracking,
//     with a drift-model information (edge_* sigmas);
//  3. candidates: older keyframes (min_travel_m of travel ago) whose pose lies
//     within gate_radius_m + gate_drift * (travel since) and gate_angle_deg of
//     this one's, so a ground robot with odometry never searches blindly;
//     the most similar by the global descriptor are verified;
//  4. verification: ORB matches, RANSAC on their 3D-3D pairs, then dense
//     refinement (the tracker on the two keyframes' depth and intensity); a
//     loop is accepted when every test passes (inliers, residuals, the dense
//     estimate close to RANSAC's, the correction within the gate);
//  5. an accepted loop adds an edge and the graph is optimised (Cauchy loss on
//     loop edges, loop edges the solution cannot explain rejected, the planar
//     prior of a ground robot when the floor normal is known). The result is
//     a LoopCorrection: a world correction per node.
// The caller takes the correction between two frames (takeCorrection) and
// applies frameDelta() to every frame's pose (the map's surfels, the
// trajectory, the tracking reference). Nodes made after the graph was copied
// for the solve take the last solved node's correction.
//
// relocalise(): after tracking is lost and odometry cannot bridge the gap,
// the frame is matched against every keyframe (ranked by the global
// descriptor, no pose gate) and verified as above; the pose it returns is in
// the world of the corrections taken so far.
//
// Units: metres, radians (config angles in degrees), seconds.
// Threading: the public methods are called from one thread; the worker runs
// on its own, and the two share the keyframes under a mutex.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/loop/place_recognition.h"
#include "groundfusion_core/loop/pose_graph.h"
#include "groundfusion_core/tracking/dense_tracker.h"

namespace groundfusion {

struct LoopClosureConfig {
  bool enabled = false;
  /// Optimise on a background thread (the live system); false runs the
  /// worker inline, so that offline runs are deterministic.
  bool background = true;
  // Keyframes.
  double keyframe_distance_m = 0.3;
  double keyframe_angle_deg = 15.0;
  /// Beyond this many keyframes new ones keep their node (the pose graph and
  /// the map's anchors) but not their images and features: memory stays
  /// bounded, places first seen after that are not recognised.
  int max_keyframes = 1000;
  /// A keyframe within this distance and optical-axis angle of an older one
  /// that keeps its images (min_travel_m of travel before it: a later pass
  /// over the same place) is searched for loops, then keeps its node but not
  /// its images: the keyframes' memory follows the space mapped. 0: never.
  double redundant_distance_m = 0.15;
  double redundant_angle_deg = 10.0;
  // Candidates.
  double min_travel_m = 2.0;     // travel since a keyframe before it is a loop candidate
  double gate_radius_m = 0.3;    // position gate at zero travel
  double gate_drift = 0.05;      // the gate grows by this per metre travelled since the candidate
  double gate_angle_deg = 30.0;  // angle between the two optical axes, at most
  int max_candidates = 3;        // most similar candidates verified per keyframe
  int min_keyframes_between_loops = 3;  // after an accepted loop, keyframes before the next search
  // Verification.
  PlaceRecognitionConfig place;
  double dense_max_rmse_m = 0.015;       // dense refinement: RMS point-to-plane residual, at most
  double dense_min_inlier_ratio = 0.4;   // and this share of the pixels in agreement
  double dense_max_shift_m = 0.05;       // dense estimate within this of RANSAC's
  double dense_max_shift_deg = 3.0;
  /// A loop candidate whose images have too few features with depth (a far,
  /// textured wall beyond the depth range, a bare floor) is verified densely
  /// from the graph's estimate of the relative pose instead: twice, from that
  /// estimate and from one moved by dense_restart_m / dense_restart_deg, and
  /// accepted only when both runs pass and end within dense_agree_m /
  /// dense_agree_deg of each other (a local minimum would not). Loops only:
  /// relocalisation has no estimate and needs the features.
  bool dense_without_features = true;
  double dense_restart_m = 0.05;
  double dense_restart_deg = 2.0;
  double dense_agree_m = 0.01;
  double dense_agree_deg = 0.5;
  // The pose graph.
  double edge_sigma_m = 0.002;           // sequential edges: sigma_t = edge_sigma_m + edge_drift * distance
  double edge_drift = 0.02;
  double edge_sigma_deg = 0.2;           // sigma_r = edge_sigma_deg + edge_drift_per_rad * angle + edge_drift_deg_per_m * distance
  double edge_drift_per_rad = 0.02;
  double edge_drift_deg_per_m = 1.0;
  double loop_sigma_m = 0.01;            // loop edges
  double loop_sigma_deg = 0.5;
  bool planar_prior = true;              // when the caller gives the floor normal
  PoseGraphConfig graph;
  // Relocalisation.
  int relocalise_candidates = 5;         // most similar keyframes verified
  double relocalise_min_similarity = 0.2;  // global descriptor similarity, at least

  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

class ConfigReader;
/// Reads the `loop_closure:` keys (config/slam.yaml) from `reader` onto
/// *config and validates it.
void readLoopClosureConfig(ConfigReader& reader, LoopClosureConfig* config);

/// A world correction per node: T_W_new = delta[k] * T_W_old for the poses of
/// node k's frames; nodes from delta.size() on take delta.back().
struct LoopCorrection {
  int version = 0;             // 1, 2, ... in the order they are taken
  std::vector<SE3> delta;
  /// Per node, the pose the correction moves it from (delta[k] * before[k]
  /// is its corrected pose): the caller's own node poses must equal these.
  std::vector<SE3> before;
  PoseGraphSummary summary;
  int loop_edges = 0;          // enabled in the solved graph
  double max_shift_m = 0.0;    // the largest node translation of this correction
};

/// One verified (or refused) loop or relocalisation attempt.
struct LoopDetection {
  int query_node = -1;         // the keyframe searched for (-1: a relocalisation)
  int match_node = -1;         // the candidate keyframe
  int query_frame = -1, match_frame = -1;
  double query_time_s = 0.0, match_time_s = 0.0;
  bool accepted = false;       // verified (and, for loops, kept by the optimiser)
  bool rejected_by_graph = false;  // verified, then rejected by the pose graph's outlier test
  std::string reason;          // why refused
  SE3 T_match_query;           // measured pose of the query camera in the match's
  double similarity = 0.0;
  int inliers = 0;
  bool dense_only = false;     // verified densely from the graph's estimate (too few features)
  double dense_rmse_m = 0.0;
  double correction_m = 0.0;   // |measured - estimated| translation of the relative pose
};

struct LoopClosureStats {
  int keyframes = 0;           // nodes
  int keyframes_with_features = 0;  // keeping their images (about 0.3 MB each)
  int keyframes_redundant = 0;       // gave their images back: an older keyframe holds the place
  int candidates_verified = 0;
  int loops_accepted = 0;
  int loops_rejected_by_graph = 0;
  int corrections = 0;         // taken by the caller
  int relocalisations = 0;
  int relocalisation_attempts = 0;
  double last_optimise_ms = 0.0;
  size_t memory_bytes = 0;     // keyframe images and features
};

/// What addFrame() did.
struct LoopFrameInfo {
  bool keyframe = false;       // the frame became a node
  int node = -1;               // the node the frame belongs to
};

class LoopCloser {
 public:
  /// `camera`: the full-resolution camera of the frames; `tracker`: the
  /// front end's tracker configuration (dense refinement uses it with looser
  /// motion bounds). Validates `config`.
  LoopCloser(const LoopClosureConfig& config, const PinholeCamera& camera,
             const DenseTrackerConfig& tracker);
  ~LoopCloser();
  LoopCloser(const LoopCloser&) = delete;
  LoopCloser& operator=(const LoopCloser&) = delete;

  /// A fused, well-tracked frame (rgb CV_8UC3, depth CV_32FC1 metres) at
  /// T_W_C, in the world of the corrections taken so far. `floor_normal_W`:
  /// the floor's unit normal when known (nullptr: none).
  LoopFrameInfo addFrame(int frame_index, double timestamp_s, const SE3& T_W_C, const cv::Mat& rgb,
                         const cv::Mat& depth_m, const Eigen::Vector3d* floor_normal_W);
  /// The next correction, if the worker has one (never blocks).
  bool takeCorrection(LoopCorrection* out);
  /// The correction of frame `frame_index`'s pose under `c`.
  SE3 frameDelta(const LoopCorrection& c, int frame_index) const;
  /// The node a frame belongs to (-1: before the first keyframe).
  int nodeOf(int frame_index) const;
  /// The frame that made node `node` a keyframe (-1: no such node).
  int firstFrameOf(int node) const {
    return node >= 0 && static_cast<size_t>(node) < node_first_frame_.size() ? node_first_frame_[node] : -1;
  }

  /// Matches the frame against every keyframe; true and *T_W_C (in the
  /// world of the corrections taken) when one verifies. Runs on the caller's
  /// thread. False also while a correction waits to be taken.
  bool relocalise(const cv::Mat& rgb, const cv::Mat& depth_m, double timestamp_s, SE3* T_W_C,
                  LoopDetection* detection);

  /// Waits until the worker has processed every keyframe given so far.
  void waitIdle();
  LoopClosureStats stats() const;
  std::vector<LoopDetection> detections() const;
  /// Node poses in the world of the corrections taken so far (the keyframe
  /// trajectory), and their frame indices.
  std::vector<std::pair<int, SE3>> nodePoses() const;
  const LoopClosureConfig& config() const { return config_; }

 private:
  struct Keyframe;
  struct Job;
  void workerLoop();
  void processJob(Job& job);
  // Tries the candidates of keyframe `q`; true when a loop edge was added.
  bool searchLoop(int q);
  // Verifies `query` against keyframe `m`: d->T_match_query, and why not in
  // d->reason. `prior` (may be null): the estimated relative pose, for the
  // dense verification without features.
  bool verify(const Keyframe& query, const Keyframe& m, const SE3* prior, LoopDetection* d) const;
  // Dense refinement of T_m_q from `init`; true when it passes the tests.
  bool refine(const Keyframe& query, const Keyframe& m, const SE3& init, SE3* T_m_q, LoopDetection* d) const;
  std::shared_ptr<Keyframe> makeKeyframe(const Job& job) const;
  void publish(const PoseGraphSummary& summary);

  LoopClosureConfig config_;
  PinholeCamera camera_;
  DenseTrackerConfig refine_config_;

  // Caller-thread state.
  std::vector<int> node_first_frame_;  // per node, ascending
  SE3 last_node_pose_;                 // the last node's pose, in the caller's world
  double travel_m_ = 0.0;              // camera path length so far
  SE3 last_frame_pose_;
  bool has_last_frame_ = false;
  int taken_version_ = 0;

  // The queue, the corrections and the counts, shared with the worker
  // (mutex_, held briefly: the caller never waits for a solve).
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::condition_variable idle_cv_;
  std::deque<Job> jobs_;
  bool busy_ = false;
  bool stop_ = false;
  std::deque<LoopCorrection> ready_;  // published, not yet taken
  int published_version_ = 0;
  LoopClosureStats stats_;
  // The keyframes and the graph (data_mutex_: the worker holds it while it
  // processes a keyframe; relocalise() and the reports take it).
  mutable std::mutex data_mutex_;
  std::vector<std::shared_ptr<Keyframe>> keyframes_;  // per node (features may be empty)
  PoseGraph graph_;
  std::vector<SE3> published_pose_;   // per node: its pose in the world of the last published correction
  std::vector<LoopDetection> detections_;
  int last_loop_node_ = -1000000;
  bool has_normal_ = false;
  std::thread worker_;
};

}  // namespace groundfusion
