// The SLAM nodelet's parameters: its own (frames, topics, periods), and the
// core's MapperConfig read straight onto the struct, defaulting to the core's
// values, so that a default is written in one place.
//
// Order: the core's defaults, then the files named by ~tracking_config and
// ~fusion_config (config/tracking.yaml, config/fusion.yaml), then the ROS
// parameters of the same meaning (~fusion_mode, ~weight_min, ~keyframe_*,
// ~octomap_*, ...), which override them. An invalid or contradictory value
// throws ParameterError naming the parameters and values (or the file, line
// and key); parameters set under the node's namespace that nothing reads are
// returned in `unknown` (misspelt). Call at start-up (the parameter server).
#pragma once

#include <ros/node_handle.h>

#include <string>
#include <utility>
#include <vector>

#include "groundfusion_core/mapper/mapper.h"
#include "groundfusion_ros/SlamFusionConfig.h"
#include "groundfusion_ros_common/param_reader.h"

namespace groundfusion_ros {

/// The nodelet's own parameters (ROS plumbing). Units in the names.
struct SlamRosConfig {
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
  // map -> odom (REP-105) is broadcast every transform_publish_period seconds
  // (<= 0: once per processed frame, at the image stamp), from the latest
  // estimate, stamped transform_tolerance seconds ahead of now (as gmapping
  // and amcl do), so that a navigation stack's lookups at "now" succeed
  // between frames. The names are gmapping's; both in seconds.
  double transform_publish_period = 0.05;
  double transform_tolerance = 0.05;
  // Where the camera-to-base extrinsic comes from: "tf" or a calibration YAML path.
  std::string extrinsic_source = "tf";
  // Inputs (the OpenNI2 driver's topics).
  std::string rgb_topic = "/camera/rgb/image_raw";
  std::string depth_topic = "/camera/depth_registered/image_raw";
  std::string camera_info_topic = "/camera/rgb/camera_info";
  // The images' image_transport ("raw"; another installed plugin, e.g.
  // "compressed", to take the images across a network).
  std::string image_transport = "raw";
  // Core parameter files ("" = the core's defaults).
  std::string tracking_config;
  std::string fusion_config;
  // Publishing (<= 0 disables): the map cloud (while subscribed), diagnostics,
  // and the OctoMap markers + 2D grid (rebuilt on a background thread).
  double map_publish_period_s = 1.0;
  double map_cloud_voxel_m = 0.02;  // one point per voxel of this size; 0: every stable surfel
  double diagnostics_period_s = 1.0;
  // The synchronised frames' rate that /diagnostics calls OK: within 50 % of it.
  double expected_camera_rate_hz = 30.0;
  double octomap_period_s = 5.0;
  // ~path: published at most once per path_publish_period_s (<= 0: every
  // frame), at most max_path_poses poses (beyond, every other pose is dropped).
  double path_publish_period_s = 1.0;
  int max_path_poses = 5000;
  std::string grid_topic = "/map";
  // The OctoMap written (atomically) at shutdown; "" = none.
  std::string shutdown_octomap_path;
  // Where the node saves maps of its own accord; "" = $ROS_HOME/groundfusion_maps
  // ($HOME/.ros without ROS_HOME). When time restarts (a looping bag, a restarted
  // simulator) the map is saved into before_reset_<last stamp>/ there before it
  // is cleared, unless save_before_reset is false.
  std::string map_dir;
  bool save_before_reset = true;
  // false: no ~reset, ~set_fusion_mode or dynamic_reconfigure (a robot on a
  // shared network; ROS 1 has no authentication). ~save_map stays, in map_dir.
  bool mutating_services = true;
  // true: the process's allocator keeps what a frame frees for the next frame
  // (retainFreedFrameMemory: no page faults for every frame's images); it acts on
  // the whole manager process, read at start-up. Off by default: every thread's
  // arena then holds up to the trim threshold of freed memory, and on a long
  // drive the resident size grew by hundreds of MB (bench/results/soak.md).
  bool retain_freed_memory = false;
};

struct SlamNodeConfig {
  SlamRosConfig ros;
  groundfusion::MapperConfig mapper;
  /// Every parameter read, with the value in effect, in the order read.
  std::vector<std::pair<std::string, std::string>> effective;
  /// Parameters set under the node's namespace that none of the above reads.
  std::vector<std::string> unknown;
};

/// Reads and validates the parameters of the private node handle `pnh`.
SlamNodeConfig loadSlamNodeConfig(const ros::NodeHandle& pnh);

/// The folder of the node's own saves: ~map_dir, or its default.
std::string mapDirectory(const SlamRosConfig& ros);
/// The folder a ~save_map request `name` saves into (inside mapDirectory()),
/// or "" with *why naming the problem when the name is not a plain folder name.
std::string saveDirectory(const SlamRosConfig& ros, const std::string& name, std::string* why);

/// The fusion parameters the node exposes (also on dynamic_reconfigure):
/// ~fusion_mode, ~balance_scale, ~fixed_weight, ~weight_min, ~weight_max,
/// read onto `fusion` and validated.
void readFusionParams(ParamReader& reader, groundfusion::FusionConfig* fusion);

/// The fusion parameters as dynamic_reconfigure has them (cfg/SlamFusion.cfg).
SlamFusionConfig toReconfigure(const groundfusion::FusionConfig& fusion);
/// `base` with the dynamic_reconfigure values; std::invalid_argument naming a bad one.
groundfusion::FusionConfig fromReconfigure(const SlamFusionConfig& config, groundfusion::FusionConfig base);

}  // namespace groundfusion_ros
