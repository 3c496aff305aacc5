#include "groundfusion_core/mapper/keyframe_store.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace groundfusion {

void KeyframeConfig::validate() const {
  auto fail = [](const std::string& w) { throw std::invalid_argument("KeyframeConfig: " + w); };
  if (!(distance_m >= 0.0) || !std::isfinite(distance_m)) fail("distance_m must be >= 0");
  if (!(angle_deg >= 0.0) || !std::isfinite(angle_deg)) fail("angle_deg must be >= 0");
  if (max_keyframes < 1) fail("max_keyframes must be >= 1");
}

KeyframeStore::KeyframeStore(const KeyframeConfig& config) : config_(config) { config_.validate(); }

bool KeyframeStore::maybeAdd(const SE3& T_W_C, const PinholeCamera& camera, const cv::Mat& depth_m,
                             int frame_index) {
  if (!keyframes_.empty()) {
    const SE3& last = keyframes_.back().T_W_C;
    const bool far = translationDistance(last, T_W_C) >= config_.distance_m;
    const bool turned = rotationDistance(last, T_W_C) >= config_.angle_deg * M_PI / 180.0;
    if (!far && !turned) return false;
  }
  KeyframeDepth kf;
  kf.T_W_C = T_W_C;
  kf.camera = camera.level(1);
  kf.depth_m = downsampleDepth(depth_m);
  kf.frame_index = frame_index;
  keyframes_.push_back(std::move(kf));
  if (static_cast<int>(keyframes_.size()) > config_.max_keyframes) keyframes_.erase(keyframes_.begin());
  return true;
}

void KeyframeStore::repose(const std::function<SE3(int, const SE3&)>& pose_of) {
  for (KeyframeDepth& kf : keyframes_) kf.T_W_C = pose_of(kf.frame_index, kf.T_W_C);
}

}  // namespace groundfusion
