// Surfel map for dense RGB-D SLAM on a CPU (ElasticFusion-style).
//
// Each surfel has a position and normal (world frame, metres), a colour (RGB,
// 0..255), a radius (metres), a confidence (sum of measurement weights), the
// times and frame indices it was first and last seen, and the frame it is
// anchored to (the frame that created it). Storage is structure-of-arrays.
//
//  - fuse(): merges a frame taken at pose T_W_C. Pixels are associated with
//    surfels through the index image of the prediction rendered for tracking
//    this frame (a +-1 px search); an associated surfel is updated by a
//    confidence-weighted average, each surfel taking at most one pixel per
//    frame; unmatched pixels create new, unstable surfels. Afterwards surfels
//    that the new depth sees through (free-space violations) are penalised or
//    removed, unstable surfels not confirmed within a timeout are removed as
//    outliers, and surfels unseen for `active_window_frames` move from the
//    active window to inactive storage.
//  - predict(): renders the active window into a camera (z-buffered disc
//    splats sized by the surfel radii; per-pixel depth is the ray/surfel-plane
//    intersection; of the surfels on a pixel's nearest surface the most
//    confident is taken) giving depth, vertices, normals and intensity, plus
//    an index map of the surfel centres (point-rendered).
//  - correctPoses(): moves every surfel rigidly with the corrected pose of its
//    anchor frame (for loop closure); first/last-seen times are also kept for
//    an embedded deformation graph.
//
// The active surfels are indexed by blocks of space (SurfelBlockIndex, cubes
// of `block_size_m`): predict() renders only the blocks in the view frustum,
// and fuse()'s maintenance visits only the blocks in view, fused into, or
// holding unconfirmed surfels; a surfel removed from the active arrays takes
// the last one's place (no compaction). The active window is a property of
// blocks: a block none of whose surfels was fused for `active_window_frames`
// moves to inactive storage whole. The per-frame cost is then a function of
// the view (and of the number of active blocks, a hash walk), not of the map.
//
// Memory is bounded by `max_surfels` (active + inactive, ~80 B each with the
// index): when full, the oldest inactive surfels (those that left the active
// window first, i.e. the places seen longest ago) are dropped first, a 32nd
// of the inactive storage at a time, then new surfels are refused. Unstable surfels not confirmed within
// `unstable_timeout_frames` and surfels the depth sees through are removed.
//
// Threading: not thread-safe, not even predict() (it reuses scratch buffers);
// call from one thread. fuse() and predict() use OpenMP internally.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/mapping/block_index.h"
#include "groundfusion_core/prediction/model_prediction.h"

namespace groundfusion {

struct SurfelMapConfig {
  int max_surfels = 4000000;          // active + inactive capacity
  float confidence_stable = 4.0f;     // surfels below this are unstable
  // Both counted in fused frames (frames tracked without fusing, as the ROS
  // nodelet does when it falls behind, do not age the map).
  int unstable_timeout_frames = 20;   // unconfirmed unstable surfels removed after this
  int active_window_frames = 200;     // unseen longer than this -> inactive storage
  float min_depth_m = 0.3f;           // fusion depth range
  float max_depth_m = 4.0f;
  float weight_sigma = 0.6f;          // radial measurement weight exp(-g^2 / 2 sigma^2)
  float radius_scale = 1.0f;          // radius = scale * z / f / |cos(view angle)|; 1.41 (EF) drifts more on office_loop
  float max_radius_m = 0.05f;
  float min_view_cosine = 0.3f;       // measurements more oblique than this are skipped
  /// Depth noise model sigma(z) = a + b (z - 0.4)^2 (metres), used by the
  /// association and free-space thresholds.
  float depth_noise_a_m = 0.0012f;
  float depth_noise_b_per_m = 0.0019f;
  float association_sigmas = 3.0f;
  float association_min_distance_m = 0.01f;
  /// Normal angle gate at zero noise; widened by atan(sigma(z) f / 4 z) for
  /// the noise of normals of far depth.
  float association_max_angle_deg = 30.0f;
  float max_fuse_radius_ratio = 1.5f;  // attributes not averaged from much coarser views
  /// Pixels that lost their surfel to a better pixel try the untaken
  /// neighbours in a second claim round. Off: fusion ~35 % cheaper, office 300
  /// ATE 0.055 cm, drift 0.14 %, TUM 0.432 cm (on: 0.072 cm, 0.19 %, 0.428 cm),
  /// but fewer fused measurements: the prediction test then has one pixel at
  /// 6 sigma (a surfel from the noise tail), so it stays on by default.
  bool association_second_round = true;
  /// Round 1 takes the surfel at the pixel's own index-map pixel without
  /// searching the 3x3 neighbourhood when it passes every gate with a
  /// lateral score (lateral distance / radius, squared) below this. 0: always
  /// search the 3x3 (office 300 ATE 0.068 cm, drift 0.188 %, TUM 0.425 cm);
  /// 0.5: ATE 0.071 cm, drift 0.201 %, TUM 0.422 cm, more pixels fused, round
  /// 1 ~20 % fewer CPU samples; 1.0: prediction test has a pixel at 5.8 sigma.
  float association_centre_accept_score = 0.5f;
  /// A measurement beyond association_sigmas but within this many sigmas of
  /// a surfel that passes the normal and lateral tests is the tail of the
  /// depth noise about it: it is neither fused nor made a new surfel (which
  /// would sit ~3 sigma off the surface). <= association_sigmas disables.
  float noise_tail_sigmas = 6.0f;
  float free_space_sigmas = 6.0f;
  float free_space_min_margin_m = 0.03f;
  float free_space_penalty = 1.0f;     // confidence removed from a stable violator
  int max_splat_half_px = 1;           // splat footprint cap, (2h+1)^2 pixels
  /// predict(): a pixel that no disc within max_splat_half_px covers takes
  /// the discs of centres up to this many pixels away (footprint cap of that
  /// fallback). Fusion at half resolution puts centres ~2 px apart, many on
  /// pixel boundaries, so that a pixel's nearest centre can be 2 pixels away
  /// in the index grid. <= max_splat_half_px disables; at most 8.
  int hole_fill_half_px = 2;
  bool render_unstable = true;         // unstable surfels also rendered in predict()
  /// predict(): surfels within 5 mm + this many depth-noise sigmas behind the
  /// nearest one at a pixel are one surface, of which the most confident is
  /// rendered (so the noise-tail surfels fusion creates do not show through).
  float render_surface_sigmas = 6.0f;
  /// predict(): the intensity of a pixel is the mean of the discs on its
  /// surface that cover it, weighted by 1 - (distance from the disc's
  /// centre / radius)^2 (false: the colour of the most confident disc, the
  /// one whose depth and normal are rendered). Choosing by confidence shifts
  /// the texture towards the surfels seen longest, which during a turn lie
  /// on the side the camera turns away from: the photometric term then
  /// over-estimates the rotation.
  bool blend_colour = true;
  /// predict(): disc radius floor in pixels (fills the gaps between centres).
  float min_splat_radius_px = 1.5f;
  /// Edge of the spatial index's blocks (metres): the unit of view culling
  /// and of the active window.
  float block_size_m = 0.5f;
  /// predict(): surfels farther than this from the camera are not rendered
  /// (metres; 0: no limit).
  float render_max_depth_m = 0.0f;
  /// A deferred correction (correctPoses) moves this many inactive surfels
  /// per fused frame, >= 1.
  int inactive_correction_chunk = 250000;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

class ConfigReader;
/// Reads the map's keys (the `map:` block of config/tracking.yaml) from
/// `reader` onto *config (absent keys keep its values) and validates it.
/// Throws ConfigError naming the file, line and key.
void readSurfelMapConfig(ConfigReader& reader, SurfelMapConfig* config);

/// Structure-of-arrays surfel storage.
struct SurfelArray {
  std::vector<float> px, py, pz;         // position, world, metres
  std::vector<float> nx, ny, nz;         // unit normal, world
  std::vector<float> red, green, blue;   // colour 0..255
  std::vector<float> radius_m, confidence;
  std::vector<double> first_seen_s, last_seen_s;
  std::vector<int32_t> first_frame, last_frame, anchor_frame;

  size_t size() const { return px.size(); }
  void resize(size_t n);
  void clear() { resize(0); }
  /// Keeps the entries with keep[i] != 0, in order.
  void compact(const std::vector<uint8_t>& keep);
  /// Appends entry i of `other`.
  void append(const SurfelArray& other, size_t i);
  /// Removes the first n entries.
  void eraseFront(size_t n);
  /// Copies entry `from` over entry `to`.
  void moveEntry(size_t from, size_t to);
  /// Entry k of the result is entry order[k] of `src` (this becomes a
  /// permuted copy; the fields are gathered on all threads).
  void gather(const SurfelArray& src, const std::vector<int32_t>& order);
  size_t capacity() const { return px.capacity(); }
  /// Room for n entries: grows the arrays to max(n, 1.25 x size) when they
  /// are too small (a quarter of headroom, not the doubling of push_back).
  void reserveFor(size_t n);
  /// Releases capacity beyond 1.25 x size once it exceeds 2 x size (+ 4096):
  /// the memory follows the surfels held, not the most ever held.
  void fitCapacity();
  size_t bytesUsed() const;  // allocated capacity of all arrays
  static constexpr size_t kBytesPerSurfel = 11 * sizeof(float) + 2 * sizeof(double) +
                                            3 * sizeof(int32_t);
};

/// Per-call counts of fuse().
struct FusionStats {
  int measurements = 0;   // pixels with a usable measurement
  int fused = 0;          // merged into an existing surfel
  int covered = 0;        // associated but the surfel took another pixel
  int noise_tail = 0;     // beyond the association gate, within noise_tail_sigmas
  int created = 0;        // new surfels
  int refused = 0;        // new surfels refused (map full)
  int removed_outliers = 0;
  int removed_free_space = 0;
  int moved_inactive = 0;
  int dropped_inactive = 0;  // oldest inactive dropped to stay within max_surfels
  bool associated = false;   // the prediction's index map was usable
};

struct SurfelMapStats {
  size_t active = 0, inactive = 0, stable_active = 0;
  size_t active_blocks = 0;  // blocks of the spatial index holding active surfels
  size_t memory_bytes = 0;   // bytes allocated by surfel storage, the index and frame poses
  size_t max_surfels = 0;
};

class SurfelMap {
 public:
  explicit SurfelMap(const SurfelMapConfig& config);

  /// Fuses a frame: `vertices` and `normals` (CV_32FC3, camera coordinates,
  /// NaN invalid) and `rgb` (CV_8UC3) of one size, `camera` their intrinsics,
  /// taken at T_W_C. `association` is the prediction rendered from this map
  /// for tracking the frame (nullptr or stale: no association, everything is
  /// new). Frame indices must increase. `confidence_scale` in (0, 1]
  /// multiplies every measurement's weight (its share of the averages and the
  /// confidence it adds): below 1 for a frame placed by a less trusted pose.
  /// Throws std::invalid_argument on malformed images (the pipeline validates
  /// frames before calling) or a scale outside (0, 1].
  FusionStats fuse(const cv::Mat& vertices, const cv::Mat& normals, const cv::Mat& rgb,
                   const PinholeCamera& camera, const SE3& T_W_C, double timestamp_s,
                   int frame_index, const ModelPrediction* association,
                   float confidence_scale = 1.0f);

  /// Renders the active surfels into `camera` at T_W_C (see the class
  /// comment). With render_level > 0 the surface images (vertices, normals,
  /// intensity, depth) are rendered at camera.level(render_level), a quarter
  /// of the pixels per level, while the index image for fusion's association
  /// stays at `camera`'s resolution. Throws std::invalid_argument for a
  /// render_level outside [0, 3].
  ModelPrediction predict(const PinholeCamera& camera, const SE3& T_W_C,
                          int render_level = 0) const;

  /// Moves surfels anchored to the frames in `corrected_T_W_C` (frame index ->
  /// new pose) by new * old^-1, and records the new poses. With
  /// defer_inactive the active surfels move at once and the inactive ones
  /// (most of a large map, used by neither tracking nor fusion) over the
  /// next fused frames, `inactive_correction_chunk` at a time, so that a
  /// correction of a large map does not stall one frame by tens of
  /// milliseconds; inactiveSurfel() and reactivate() see them corrected
  /// meanwhile. A new correction first completes a pending one.
  void correctPoses(const std::map<int, SE3>& corrected_T_W_C, bool defer_inactive = false);
  /// Completes a deferred correction of the inactive surfels now.
  void finishCorrection();
  /// Inactive surfels still waiting for a deferred correction.
  size_t correctionPending() const { return pending_.end - pending_.next; }
  /// Position and normal of inactive surfel i as corrected (a deferred
  /// correction applied if it has not reached i yet).
  void inactiveSurfel(size_t i, Eigen::Vector3f* p, Eigen::Vector3f* n) const;

  /// Moves the inactive surfels that `camera` at T_W_C sees (centre in the
  /// image, depth in [min_depth_m, max_depth_m], normal facing the camera)
  /// back to the active map, their blocks counted as seen by the last fused
  /// frame: after a loop closure or a relocalisation the map seen long ago is
  /// tracked against and fused into again. Completes a deferred correction
  /// first. The last inactive surfels take the moved ones' places, so the
  /// inactive storage is only roughly in the order surfels left the window
  /// (what max_surfels drops first). Returns how many moved.
  size_t reactivate(const PinholeCamera& camera, const SE3& T_W_C);

  const SurfelArray& active() const { return active_; }
  const SurfelArray& inactive() const { return inactive_; }
  const std::map<int, SE3>& framePoses() const { return frame_poses_; }
  const SurfelBlockIndex& blockIndex() const { return blocks_; }
  SurfelMapStats stats() const;
  /// Incremented by every change of the active array (invalidates index maps).
  uint64_t generation() const { return generation_; }
  const SurfelMapConfig& config() const { return config_; }
  void clear();

 private:
  float depthSigma(float z) const {
    const float d = z - 0.4f;
    return config_.depth_noise_a_m + config_.depth_noise_b_per_m * d * d;
  }
  // Takes the active surfels at `indices` out (sorted descending, unique):
  // each takes the last one's place.
  void removeActive(const std::vector<int32_t>& indices);
  // Rebuilds the spatial index and the stable count from the active arrays.
  void rebuildIndex();
  // Lays the active arrays out block by block (blocks in key order), so that
  // a block's surfels are contiguous in memory again after removals filled
  // their places with surfels from elsewhere; then rebuilds the index.
  void reorderByBlock();
  // fuse()'s steps (surfel_map.cc), in order; then maintain().
  struct FuseFrame;  // one fuse() call's frame, association gates and scratch
  // The radial measurement weights of `camera`'s pixels (weight_lut_).
  void updateWeightLut(const PinholeCamera& camera);
  // Pass 1: the measurements and round 1 of the association; returns the
  // pixels with a measurement.
  int measureAndAssociate(const FuseFrame& f);
  // Round 1's winners take their surfels; round 2 for its losers.
  void resolveClaims(const FuseFrame& f);
  // Pass 2: the winners fused into their surfels.
  void fuseWinners(const FuseFrame& f, FusionStats* stats);
  // Pass 3: new surfels for the unmatched pixels, within max_surfels.
  void createSurfels(const FuseFrame& f, FusionStats* stats);
  // Also completes fuse()'s write-back: copies hot_'s position, normal,
  // radius and confidence of the surfels fused or created this frame to
  // active_ (fuse() writes those fields to hot_ only).
  void maintain(const cv::Mat& vertices, const PinholeCamera& camera, const SE3& T_W_C,
                int frame_index, FusionStats* stats);

  // predict()'s passes (surfel_render.cc), in order, each on render_scratch_.
  struct RenderView;  // the camera, pose and parameters of one predict() call
  // Passes 1 and 2: the most confident centre on each pixel's nearest surface.
  void zBufferCentres(const RenderView& view) const;
  // The chosen centres in camera coordinates on the padded grid.
  void layOutCentreGrid(const RenderView& view) const;
  // Unstable centres floating alone in front of a surface leave the grid.
  void dropFloatingCentres(const RenderView& view) const;
  // Pass 3: the discs covering each pixel; writes the images, returns the
  // pixels with a surface.
  int renderDiscs(const RenderView& view, ModelPrediction* pred) const;
  // The index image from passes 1 and 2 (render_level > 0).
  void writeIndex(cv::Mat* index) const;

  // Scratch of predict(), kept between calls to avoid reallocation.
  struct RenderScratch {
    std::vector<uint32_t> depth_bits;         // per pixel: nearest centre depth's float bits
    std::vector<uint64_t> choice;             // per pixel: confidence key of the chosen centre
    std::vector<int32_t> blocks;              // the blocks in view
    std::vector<int32_t> list;                // their surfels
    std::vector<int32_t> proj_pix;            // per listed surfel, -1 = not in view
    std::vector<float> proj_z;                // per listed surfel
    // The chosen centre of each pixel (camera coordinates), structure of
    // arrays on a grid padded by `pad` pixels on every side (the padding
    // never has a centre), so that pass 3 reads its neighbours without
    // bounds checks and with contiguous vector loads.
    int width = 0, height = 0, pad = -1;  // image size and padding the grid is laid out for
    std::vector<float> z;                 // centre depth, +inf = no centre
    std::vector<float> limit;             // stable centre: z - surface band; else +inf
    std::vector<float> half;              // splat half footprint, pixels
    std::vector<float> px, py;            // centre x, y (z above)
    std::vector<float> nx, ny, nz, np;    // normal and n . p
    std::vector<float> radius2;           // disc radius squared, metres^2
    std::vector<float> confidence;        // clamped to >= 0
    std::vector<float> intensity;         // [0, 1]
    std::vector<int32_t> index;           // active surfel index
  };

  // Hot geometry of the active surfels, a packed mirror of active_ (same
  // order), read by fusion's association and by predict().
  struct alignas(32) HotSurfel {
    float p[3];
    float radius_m;
    float n[3];
    float confidence;
  };
  struct Measurement {  // a pixel's measurement in the world frame
    float p[3], n[3];
    float weight, radius_m, depth_m;
  };
  struct FuseScratch {  // per pixel, kept between frames
    std::vector<int32_t> assoc, ref_px;
    std::vector<Measurement> meas;
    std::vector<float> best_score;
    std::vector<int32_t> second;     // round-1 runner-up (kNoSurfel: none)
    std::vector<float> second_score;
  };

  SurfelMapConfig config_;
  std::vector<HotSurfel> hot_;
  std::vector<uint32_t> taken_;  // per active surfel: stamp of the frame that took it
  uint32_t taken_stamp_ = 0;
  FuseScratch fuse_scratch_;
  mutable RenderScratch render_scratch_;
  SurfelArray active_;
  SurfelArray inactive_;
  SurfelBlockIndex blocks_;     // spatial index of active_
  size_t stable_active_ = 0;    // active surfels with confidence >= confidence_stable
  size_t scattered_ = 0;        // surfels moved into a removed one's place since the last reorder
  // maintain()'s scratch: the blocks it visits, their surfels, and per block
  // the range of those in `maintain_list_`.
  std::vector<int32_t> maintain_blocks_, maintain_list_, maintain_begin_;
  std::map<int, SE3> frame_poses_;
  // A deferred correction of the inactive surfels [next, end): per anchor
  // frame lo + k, the rigid motion Rs[k], ts[k] (has[k] = 0: none).
  struct PendingCorrection {
    int lo = 0;
    std::vector<Eigen::Matrix3f> Rs;
    std::vector<Eigen::Vector3f> ts;
    std::vector<uint8_t> has;
    size_t next = 0, end = 0;
    bool applies(int frame) const {
      return frame >= lo && frame < lo + static_cast<int>(has.size()) && has[frame - lo];
    }
  };
  PendingCorrection pending_;
  // Applies pending_ to inactive surfels [next, next + n).
  void advanceCorrection(size_t n);
  std::vector<uint64_t> claims_;  // scratch: per-surfel claim of fuse()
  std::vector<float> weight_lut_;  // radial measurement weight per pixel
  PinholeCamera weight_lut_camera_;
  uint64_t generation_ = 1;
  int last_frame_index_ = -1;
  // Frame indices of the most recent fused frames (newest last), enough for
  // the unstable timeout and the active window.
  std::deque<int> recent_fused_frames_;
};

}  // namespace groundfusion
