// A copy of the map at one instant, for everything that reads the map while
// tracking goes on (the exporters, the robot's map cloud): the surfels (all,
// or the stable ones), the keyframes for free-space carving, and the
// trajectory. Positions and normals stay in the SLAM world frame W (the
// first camera); T_map_W places them in the map frame of the outputs (z up,
// the odometry frame at the first frame when the camera-to-base extrinsic is
// known). Plain data: a copy, safe to read on any thread.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/io/trajectory_io.h"
#include "groundfusion_core/mapping/surfel_map.h"
#include "groundfusion_core/navmap/octomap_export.h"

namespace groundfusion {

/// Surfels copied out of a SurfelMap (structure of arrays, one entry a surfel).
struct SurfelCloud {
  std::vector<Eigen::Vector3f> positions_W;
  std::vector<Eigen::Vector3f> normals_W;       // unit
  std::vector<std::array<uint8_t, 3>> colours;  // RGB, rounded
  std::vector<float> radii_m;
  std::vector<float> confidences;
  std::vector<double> first_seen_s;             // stamp of the frame that created it

  size_t size() const { return positions_W.size(); }
  void reserve(size_t n);
};

/// The active and inactive surfels of `map` (with stable_only, those whose
/// confidence reaches the map's confidence_stable), active first.
SurfelCloud copySurfels(const SurfelMap& map, bool stable_only);

struct MapSnapshot {
  SE3 T_map_W;                                // SLAM world W in the map frame
  bool map_frame_is_level = false;            // map frame z is up (the extrinsic was known)
  SurfelCloud surfels;                        // empty when taken without surfels
  std::vector<KeyframeDepth> keyframes;       // poses in W
  std::vector<StampedPose> trajectory_map;    // camera poses T_map_C
  size_t surfels_total = 0;                   // all surfels of the map, stable or not
};

}  // namespace groundfusion
