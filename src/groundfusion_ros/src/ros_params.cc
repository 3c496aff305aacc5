#include "groundfusion_ros/ros_params.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace groundfusion_ros {

namespace {

std::string typeName(XmlRpc::XmlRpcValue::Type t) {
  switch (t) {
    case XmlRpc::XmlRpcValue::TypeBoolean: return "bool";
    case XmlRpc::XmlRpcValue::TypeInt: return "int";
    case XmlRpc::XmlRpcValue::TypeDouble: return "double";
    case XmlRpc::XmlRpcValue::TypeString: return "string";
    case XmlRpc::XmlRpcValue::TypeArray: return "list";
    case XmlRpc::XmlRpcValue::TypeStruct: return "dict";
    default: return "unknown";
  }
}

template <typename T>
std::string str(const T& v) {
  std::ostringstream os;
  os << std::boolalpha << v;
  return os.str();
}

[[noreturn]] void invalid(const std::string& name, const std::string& value, const std::string& why) {
  throw ParameterError("parameter ~" + name + " = " + value + " is invalid: " + why);
}

}  // namespace

namespace {

bool fetch(const ros::NodeHandle& nh, const std::string& name, XmlRpc::XmlRpcValue& v) {
  return nh.hasParam(name) && nh.getParam(name, v);
}

[[noreturn]] void wrongType(const ros::NodeHandle& nh, const std::string& name, const XmlRpc::XmlRpcValue& v,
                            const std::string& expected) {
  throw ParameterError("parameter " + nh.resolveName(name) + " must be a " + expected + ", got a " +
                       typeName(v.getType()));
}

}  // namespace

void ParamReader::get(const std::string& name, std::string& out) const {
  XmlRpc::XmlRpcValue v;
  if (!fetch(nh_, name, v)) return;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeString) wrongType(nh_, name, v, "string");
  out = static_cast<std::string>(v);
}

void ParamReader::get(const std::string& name, bool& out) const {
  XmlRpc::XmlRpcValue v;
  if (!fetch(nh_, name, v)) return;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeBoolean) wrongType(nh_, name, v, "bool");
  out = static_cast<bool>(v);
}

void ParamReader::get(const std::string& name, int& out) const {
  XmlRpc::XmlRpcValue v;
  if (!fetch(nh_, name, v)) return;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeInt) wrongType(nh_, name, v, "int");
  out = static_cast<int>(v);
}

void ParamReader::get(const std::string& name, double& out) const {
  XmlRpc::XmlRpcValue v;
  if (!fetch(nh_, name, v)) return;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) {
    out = static_cast<int>(v);
  } else if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
    out = static_cast<double>(v);
  } else {
    wrongType(nh_, name, v, "double");
  }
}

const std::vector<std::string>& fusionModeNames() {
  static const std::vector<std::string> kModes{"visual", "odometry", "fixed", "adaptive", "tight"};
  return kModes;
}

void SlamNodeConfig::validate() const {
  for (const auto& [name, frame] : {std::pair<const char*, const std::string&>{"map_frame", map_frame},
                                    {"odom_frame", odom_frame},
                                    {"base_frame", base_frame}}) {
    if (frame.empty()) invalid(name, "''", "frame names must not be empty");
    if (frame.front() == '/') invalid(name, frame, "tf2 frame names must not start with '/'");
  }
  if (map_frame == odom_frame) invalid("odom_frame", odom_frame, "must differ from map_frame");
  if (odom_frame == base_frame) invalid("base_frame", base_frame, "must differ from odom_frame");
  if (sync_queue_size < 1) invalid("sync_queue_size", str(sync_queue_size), "must be >= 1");
  if (!(max_sync_dt_s > 0.0) || !std::isfinite(max_sync_dt_s)) {
    invalid("max_sync_dt_s", str(max_sync_dt_s), "must be > 0");
  }
  if (!(tf_wait_s >= 0.0) || !std::isfinite(tf_wait_s)) invalid("tf_wait_s", str(tf_wait_s), "must be >= 0");
  if (!std::isfinite(track_only_backlog_s)) {
    invalid("track_only_backlog_s", str(track_only_backlog_s), "must be finite (<= 0 disables)");
  }
  if (max_track_only_frames < 1) {
    invalid("max_track_only_frames", str(max_track_only_frames), "must be >= 1");
  }
  if (max_queued_frames < 1 || max_queued_frames > 30) {
    invalid("max_queued_frames", str(max_queued_frames), "must be in [1, 30]");
  }
  if (extrinsic_source.empty()) {
    invalid("extrinsic_source", "''", "must be 'tf' or the path of a calibration YAML file");
  }
  const auto& modes = fusionModeNames();
  if (std::find(modes.begin(), modes.end(), fusion_mode) == modes.end()) {
    invalid("fusion_mode", fusion_mode, "must be one of visual, odometry, fixed, adaptive, tight");
  }
  if (!(balance_scale >= 0.0) || !std::isfinite(balance_scale)) {
    invalid("balance_scale", str(balance_scale), "must be >= 0");
  }
  if (!(weight_min >= 0.0 && weight_min <= 1.0)) invalid("weight_min", str(weight_min), "must be in [0, 1]");
  if (!(weight_max >= 0.0 && weight_max <= 1.0)) invalid("weight_max", str(weight_max), "must be in [0, 1]");
  if (weight_min > weight_max) {
    invalid("weight_min", str(weight_min), "contradicts weight_max = " + str(weight_max) +
                                               " (weight_min must not exceed weight_max)");
  }
  if (!(fixed_weight >= 0.0 && fixed_weight <= 1.0)) {
    invalid("fixed_weight", str(fixed_weight), "must be in [0, 1]");
  }
  if (!std::isfinite(map_publish_period_s)) invalid("map_publish_period_s", "non-finite", "must be finite");
  if (!(map_cloud_voxel_m >= 0.0 && map_cloud_voxel_m <= 1.0)) {
    invalid("map_cloud_voxel_m", str(map_cloud_voxel_m), "must be in [0, 1] metres (0: every stable surfel)");
  }
  if (!std::isfinite(diagnostics_period_s)) invalid("diagnostics_period_s", "non-finite", "must be finite");
  if (!std::isfinite(octomap_period_s)) invalid("octomap_period_s", "non-finite", "must be finite");
  if (!(octomap_resolution_m >= 0.01 && octomap_resolution_m <= 1.0)) {
    invalid("octomap_resolution_m", str(octomap_resolution_m), "must be in [0.01, 1] metres");
  }
  if (!(octomap_max_range_m > 0.0) || !std::isfinite(octomap_max_range_m)) {
    invalid("octomap_max_range_m", str(octomap_max_range_m), "must be > 0");
  }
  // The export's rays are at most 256 voxels long (OctoMapConfig::validate).
  if (octomap_max_range_m > 256.0 * octomap_resolution_m) {
    invalid("octomap_max_range_m", str(octomap_max_range_m),
            "contradicts octomap_resolution_m = " + str(octomap_resolution_m) +
                " (at most 256 voxels: octomap_max_range_m <= 256 * octomap_resolution_m)");
  }
  if (octomap_ray_step_px < 1) invalid("octomap_ray_step_px", str(octomap_ray_step_px), "must be >= 1");
  if (!(keyframe_distance_m >= 0.0) || !std::isfinite(keyframe_distance_m)) {
    invalid("keyframe_distance_m", str(keyframe_distance_m), "must be >= 0");
  }
  if (!(keyframe_angle_deg >= 0.0) || !std::isfinite(keyframe_angle_deg)) {
    invalid("keyframe_angle_deg", str(keyframe_angle_deg), "must be >= 0");
  }
  if (max_keyframes < 1) invalid("max_keyframes", str(max_keyframes), "must be >= 1");
  if (!std::isfinite(floor_z_m)) invalid("floor_z_m", "non-finite", "must be finite");
  if (!(min_obstacle_height_m >= 0.0) || !std::isfinite(min_obstacle_height_m)) {
    invalid("min_obstacle_height_m", str(min_obstacle_height_m), "must be >= 0");
  }
  if (!(max_obstacle_height_m > min_obstacle_height_m) || !std::isfinite(max_obstacle_height_m)) {
    invalid("max_obstacle_height_m", str(max_obstacle_height_m),
            "must exceed min_obstacle_height_m = " + str(min_obstacle_height_m));
  }
  if (grid_topic.empty()) invalid("grid_topic", "''", "must not be empty");
}

std::vector<std::pair<std::string, std::string>> SlamNodeConfig::toKeyValues() const {
  return {{"map_frame", map_frame},
          {"odom_frame", odom_frame},
          {"base_frame", base_frame},
          {"approximate_sync", str(approximate_sync)},
          {"sync_queue_size", str(sync_queue_size)},
          {"max_sync_dt_s", str(max_sync_dt_s)},
          {"tf_wait_s", str(tf_wait_s)},
          {"extrinsic_source", extrinsic_source},
          {"fusion_mode", fusion_mode},
          {"balance_scale", str(balance_scale)},
          {"fixed_weight", str(fixed_weight)},
          {"weight_min", str(weight_min)},
          {"weight_max", str(weight_max)},
          {"rgb_topic", rgb_topic},
          {"depth_topic", depth_topic},
          {"camera_info_topic", camera_info_topic},
          {"tracking_config", tracking_config},
          {"fusion_config", fusion_config},
          {"map_publish_period_s", str(map_publish_period_s)},
          {"map_cloud_voxel_m", str(map_cloud_voxel_m)},
          {"diagnostics_period_s", str(diagnostics_period_s)},
          {"require_odometry", str(require_odometry)},
          {"track_only_backlog_s", str(track_only_backlog_s)},
          {"max_track_only_frames", str(max_track_only_frames)},
          {"max_queued_frames", str(max_queued_frames)},
          {"octomap_period_s", str(octomap_period_s)},
          {"octomap_resolution_m", str(octomap_resolution_m)},
          {"octomap_max_range_m", str(octomap_max_range_m)},
          {"octomap_ray_step_px", str(octomap_ray_step_px)},
          {"keyframe_distance_m", str(keyframe_distance_m)},
          {"keyframe_angle_deg", str(keyframe_angle_deg)},
          {"max_keyframes", str(max_keyframes)},
          {"floor_z_m", str(floor_z_m)},
          {"min_obstacle_height_m", str(min_obstacle_height_m)},
          {"max_obstacle_height_m", str(max_obstacle_height_m)},
          {"grid_topic", grid_topic},
          {"shutdown_octomap_path", shutdown_octomap_path}};
}

SlamNodeConfig loadSlamNodeConfig(const ros::NodeHandle& pnh) {
  SlamNodeConfig c;
  const ParamReader r(pnh);
  r.get("map_frame", c.map_frame);
  r.get("odom_frame", c.odom_frame);
  r.get("base_frame", c.base_frame);
  r.get("approximate_sync", c.approximate_sync);
  r.get("sync_queue_size", c.sync_queue_size);
  r.get("max_sync_dt_s", c.max_sync_dt_s);
  r.get("tf_wait_s", c.tf_wait_s);
  r.get("extrinsic_source", c.extrinsic_source);
  r.get("fusion_mode", c.fusion_mode);
  r.get("balance_scale", c.balance_scale);
  r.get("fixed_weight", c.fixed_weight);
  r.get("weight_min", c.weight_min);
  r.get("weight_max", c.weight_max);
  r.get("rgb_topic", c.rgb_topic);
  r.get("depth_topic", c.depth_topic);
  r.get("camera_info_topic", c.camera_info_topic);
  r.get("tracking_config", c.tracking_config);
  r.get("fusion_config", c.fusion_config);
  r.get("map_publish_period_s", c.map_publish_period_s);
  r.get("map_cloud_voxel_m", c.map_cloud_voxel_m);
  r.get("diagnostics_period_s", c.diagnostics_period_s);
  r.get("require_odometry", c.require_odometry);
  r.get("track_only_backlog_s", c.track_only_backlog_s);
  r.get("max_track_only_frames", c.max_track_only_frames);
  r.get("max_queued_frames", c.max_queued_frames);
  r.get("octomap_period_s", c.octomap_period_s);
  r.get("octomap_resolution_m", c.octomap_resolution_m);
  r.get("octomap_max_range_m", c.octomap_max_range_m);
  r.get("octomap_ray_step_px", c.octomap_ray_step_px);
  r.get("keyframe_distance_m", c.keyframe_distance_m);
  r.get("keyframe_angle_deg", c.keyframe_angle_deg);
  r.get("max_keyframes", c.max_keyframes);
  r.get("floor_z_m", c.floor_z_m);
  r.get("min_obstacle_height_m", c.min_obstacle_height_m);
  r.get("max_obstacle_height_m", c.max_obstacle_height_m);
  r.get("grid_topic", c.grid_topic);
  r.get("shutdown_octomap_path", c.shutdown_octomap_path);
  c.validate();
  return c;
}

}  // namespace groundfusion_ros
