#include "groundfusion_ros/ros_params.h"

#include <cmath>
#include <cstdlib>

#include "groundfusion_core/pipeline/config_yaml.h"

namespace gf = groundfusion;

namespace groundfusion_ros {

namespace {

void readRosParams(ParamReader& r, SlamRosConfig* c) {
  r.get("map_frame", c->map_frame);
  r.get("odom_frame", c->odom_frame);
  r.get("base_frame", c->base_frame);
  r.get("approximate_sync", c->approximate_sync);
  r.get("sync_queue_size", c->sync_queue_size);
  r.get("max_sync_dt_s", c->max_sync_dt_s);
  r.get("tf_wait_s", c->tf_wait_s);
  r.get("transform_publish_period", c->transform_publish_period);
  r.get("transform_tolerance", c->transform_tolerance);
  r.get("extrinsic_source", c->extrinsic_source);
  r.get("rgb_topic", c->rgb_topic);
  r.get("depth_topic", c->depth_topic);
  r.get("camera_info_topic", c->camera_info_topic);
  r.get("image_transport", c->image_transport);
  r.get("tracking_config", c->tracking_config);
  r.get("fusion_config", c->fusion_config);
  r.get("map_publish_period_s", c->map_publish_period_s);
  r.get("map_cloud_voxel_m", c->map_cloud_voxel_m);
  r.get("diagnostics_period_s", c->diagnostics_period_s);
  r.get("expected_camera_rate_hz", c->expected_camera_rate_hz);
  r.get("octomap_period_s", c->octomap_period_s);
  r.get("path_publish_period_s", c->path_publish_period_s);
  r.get("max_path_poses", c->max_path_poses);
  r.get("grid_topic", c->grid_topic);
  r.get("shutdown_octomap_path", c->shutdown_octomap_path);
  r.get("map_dir", c->map_dir);
  r.get("save_before_reset", c->save_before_reset);
  r.get("mutating_services", c->mutating_services);
  r.get("retain_freed_memory", c->retain_freed_memory);
}

void validateRosParams(const ParamReader& r, const SlamRosConfig& c) {
  for (const auto& [name, frame] : {std::pair<const char*, const std::string&>{"map_frame", c.map_frame},
                                    {"odom_frame", c.odom_frame},
                                    {"base_frame", c.base_frame}}) {
    if (frame.empty()) r.fail(name, "frame names must not be empty");
    if (frame.front() == '/') r.fail(name, "tf2 frame names must not start with '/'");
  }
  if (c.map_frame == c.odom_frame) r.fail("odom_frame", "must differ from map_frame");
  if (c.odom_frame == c.base_frame) r.fail("base_frame", "must differ from odom_frame");
  if (c.sync_queue_size < 1) r.fail("sync_queue_size", "must be >= 1");
  if (!(c.max_sync_dt_s > 0.0) || !std::isfinite(c.max_sync_dt_s)) r.fail("max_sync_dt_s", "must be > 0");
  if (!(c.tf_wait_s >= 0.0) || !std::isfinite(c.tf_wait_s)) r.fail("tf_wait_s", "must be >= 0");
  if (!std::isfinite(c.transform_publish_period)) {
    r.fail("transform_publish_period", "must be finite (s; <= 0: once per frame)");
  }
  if (!(c.transform_tolerance >= 0.0 && c.transform_tolerance <= 1.0)) {
    r.fail("transform_tolerance", "must be in [0, 1] s");
  }
  if (c.extrinsic_source.empty()) {
    r.fail("extrinsic_source", "must be 'tf' or the path of a calibration YAML file");
  }
  for (const auto& [name, period] : {std::pair<const char*, double>{"map_publish_period_s", c.map_publish_period_s},
                                     {"diagnostics_period_s", c.diagnostics_period_s},
                                     {"octomap_period_s", c.octomap_period_s}}) {
    if (!std::isfinite(period)) r.fail(name, "must be finite (<= 0 disables)");
  }
  if (!(c.expected_camera_rate_hz > 0.0) || !std::isfinite(c.expected_camera_rate_hz)) {
    r.fail("expected_camera_rate_hz", "must be > 0 (Hz)");
  }
  if (!std::isfinite(c.path_publish_period_s)) r.fail("path_publish_period_s", "must be finite (<= 0: every frame)");
  if (c.max_path_poses < 2) r.fail("max_path_poses", "must be >= 2");
  if (!(c.map_cloud_voxel_m >= 0.0 && c.map_cloud_voxel_m <= 1.0)) {
    r.fail("map_cloud_voxel_m", "must be in [0, 1] metres (0: every stable surfel)");
  }
  for (const auto& [name, topic] : {std::pair<const char*, const std::string&>{"grid_topic", c.grid_topic},
                                    {"rgb_topic", c.rgb_topic},
                                    {"depth_topic", c.depth_topic},
                                    {"camera_info_topic", c.camera_info_topic},
                                    {"image_transport", c.image_transport}}) {
    if (topic.empty()) r.fail(name, "must not be empty");
  }
}

// The core files named by the parameters, onto the core's defaults.
void loadCoreFiles(const ParamReader& r, const SlamRosConfig& ros, gf::SlamSystemConfig* system) {
  r.check({"tracking_config"}, [&] {
    if (!ros.tracking_config.empty()) system->front_end = gf::loadVisualFrontEndConfig(ros.tracking_config);
  });
  r.check({"fusion_config"}, [&] {
    if (!ros.fusion_config.empty()) gf::loadFusionConfig(ros.fusion_config, system);
  });
}

// The mapper's parameters that the node exposes, onto the struct (after the files).
void readMapperParams(ParamReader& r, gf::MapperConfig* m) {
  r.get("require_odometry", m->require_odometry);
  r.get("time_reset_back_s", m->time_reset_back_s);
  r.get("time_reset_confirm_frames", m->time_reset_confirm_frames);
  r.get("max_future_s", m->max_future_s);
  r.check({"time_reset_back_s", "time_reset_confirm_frames", "max_future_s"}, [&] {
    if (!(m->max_future_s > 0.0) || !std::isfinite(m->max_future_s)) throw std::invalid_argument("max_future_s must be > 0");
    if (!(m->time_reset_back_s > 0.0) || !std::isfinite(m->time_reset_back_s)) {
      throw std::invalid_argument("time_reset_back_s must be > 0");
    }
    if (m->time_reset_confirm_frames < 1) throw std::invalid_argument("time_reset_confirm_frames must be >= 1");
  });
  gf::SchedulingConfig& s = m->scheduling;
  r.get("track_only_backlog_s", s.track_only_backlog_s);
  r.get("max_track_only_frames", s.max_track_only_frames);
  r.get("max_queued_frames", s.max_queued_frames);
  r.check({"track_only_backlog_s", "max_track_only_frames", "max_queued_frames"}, [&] { s.validate(); });
  gf::KeyframeConfig& k = m->keyframes;
  r.get("keyframe_distance_m", k.distance_m);
  r.get("keyframe_angle_deg", k.angle_deg);
  r.get("max_keyframes", k.max_keyframes);
  r.check({"keyframe_distance_m", "keyframe_angle_deg", "max_keyframes"}, [&] { k.validate(); });
  gf::OctoMapConfig& o = m->exports.octomap;
  r.get("octomap_resolution_m", o.resolution_m);
  r.get("octomap_max_range_m", o.max_range_m);
  // In the camera's pixels; the keyframes keep half the resolution.
  int ray_step_px = 2 * o.ray_step_px;
  r.get("octomap_ray_step_px", ray_step_px);
  o.ray_step_px = std::max(1, ray_step_px / 2);
  r.check({"octomap_resolution_m", "octomap_max_range_m", "octomap_ray_step_px"}, [&] {
    if (ray_step_px < 1) throw std::invalid_argument("octomap_ray_step_px must be >= 1");
    o.validate();
  });
  gf::OccupancyGridConfig& g = m->exports.grid;
  r.get("floor_z_m", g.floor_z_m);
  r.get("min_obstacle_height_m", g.min_obstacle_height_m);
  r.get("max_obstacle_height_m", g.max_obstacle_height_m);
  r.check({"floor_z_m", "min_obstacle_height_m", "max_obstacle_height_m"}, [&] { g.validate(); });
}

}  // namespace

std::string mapDirectory(const SlamRosConfig& ros) {
  if (!ros.map_dir.empty()) return ros.map_dir;
  const char* ros_home = std::getenv("ROS_HOME");
  const char* home = std::getenv("HOME");
  const std::string base = ros_home && *ros_home ? ros_home : std::string(home && *home ? home : "/tmp") + "/.ros";
  return base + "/groundfusion_maps";
}

std::string saveDirectory(const SlamRosConfig& ros, const std::string& name, std::string* why) {
  const std::string dir = mapDirectory(ros);
  if (name.empty()) return dir;
  const bool plain = name.size() <= 100 && name.front() != '.' &&
                     name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-") ==
                         std::string::npos;
  if (!plain) {
    *why = "refused the name '" + name + "': a save names a folder inside ~map_dir (" + dir +
           "): letters, digits, '.', '_', '-', at most 100, not starting with '.' (no path, no '..')";
    return "";
  }
  return dir + "/" + name;
}

void readFusionParams(ParamReader& r, gf::FusionConfig* f) {
  std::string mode = gf::toString(f->mode);
  r.get("fusion_mode", mode);
  r.check({"fusion_mode"}, [&] { f->mode = gf::fusionModeFromString(mode); });
  r.get("balance_scale", f->balance_scale);
  r.get("fixed_weight", f->fixed_weight);
  r.get("weight_min", f->weight_min);
  r.get("weight_max", f->weight_max);
  r.check({"balance_scale", "fixed_weight", "weight_min", "weight_max"}, [&] { f->validate(); });
}

SlamFusionConfig toReconfigure(const gf::FusionConfig& f) {
  SlamFusionConfig c;
  c.fusion_mode = gf::toString(f.mode);
  c.balance_scale = f.balance_scale;
  c.fixed_weight = f.fixed_weight;
  c.weight_min = f.weight_min;
  c.weight_max = f.weight_max;
  c.planar_weight = f.planar_weight;
  return c;
}

gf::FusionConfig fromReconfigure(const SlamFusionConfig& c, gf::FusionConfig f) {
  f.mode = gf::fusionModeFromString(c.fusion_mode);
  f.balance_scale = c.balance_scale;
  f.fixed_weight = c.fixed_weight;
  f.weight_min = c.weight_min;
  f.weight_max = c.weight_max;
  f.planar_weight = c.planar_weight;
  f.validate();
  return f;
}

SlamNodeConfig loadSlamNodeConfig(const ros::NodeHandle& pnh) {
  SlamNodeConfig c;
  ParamReader r(pnh);
  readRosParams(r, &c.ros);
  validateRosParams(r, c.ros);
  loadCoreFiles(r, c.ros, &c.mapper.system);
  r.get("loop_closure", c.mapper.system.loop.enabled);  // over fusion_config's loop_closure.enabled
  readFusionParams(r, &c.mapper.system.fusion);
  readMapperParams(r, &c.mapper);
  r.check({"tracking_config", "fusion_config"}, [&] { c.mapper.validate(); });
  c.effective = r.effective();
  c.unknown = r.unknown();
  return c;
}

}  // namespace groundfusion_ros
