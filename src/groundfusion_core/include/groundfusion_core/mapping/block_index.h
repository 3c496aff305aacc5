// Spatial index of the surfel map's active surfels: a hash of cubic blocks
// (voxblox / InfiniTAM style), each holding the indices of the surfels whose
// centre fell into it when they were created.
//
// The map renders, fuses and maintains only the surfels of the blocks that
// intersect the view frustum (plus the blocks it touched or that hold
// unconfirmed surfels), so the per-frame cost follows the view, not the map;
// a block is the unit of the active window (a block unseen for the window
// leaves the active map whole).
//
// Surfels move a little as they are fused (a few millimetres), so a block's
// culling box is its cube padded by `padding_m`. Indices are those of the
// map's dense active arrays; when the map moves surfel `from` into slot `to`
// (swap removal) it calls renumber(from, to) after detaching `to`.
//
// Not thread-safe; call from one thread.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {

/// A pinhole camera's view volume: the world-to-camera transform, the
/// intrinsics of a width x height image, and the depth range [near_m, far_m]
/// (far_m <= 0: unbounded).
struct ViewFrustum {
  Eigen::Matrix3f R_C_W = Eigen::Matrix3f::Identity();
  Eigen::Vector3f t_C_W = Eigen::Vector3f::Zero();
  float fx = 1, fy = 1, cx = 0, cy = 0;
  int width = 0, height = 0;
  float near_m = 0.0f, far_m = 0.0f;

  /// The view volume of `camera` at pose T_W_C over depths [near_m, far_m].
  static ViewFrustum of(const PinholeCamera& camera, const SE3& T_W_C, float near_m, float far_m);

  /// False only if the axis-aligned box [lo, hi] (world) lies entirely
  /// outside one of the frustum's planes: conservative, a box that is
  /// reported visible may still project outside the image.
  bool mayIntersect(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) const;
};

class SurfelBlockIndex {
 public:
  struct Block {
    Eigen::Vector3i key = Eigen::Vector3i::Zero();
    std::vector<int32_t> members;  // active surfel indices
    int last_frame = -1;           // newest frame that fused or created one of its surfels
    bool has_unstable = false;     // may hold unstable surfels (created or penalised)
    uint8_t touched = 0;           // fused into this frame (set with touch())
  };

  explicit SurfelBlockIndex(float block_size_m = 0.5f, float padding_m = 0.1f);

  float blockSize() const { return block_size_m_; }
  Eigen::Vector3i keyOf(float x, float y, float z) const;

  /// Adds surfel `surfel` (== size(), the next index) at p; returns its block.
  int32_t add(int32_t surfel, float x, float y, float z);
  /// Takes surfel `surfel` out of its block (an emptied block is freed).
  void detach(int32_t surfel);
  /// The surfel at index `from` is now at index `to` (`to` detached before).
  void renumber(int32_t from, int32_t to);
  /// Drops the per-surfel entries from n on (after the map shrank to n).
  void truncate(size_t n);

  int32_t blockOf(int32_t surfel) const { return block_of_[surfel]; }
  Block& block(int32_t id) { return blocks_[id]; }
  const Block& block(int32_t id) const { return blocks_[id]; }
  /// Marks the block of `surfel` as fused into this frame (thread-safe
  /// against other touch() calls).
  void touch(int32_t surfel) {
    __atomic_store_n(&blocks_[block_of_[surfel]].touched, uint8_t(1), __ATOMIC_RELAXED);
  }
  /// The ids of the blocks in use, ascending.
  std::vector<int32_t> blockIds() const;
  /// Appends to *out the ids (ascending) of the blocks whose padded box may
  /// intersect f.
  void visibleBlocks(const ViewFrustum& f, std::vector<int32_t>* out) const;
  /// The padded culling box of a block.
  void bounds(int32_t id, Eigen::Vector3f* lo, Eigen::Vector3f* hi) const;

  size_t blockCount() const { return lookup_.size(); }
  size_t surfelCount() const { return block_of_.size(); }
  size_t bytesUsed() const;
  void clear();

 private:
  struct KeyHash {
    size_t operator()(const Eigen::Vector3i& k) const {
      return (static_cast<size_t>(k.x()) * 73856093u) ^ (static_cast<size_t>(k.y()) * 19349663u) ^
             (static_cast<size_t>(k.z()) * 83492791u);
    }
  };
  struct KeyEq {
    bool operator()(const Eigen::Vector3i& a, const Eigen::Vector3i& b) const { return a == b; }
  };

  float block_size_m_, inv_block_size_, padding_m_;
  std::vector<Block> blocks_;
  std::vector<int32_t> free_blocks_;
  std::unordered_map<Eigen::Vector3i, int32_t, KeyHash, KeyEq> lookup_;
  std::vector<int32_t> block_of_;     // per surfel
  std::vector<int32_t> pos_in_block_; // per surfel: its place in members
  // add()'s cache of the last block (consecutive pixels share blocks).
  Eigen::Vector3i last_key_ = Eigen::Vector3i::Constant(INT32_MIN);
  int32_t last_block_ = -1;
};

}  // namespace groundfusion
