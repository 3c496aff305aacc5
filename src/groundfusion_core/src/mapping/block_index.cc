#include "groundfusion_core/mapping/block_index.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace groundfusion {

ViewFrustum ViewFrustum::of(const PinholeCamera& camera, const SE3& T_W_C, float near_m,
                            float far_m) {
  ViewFrustum f;
  const SE3 T_C_W = T_W_C.inverse();
  f.R_C_W = T_C_W.rotation().cast<float>();
  f.t_C_W = T_C_W.translation().cast<float>();
  f.fx = float(camera.fx);
  f.fy = float(camera.fy);
  f.cx = float(camera.cx);
  f.cy = float(camera.cy);
  f.width = camera.width;
  f.height = camera.height;
  f.near_m = near_m;
  f.far_m = far_m;
  return f;
}

bool ViewFrustum::mayIntersect(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) const {
  // The box's corners in the camera frame; the box is outside if all of them
  // are outside one plane. The side planes pass through the optical centre:
  // u = fx x / z + cx in [-0.5 - 1, width - 0.5 + 1] (a pixel of margin for
  // rounding), likewise v.
  const float ul = cx + 1.5f, ur = float(width) + 0.5f - cx;
  const float vt = cy + 1.5f, vb = float(height) + 0.5f - cy;
  int out_near = 0, out_far = 0, out_l = 0, out_r = 0, out_t = 0, out_b = 0;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3f w((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                            (c & 4) ? hi.z() : lo.z());
    const Eigen::Vector3f p = R_C_W * w + t_C_W;
    out_near += p.z() < near_m;
    out_far += far_m > 0.0f && p.z() > far_m;
    out_l += fx * p.x() + ul * p.z() < 0.0f;
    out_r += -fx * p.x() + ur * p.z() < 0.0f;
    out_t += fy * p.y() + vt * p.z() < 0.0f;
    out_b += -fy * p.y() + vb * p.z() < 0.0f;
  }
  return out_near < 8 && out_far < 8 && out_l < 8 && out_r < 8 && out_t < 8 && out_b < 8;
}

SurfelBlockIndex::SurfelBlockIndex(float block_size_m, float padding_m)
    : block_size_m_(block_size_m), inv_block_size_(1.0f / block_size_m), padding_m_(padding_m) {
  if (!(block_size_m > 0.0f) || !std::isfinite(block_size_m)) {
    throw std::invalid_argument("SurfelBlockIndex: block size must be > 0, got " +
                                std::to_string(block_size_m));
  }
  if (!(padding_m >= 0.0f)) {
    throw std::invalid_argument("SurfelBlockIndex: padding must be >= 0, got " +
                                std::to_string(padding_m));
  }
}

Eigen::Vector3i SurfelBlockIndex::keyOf(float x, float y, float z) const {
  // Clamped so that a wild position (a NaN is never fused) cannot overflow.
  auto k = [&](float c) {
    const float q = std::floor(c * inv_block_size_);
    return static_cast<int>(std::max(-1.0e9f, std::min(1.0e9f, q)));
  };
  return Eigen::Vector3i(k(x), k(y), k(z));
}

int32_t SurfelBlockIndex::add(int32_t surfel, float x, float y, float z) {
  if (static_cast<size_t>(surfel) != block_of_.size()) {
    throw std::logic_error("SurfelBlockIndex::add: surfel " + std::to_string(surfel) +
                           " is not the next index " + std::to_string(block_of_.size()));
  }
  const Eigen::Vector3i key = keyOf(x, y, z);
  int32_t id;
  if (last_block_ >= 0 && key == last_key_) {
    id = last_block_;
  } else {
    auto it = lookup_.find(key);
    if (it != lookup_.end()) {
      id = it->second;
    } else {
      if (!free_blocks_.empty()) {
        id = free_blocks_.back();
        free_blocks_.pop_back();
        blocks_[id] = Block();
      } else {
        id = static_cast<int32_t>(blocks_.size());
        blocks_.emplace_back();
      }
      blocks_[id].key = key;
      lookup_.emplace(key, id);
    }
    last_key_ = key;
    last_block_ = id;
  }
  Block& b = blocks_[id];
  block_of_.push_back(id);
  pos_in_block_.push_back(static_cast<int32_t>(b.members.size()));
  b.members.push_back(surfel);
  return id;
}

void SurfelBlockIndex::detach(int32_t surfel) {
  const int32_t id = block_of_[surfel];
  if (id < 0) return;
  Block& b = blocks_[id];
  const int32_t pos = pos_in_block_[surfel];
  const int32_t last = b.members.back();
  b.members[pos] = last;
  pos_in_block_[last] = pos;
  b.members.pop_back();
  block_of_[surfel] = -1;
  if (b.members.empty()) {
    lookup_.erase(b.key);
    b.members = std::vector<int32_t>();
    free_blocks_.push_back(id);
    if (last_block_ == id) last_block_ = -1;
  }
}

void SurfelBlockIndex::renumber(int32_t from, int32_t to) {
  const int32_t id = block_of_[from];
  block_of_[to] = id;
  pos_in_block_[to] = pos_in_block_[from];
  if (id >= 0) blocks_[id].members[pos_in_block_[from]] = to;
  block_of_[from] = -1;
}

void SurfelBlockIndex::truncate(size_t n) {
  block_of_.resize(n);
  pos_in_block_.resize(n);
}

std::vector<int32_t> SurfelBlockIndex::blockIds() const {
  std::vector<int32_t> ids;
  ids.reserve(lookup_.size());
  for (size_t id = 0; id < blocks_.size(); ++id) {
    if (!blocks_[id].members.empty()) ids.push_back(static_cast<int32_t>(id));
  }
  return ids;
}

void SurfelBlockIndex::bounds(int32_t id, Eigen::Vector3f* lo, Eigen::Vector3f* hi) const {
  const Eigen::Vector3f k = blocks_[id].key.cast<float>();
  *lo = k * block_size_m_ - Eigen::Vector3f::Constant(padding_m_);
  *hi = (k + Eigen::Vector3f::Ones()) * block_size_m_ + Eigen::Vector3f::Constant(padding_m_);
}

void SurfelBlockIndex::visibleBlocks(const ViewFrustum& f, std::vector<int32_t>* out) const {
  for (size_t id = 0; id < blocks_.size(); ++id) {
    if (blocks_[id].members.empty()) continue;  // free
    Eigen::Vector3f lo, hi;
    bounds(static_cast<int32_t>(id), &lo, &hi);
    if (f.mayIntersect(lo, hi)) out->push_back(static_cast<int32_t>(id));
  }
}

size_t SurfelBlockIndex::bytesUsed() const {
  size_t b = blocks_.capacity() * sizeof(Block) + free_blocks_.capacity() * sizeof(int32_t) +
             lookup_.size() * (sizeof(Eigen::Vector3i) + sizeof(int32_t) + 2 * sizeof(void*)) +
             (block_of_.capacity() + pos_in_block_.capacity()) * sizeof(int32_t);
  for (const Block& blk : blocks_) b += blk.members.capacity() * sizeof(int32_t);
  return b;
}

void SurfelBlockIndex::clear() {
  blocks_.clear();
  free_blocks_.clear();
  lookup_.clear();
  block_of_.clear();
  pos_in_block_.clear();
  last_block_ = -1;
}

}  // namespace groundfusion
