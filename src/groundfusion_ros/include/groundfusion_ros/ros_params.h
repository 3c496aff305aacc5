// Maps ROS parameters onto the SLAM nodelet's configuration.
//
// One function reads every parameter (private namespace of the nodelet), applies
// defaults, and validates: an invalid or contradictory value throws
// ParameterError naming the parameter and the value, so the nodelet can refuse to
// start. Not thread-safe with respect to the parameter server (call at start-up).
#pragma once

#include <ros/node_handle.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace groundfusion_ros {

class ParameterError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Everything the SLAM nodelet reads from the parameter server. Units in names.
struct SlamNodeConfig {
  // REP-105 frames.
  std::string map_frame = "map";
  std::string odom_frame = "odom";
  std::string base_frame = "base_footprint";
  // Input synchronisation of colour, depth and camera info.
  bool approximate_sync = true;
  int sync_queue_size = 10;
  double max_sync_dt_s = 0.02;  // approximate sync: largest stamp difference accepted
  // Odometry through TF: how long to wait for odom -> base at an image stamp.
  double tf_wait_s = 0.1;
  // Where the camera-to-base extrinsic comes from: "tf" or a calibration YAML path.
  std::string extrinsic_source = "tf";
  // Fusion of odometry with the visual estimate (see DESIGN.md 2.4).
  std::string fusion_mode = "adaptive";  // visual | odometry | fixed | adaptive | tight
  double balance_scale = 200.0;          // s in a = clamp(s * d, a_min, a_max), as config/fusion.yaml
  double fixed_weight = 0.5;             // a in the `fixed` mode
  double weight_min = 0.5;
  double weight_max = 0.8;
  // Inputs (colour, registered depth, camera info), remappable by parameter.
  std::string rgb_topic = "/camera/rgb/image_raw";
  std::string depth_topic = "/camera/depth_registered/image_raw";
  std::string camera_info_topic = "/camera/rgb/camera_info";
  // Core parameter files ("" = built-in defaults): tracker/map and fusion.
  std::string tracking_config;
  std::string fusion_config;
  // Odometry: in a fused mode (all but `visual`), a frame without odometry at its
  // stamp is skipped with an error (true) or tracked visually with a warning (false).
  bool require_odometry = true;
  // Real time: a frame whose processing starts more than track_only_backlog_s
  // after it arrived (the previous frame took longer than the camera period) is
  // tracked only, not fused into the map nor rendered, so that tracking keeps up
  // with the camera; at most max_track_only_frames in a row, then a frame updates
  // the map whatever the backlog. track_only_backlog_s <= 0: every frame is fused
  // (a frame that arrives while another waits replaces it: dropped).
  double track_only_backlog_s = 0.010;
  int max_track_only_frames = 8;
  // Frames waiting for the processing thread; a frame arriving at a full queue
  // drops the oldest one (counted in frames_dropped). Six absorb the bursts in
  // which frames arrive on a loaded machine; the track-only frames drain them.
  int max_queued_frames = 15;
  // Publishing.
  double map_publish_period_s = 1.0;  // <= 0 disables the map cloud
  double map_cloud_voxel_m = 0.02;    // the cloud's voxel (one point each); 0: every stable surfel
  double diagnostics_period_s = 1.0;  // <= 0 disables diagnostics
  // OctoMap and 2D grid: rebuilt on a background thread every octomap_period_s
  // (<= 0: only on the save service and at shutdown).
  double octomap_period_s = 5.0;
  double octomap_resolution_m = 0.05;
  double octomap_max_range_m = 4.0;     // free-space rays are cut here
  int octomap_ray_step_px = 4;          // every n-th keyframe pixel (of 640x480) casts a ray
  // Keyframes for free-space carving: a fused frame this far from the last one.
  double keyframe_distance_m = 0.2;
  double keyframe_angle_deg = 15.0;
  int max_keyframes = 400;              // oldest dropped beyond this
  // Height band of the 2D grid, in the map frame (z up, floor at floor_z_m).
  double floor_z_m = 0.0;
  double min_obstacle_height_m = 0.05;  // above the floor
  double max_obstacle_height_m = 1.7;   // the robot's height (with the camera shelf)
  std::string grid_topic = "/map";
  // Written (atomically) when the nodelet shuts down; "" = nothing written.
  std::string shutdown_octomap_path;

  /// Throws ParameterError naming the first invalid parameter.
  void validate() const;
  /// Name = value lines, one per parameter, for the start-up log.
  std::vector<std::pair<std::string, std::string>> toKeyValues() const;
};

/// Reads the private parameters of `pnh` into a SlamNodeConfig and validates it.
/// A parameter of the wrong type throws ParameterError naming it and its type.
SlamNodeConfig loadSlamNodeConfig(const ros::NodeHandle& pnh);

/// Reads parameters of a node handle strictly: `get(name, out)` leaves `out`
/// (the default) when the parameter is not set, and throws ParameterError
/// naming it when its type is wrong (never ignored). Ints are accepted where
/// doubles are expected. Shared by the SLAM, calibration and pattern nodes.
class ParamReader {
 public:
  explicit ParamReader(const ros::NodeHandle& nh) : nh_(nh) {}
  void get(const std::string& name, std::string& out) const;
  void get(const std::string& name, bool& out) const;
  void get(const std::string& name, int& out) const;
  void get(const std::string& name, double& out) const;

 private:
  const ros::NodeHandle& nh_;
};

/// `name` if set (strictly typed, see ParamReader), else `def`.
template <typename T>
T param(const ros::NodeHandle& nh, const std::string& name, T def) {
  ParamReader(nh).get(name, def);
  return def;
}
inline std::string param(const ros::NodeHandle& nh, const std::string& name, const char* def) {
  return param<std::string>(nh, name, def);
}

/// The fusion modes accepted by `fusion_mode`.
const std::vector<std::string>& fusionModeNames();

}  // namespace groundfusion_ros
