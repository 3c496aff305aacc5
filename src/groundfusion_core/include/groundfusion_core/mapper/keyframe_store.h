// The keyframes of a map: the depth images (at half resolution) and poses
// the OctoMap carves free space with, and later what loop closure and
// relocalisation will need. A fused frame becomes a keyframe when the camera
// moved distance_m or turned angle_deg from the last keyframe; beyond
// max_keyframes the oldest is dropped. Not thread-safe; the stored images are
// never written after they are added, so copies of the list (shallow
// cv::Mat copies) may be read on other threads.
#pragma once

#include <functional>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/navmap/octomap_export.h"

namespace groundfusion {

struct KeyframeConfig {
  double distance_m = 0.2;   // a fused frame this far from the last keyframe becomes one
  double angle_deg = 15.0;   // or turned this much
  int max_keyframes = 400;   // the oldest is dropped beyond this

  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

class KeyframeStore {
 public:
  explicit KeyframeStore(const KeyframeConfig& config);

  /// Adds the frame (depth CV_32FC1 metres of `camera`, pose T_W_C) when it
  /// is far enough from the last keyframe; true if it was added.
  bool maybeAdd(const SE3& T_W_C, const PinholeCamera& camera, const cv::Mat& depth_m, int frame_index = -1);
  /// Sets each keyframe's pose to pose_of(frame_index, old pose) (after a
  /// loop-closure correction moved the trajectory).
  void repose(const std::function<SE3(int, const SE3&)>& pose_of);
  const std::vector<KeyframeDepth>& keyframes() const { return keyframes_; }
  size_t size() const { return keyframes_.size(); }
  void clear() { keyframes_.clear(); }

 private:
  KeyframeConfig config_;
  std::vector<KeyframeDepth> keyframes_;
};

}  // namespace groundfusion
