#include "groundfusion_ros/slam_nodelet.h"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <groundfusion_msgs/TrackingHealth.h>
#include <pluginlib/class_list_macros.hpp>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <boost/bind/bind.hpp>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "groundfusion_core/camera/rgbd_frame.h"
#include "groundfusion_core/odometry/camera_odometry.h"
#include "groundfusion_core/pipeline/config_yaml.h"
#include "groundfusion_ros/conversions.h"

namespace groundfusion_ros {

namespace gf = groundfusion;

SlamNodelet::~SlamNodelet() {
  diagnostics_timer_.stop();
  input_watchdog_.stop();
  cloud_timer_.stop();
  octomap_timer_.stop();
  rgb_sub_.unsubscribe();
  depth_sub_.unsubscribe();
  info_sub_.unsubscribe();
  {
    std::lock_guard<std::mutex> lock(pending_mutex_);
    process_stop_ = true;
  }
  pending_cv_.notify_all();
  if (process_thread_.joinable()) process_thread_.join();
  {
    std::lock_guard<std::mutex> lock(export_mutex_);
    export_stop_ = true;
  }
  export_cv_.notify_all();
  if (export_thread_.joinable()) export_thread_.join();
  if (configured_ && !config_.shutdown_octomap_path.empty()) {
    try {
      const MapSnapshot s = takeSnapshot(true);
      const std::unique_ptr<octomap::OcTree> tree = buildMapOctoMap(s, octomapConfig());
      gf::writeOctoMapBinary(*tree, config_.shutdown_octomap_path);
      ROS_INFO("groundfusion SLAM: OctoMap (%zu leaves) written to %s at shutdown",
               static_cast<size_t>(tree->getNumLeafNodes()), config_.shutdown_octomap_path.c_str());
    } catch (const std::exception& e) {
      ROS_ERROR("groundfusion SLAM: cannot write the OctoMap at shutdown: %s", e.what());
    }
  }
}

gf::OctoMapConfig SlamNodelet::octomapConfig() const {
  gf::OctoMapConfig c;
  c.resolution_m = config_.octomap_resolution_m;
  c.max_range_m = config_.octomap_max_range_m;
  // Keyframe depth is stored at half resolution (320x240).
  c.ray_step_px = std::max(1, config_.octomap_ray_step_px / 2);
  return c;
}

gf::OccupancyGridConfig SlamNodelet::gridConfig() const {
  gf::OccupancyGridConfig c;
  c.floor_z_m = config_.floor_z_m;
  c.min_obstacle_height_m = config_.min_obstacle_height_m;
  c.max_obstacle_height_m = config_.max_obstacle_height_m;
  return c;
}

void SlamNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  diagnostics_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 1);

  try {
    config_ = loadSlamNodeConfig(pnh);
    // Core parameter files, then the ROS parameters that override them.
    if (!config_.tracking_config.empty()) system_config_.slam = gf::loadDenseSlamConfig(config_.tracking_config);
    if (!config_.fusion_config.empty()) gf::loadFusionConfig(config_.fusion_config, &system_config_);
    std::string err;
    if (!applyFusion(config_.fusion_mode, config_.balance_scale, config_.fixed_weight, config_.weight_min,
                     config_.weight_max, system_config_.fusion.planar_weight, &err)) {
      throw ParameterError(err);
    }
    if (config_.extrinsic_source != "tf") {
      T_B_C_ = gf::readExtrinsicYaml(config_.extrinsic_source).T_parent_child;
    }
    octomapConfig().validate();
    gridConfig().validate();
    configured_ = true;
  } catch (const std::exception& e) {
    // Fail loudly and stay inert: shutting the manager down would take the other
    // nodelets (the camera driver) with it. The error is also on /diagnostics.
    config_error_ = e.what();
    NODELET_FATAL("groundfusion SLAM nodelet not started: %s", e.what());
  }

  if (configured_) {
    std::ostringstream os;
    os << "groundfusion SLAM nodelet effective parameters:";
    for (const auto& [key, value] : config_.toKeyValues()) os << "\n  " << key << ": " << value;
    NODELET_INFO("%s", os.str().c_str());

    tf_buffer_ = std::make_unique<tf2_ros::Buffer>(ros::Duration(30.0));
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, nh);
    pose_pub_ = pnh.advertise<geometry_msgs::PoseStamped>("pose", 10);
    path_pub_ = pnh.advertise<nav_msgs::Path>("path", 1, true);
    health_pub_ = pnh.advertise<groundfusion_msgs::TrackingHealth>("health", 10);
    health_text_pub_ = pnh.advertise<visualization_msgs::Marker>("health_text", 2);
    cloud_pub_ = pnh.advertise<sensor_msgs::PointCloud2>("map_cloud", 1);
    markers_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("octomap_markers", 1, true);
    grid_pub_ = nh.advertise<nav_msgs::OccupancyGrid>(config_.grid_topic, 1, true);
    path_.header.frame_id = config_.map_frame;
    save_srv_ = pnh.advertiseService("save_map", &SlamNodelet::onSaveMap, this);
    reset_srv_ = pnh.advertiseService("reset", &SlamNodelet::onReset, this);
    mode_srv_ = pnh.advertiseService("set_fusion_mode", &SlamNodelet::onSetFusionMode, this);
    reconfigure_server_ =
        std::make_unique<dynamic_reconfigure::Server<SlamFusionConfig>>(reconfigure_mutex_, pnh);
    {
      // The server starts from the parameter server (the values just loaded).
      SlamFusionConfig initial;
      initial.fusion_mode = config_.fusion_mode;
      initial.balance_scale = config_.balance_scale;
      initial.fixed_weight = config_.fixed_weight;
      initial.weight_min = config_.weight_min;
      initial.weight_max = config_.weight_max;
      initial.planar_weight = system_config_.fusion.planar_weight;  // from fusion_config
      reconfigure_server_->updateConfig(initial);
    }
    reconfigure_server_->setCallback(boost::bind(&SlamNodelet::onReconfigure, this,
                                                 boost::placeholders::_1, boost::placeholders::_2));

    const int q = config_.sync_queue_size;
    rgb_sub_.subscribe(nh, config_.rgb_topic, q);
    depth_sub_.subscribe(nh, config_.depth_topic, q);
    info_sub_.subscribe(nh, config_.camera_info_topic, q);
    // Arrival times for the input watchdog (a missing topic stalls the sync silently).
    rgb_sub_.registerCallback(boost::function<void(const sensor_msgs::ImageConstPtr&)>(
        [this](const sensor_msgs::ImageConstPtr&) {
          std::lock_guard<std::mutex> l(input_mutex_);
          rgb_seen_ = ros::WallTime::now();
        }));
    depth_sub_.registerCallback(boost::function<void(const sensor_msgs::ImageConstPtr&)>(
        [this](const sensor_msgs::ImageConstPtr&) {
          std::lock_guard<std::mutex> l(input_mutex_);
          depth_seen_ = ros::WallTime::now();
        }));
    info_sub_.registerCallback(boost::function<void(const sensor_msgs::CameraInfoConstPtr&)>(
        [this](const sensor_msgs::CameraInfoConstPtr&) {
          std::lock_guard<std::mutex> l(input_mutex_);
          info_seen_ = ros::WallTime::now();
        }));
    input_watchdog_ = nh.createWallTimer(ros::WallDuration(1.0), &SlamNodelet::checkInputs, this);
    using namespace boost::placeholders;
    if (config_.approximate_sync) {
      approx_sync_ = std::make_unique<message_filters::Synchronizer<ApproxPolicy>>(
          ApproxPolicy(q), rgb_sub_, depth_sub_, info_sub_);
      approx_sync_->setMaxIntervalDuration(ros::Duration(config_.max_sync_dt_s));
      approx_sync_->registerCallback(boost::bind(&SlamNodelet::onFrame, this, _1, _2, _3));
    } else {
      exact_sync_ = std::make_unique<message_filters::Synchronizer<ExactPolicy>>(
          ExactPolicy(q), rgb_sub_, depth_sub_, info_sub_);
      exact_sync_->registerCallback(boost::bind(&SlamNodelet::onFrame, this, _1, _2, _3));
    }
    if (config_.map_publish_period_s > 0.0) {
      cloud_timer_ = nh.createTimer(ros::Duration(config_.map_publish_period_s), &SlamNodelet::publishMapCloud, this);
    }
    export_thread_ = std::thread(&SlamNodelet::exportLoop, this);
    process_thread_ = std::thread(&SlamNodelet::processLoop, this);
    if (config_.octomap_period_s > 0.0) {
      octomap_timer_ = nh.createTimer(ros::Duration(config_.octomap_period_s), [this](const ros::TimerEvent&) {
        {
          std::lock_guard<std::mutex> lock(export_mutex_);
          export_requested_ = true;
        }
        export_cv_.notify_one();
      });
    }
  }

  const double period = configured_ ? config_.diagnostics_period_s : 1.0;
  if (period > 0.0) {
    diagnostics_timer_ = nh.createTimer(ros::Duration(period), &SlamNodelet::publishDiagnostics, this);
  }
}

bool SlamNodelet::applyFusion(const std::string& mode, double balance_scale, double fixed_weight,
                              double weight_min, double weight_max, double planar_weight,
                              std::string* error) {
  SlamNodeConfig candidate = config_;
  candidate.fusion_mode = mode;
  candidate.balance_scale = balance_scale;
  candidate.fixed_weight = fixed_weight;
  candidate.weight_min = weight_min;
  candidate.weight_max = weight_max;
  gf::FusionConfig fusion = system_config_.fusion;
  try {
    candidate.validate();
    fusion.mode = gf::fusionModeFromString(mode);
    fusion.balance_scale = balance_scale;
    fusion.fixed_weight = fixed_weight;
    fusion.weight_min = weight_min;
    fusion.weight_max = weight_max;
    fusion.planar_weight = planar_weight;
    fusion.validate();
    if (system_) system_->setFusionConfig(fusion);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  config_ = candidate;
  system_config_.fusion = fusion;
  return true;
}

void SlamNodelet::onReconfigure(SlamFusionConfig& c, uint32_t /*level*/) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::string err;
  if (!applyFusion(c.fusion_mode, c.balance_scale, c.fixed_weight, c.weight_min, c.weight_max,
                   c.planar_weight, &err)) {
    NODELET_ERROR("dynamic_reconfigure: fusion parameters refused, keeping the previous ones: %s", err.c_str());
    // Report back what is in effect.
    c.fusion_mode = config_.fusion_mode;
    c.balance_scale = config_.balance_scale;
    c.fixed_weight = config_.fixed_weight;
    c.weight_min = config_.weight_min;
    c.weight_max = config_.weight_max;
    c.planar_weight = system_config_.fusion.planar_weight;
    return;
  }
  NODELET_INFO("fusion: mode %s, balance_scale %g, fixed_weight %g, weight [%g, %g], planar_weight %g",
               config_.fusion_mode.c_str(), config_.balance_scale, config_.fixed_weight, config_.weight_min,
               config_.weight_max, system_config_.fusion.planar_weight);
}

bool SlamNodelet::onSetFusionMode(groundfusion_msgs::SetFusionMode::Request& req,
                                  groundfusion_msgs::SetFusionMode::Response& res) {
  SlamFusionConfig current;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string err;
    res.success = applyFusion(req.mode, config_.balance_scale, config_.fixed_weight, config_.weight_min,
                              config_.weight_max, system_config_.fusion.planar_weight, &err);
    res.message = res.success ? "fusion mode is now " + config_.fusion_mode : err;
    current.fusion_mode = config_.fusion_mode;
    current.balance_scale = config_.balance_scale;
    current.fixed_weight = config_.fixed_weight;
    current.weight_min = config_.weight_min;
    current.weight_max = config_.weight_max;
    current.planar_weight = system_config_.fusion.planar_weight;
  }
  if (res.success) {
    reconfigure_server_->updateConfig(current);  // keep dynamic_reconfigure in step
    NODELET_INFO("set_fusion_mode: %s", res.message.c_str());
  } else {
    NODELET_ERROR("set_fusion_mode refused: %s", res.message.c_str());
  }
  return true;
}

bool SlamNodelet::onReset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  resetMapLocked();
  res.success = true;
  res.message = "map, keyframes and path cleared; the next frame starts a new map";
  NODELET_INFO("reset: %s", res.message.c_str());
  return true;
}

void SlamNodelet::resetMapLocked() {
  if (system_) {
    failures_base_ += system_->stats().failures;
    recoveries_base_ += system_->stats().recoveries;
  }
  system_.reset();
  keyframes_.clear();
  path_.poses.clear();
  last_stamp_ = ros::Time();
  odometry_wait_start_ = ros::Time();
  last_result_ = gf::SystemFrameResult();
  track_only_run_ = 0;
  logged_state_ = gf::TrackingState::kInitializing;
}

bool SlamNodelet::lookup(const std::string& target, const std::string& source, const ros::Time& stamp,
                         double wait_s, gf::SE3* T, std::string* error) {
  const ros::Time ros_deadline = ros::Time::now() + ros::Duration(wait_s);
  const ros::WallTime wall_deadline = ros::WallTime::now() + ros::WallDuration(std::max(1.0, 10.0 * wait_s));
  std::string why;
  while (!tf_buffer_->canTransform(target, source, stamp, &why)) {
    if (wait_s <= 0.0 || ros::Time::now() >= ros_deadline || ros::WallTime::now() >= wall_deadline || !ros::ok()) {
      *error = "TF " + target + " -> " + source + " at " + std::to_string(stamp.toSec()) + ": " + why;
      return false;
    }
    ros::WallDuration(0.002).sleep();
    why.clear();
  }
  try {
    *T = toSE3(tf_buffer_->lookupTransform(target, source, stamp).transform);
    return true;
  } catch (const tf2::TransformException& e) {
    *error = "TF " + target + " -> " + source + ": " + e.what();
    return false;
  }
}

bool SlamNodelet::lookupOdometry(const ros::Time& stamp, gf::SE3* T_O_B, std::string* error) {
  // The visual mode does not need odometry: use it (for map -> odom) only if it is there.
  const double wait = system_config_.fusion.mode == gf::FusionMode::kVisual ? 0.0 : config_.tf_wait_s;
  std::string err;
  if (lookup(config_.odom_frame, config_.base_frame, stamp, wait, T_O_B, &err)) return true;
  *error = "no odometry at the image stamp (" + err + ")";
  return false;
}

bool SlamNodelet::waitForFirstOdometry(const ros::Time& stamp, const std::string& why) {
  // Start-up (and after a map reset): the camera often streams before the
  // base's first odometry has reached TF. Until a frame has been processed,
  // and for at most kOdometryStartupWaitS of image time, that is a wait, not
  // bad input; beyond it the frame is rejected as any other.
  if (!last_stamp_.isZero()) return false;
  if (odometry_wait_start_.isZero()) odometry_wait_start_ = stamp;
  if ((stamp - odometry_wait_start_).toSec() > kOdometryStartupWaitS) return false;
  ++frames_waiting_for_odometry_;
  last_problem_ = "waiting for odometry before the first frame: " + why;
  NODELET_WARN_THROTTLE(1.0, "frame at %.3f skipped: %s", stamp.toSec(), last_problem_.c_str());
  publishHealth(stamp, last_problem_);
  return true;
}

bool SlamNodelet::ensureSystem(const gf::PinholeCamera& camera, const std::string& camera_frame,
                               const ros::Time& stamp, bool* no_odometry,
                               std::optional<gf::SE3>* first_odometry) {
  first_odometry->reset();
  if (system_) {
    if (camera.width != camera_.width || camera.height != camera_.height) {
      last_problem_ = "camera_info changed size from " + camera_.toString() + " to " + camera.toString();
      return false;
    }
    if (camera_frame != camera_frame_) {
      last_problem_ = "the depth image's frame changed from '" + camera_frame_ + "' to '" + camera_frame + "'";
      return false;
    }
    return true;
  }
  if (camera_frame.empty()) {
    last_problem_ = "the depth image has an empty header.frame_id (needed for the camera extrinsic)";
    return false;
  }
  if (config_.extrinsic_source == "tf") {
    std::string err;
    if (!lookup(config_.base_frame, camera_frame, stamp, config_.tf_wait_s, &T_B_C_, &err)) {
      last_problem_ = "no camera extrinsic (" + err + ")";
      return false;
    }
  }
  gf::SE3 T_O_B0;
  std::string err;
  const bool have_odo = lookupOdometry(stamp, &T_O_B0, &err);
  if (!have_odo && config_.require_odometry && system_config_.fusion.mode != gf::FusionMode::kVisual) {
    last_problem_ = err;
    if (no_odometry) *no_odometry = true;
    return false;
  }
  camera_ = camera;
  camera_frame_ = camera_frame;
  gf::SlamSystemConfig c = system_config_;
  c.slam.camera = camera;
  try {
    system_ = std::make_unique<gf::SlamSystem>(c, T_B_C_);
  } catch (const std::exception& e) {
    last_problem_ = std::string("cannot start the SLAM system: ") + e.what();
    return false;
  }
  // A new map continues from the current map -> odom correction (identity at start).
  T_map_W_ = T_map_odom_ * (have_odo ? T_O_B0 : gf::SE3()) * T_B_C_;
  if (have_odo) *first_odometry = T_O_B0;
  NODELET_INFO("SLAM started: camera %s in frame %s, fusion mode %s", camera.toString().c_str(),
               camera_frame.c_str(), config_.fusion_mode.c_str());
  return true;
}

void SlamNodelet::maybeAddKeyframe(const gf::SE3& T_W_C, const cv::Mat& depth_m) {
  if (!keyframes_.empty()) {
    const gf::SE3& last = keyframes_.back().T_W_C;
    const bool far = gf::translationDistance(last, T_W_C) >= config_.keyframe_distance_m;
    const bool turned = gf::rotationDistance(last, T_W_C) >= config_.keyframe_angle_deg * M_PI / 180.0;
    if (!far && !turned) return;
  }
  gf::KeyframeDepth kf;
  kf.T_W_C = T_W_C;
  kf.camera = camera_.level(1);
  kf.depth_m = gf::downsampleDepth(depth_m);
  keyframes_.push_back(std::move(kf));
  if (static_cast<int>(keyframes_.size()) > config_.max_keyframes) keyframes_.erase(keyframes_.begin());
}

void SlamNodelet::publishHealth(const ros::Time& stamp, const std::string& problem) {
  groundfusion_msgs::TrackingHealth h;
  h.header.stamp = stamp;
  h.header.frame_id = config_.map_frame;
  h.fusion_mode = config_.fusion_mode;
  h.state = system_ ? gf::toString(system_->state()) : "initializing";
  h.problem = problem;
  if (problem.empty()) {
    const auto& th = last_result_.frame.tracking.health;
    h.weight = last_result_.fusion.weight;
    h.distance = last_result_.fusion.distance;
    h.icp_inlier_ratio = th.icp_inlier_ratio;
    h.icp_rmse_m = th.icp_rmse_m;
    h.odometry_used = last_result_.odometry_used;
    h.fused = last_result_.fused;
    h.processing_time_s = last_result_.frame.times.total_ms * 1e-3;
    h.latency_s = last_latency_s_;
    h.arrival_delay_s = last_arrival_delay_s_;
    h.queue_wait_s = last_queue_wait_s_;
  }
  h.frames_in = static_cast<uint32_t>(frames_in_);
  h.frames_processed = static_cast<uint32_t>(frames_processed_);
  h.frames_dropped = static_cast<uint32_t>(frames_dropped_.load());
  h.frames_track_only = static_cast<uint32_t>(frames_track_only_);
  h.frames_rejected = static_cast<uint32_t>(frames_rejected_);
  h.frames_waiting_for_odometry = static_cast<uint32_t>(frames_waiting_for_odometry_);
  h.failures = static_cast<uint32_t>(failures_base_ + (system_ ? system_->stats().failures : 0));
  h.recoveries = static_cast<uint32_t>(recoveries_base_ + (system_ ? system_->stats().recoveries : 0));
  if (system_) {
    const gf::SurfelMapStats ms = system_->map().stats();
    h.surfels = ms.active + ms.inactive;
  }
  health_pub_.publish(h);
  if (health_text_pub_.getNumSubscribers() > 0) {
    visualization_msgs::Marker m;
    m.header = h.header;
    m.ns = "health";
    m.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
    m.action = visualization_msgs::Marker::ADD;
    const gf::SE3 T_map_C = T_map_W_ * last_result_.T_W_C;
    m.pose.position.x = T_map_C.translation().x();
    m.pose.position.y = T_map_C.translation().y();
    m.pose.position.z = T_map_C.translation().z() + 0.4;
    m.pose.orientation.w = 1.0;
    m.scale.z = 0.12;
    m.color.a = 1.0f;
    const bool ok = problem.empty() && h.state == "tracking";
    m.color.r = ok ? 0.6f : 1.0f;
    m.color.g = ok ? 1.0f : 0.4f;
    m.color.b = ok ? 0.6f : 0.3f;
    char text[256];
    std::snprintf(text, sizeof(text), "%s | %s a=%.2f d=%.3f | ICP inliers %.2f rmse %.1f mm | %.0f ms\n%u in, %u done (%u track-only), %u dropped, %u bad",
                  h.state.c_str(), h.fusion_mode.c_str(), h.weight, h.distance, h.icp_inlier_ratio, h.icp_rmse_m * 1e3,
                  h.processing_time_s * 1e3, h.frames_in, h.frames_processed, h.frames_track_only, h.frames_dropped,
                  h.frames_rejected);
    m.text = problem.empty() ? text : "skipped: " + problem;
    health_text_pub_.publish(m);
  }
}

void SlamNodelet::logProblem(const ros::Time& stamp, const std::string& why) {
  const std::string kind = why.substr(0, why.find_first_of(":0123456789"));
  const ros::WallTime now = ros::WallTime::now();
  auto it = problem_logged_.find(kind);
  if (it != problem_logged_.end() && (now - it->second).toSec() < kProblemThrottleS) return;
  problem_logged_[kind] = now;
  NODELET_ERROR("frame at %.3f skipped: %s", stamp.toSec(), why.c_str());
}

void SlamNodelet::checkInputs(const ros::WallTimerEvent&) {
  constexpr double kSilentS = 2.0;
  std::string problem;
  {
    std::lock_guard<std::mutex> lock(input_mutex_);
    const ros::WallTime now = ros::WallTime::now();
    auto recent = [&](const ros::WallTime& t) { return !t.isZero() && (now - t).toSec() < kSilentS; };
    if (recent(synced_seen_) || !(recent(rgb_seen_) || recent(depth_seen_) || recent(info_seen_))) return;
    std::vector<std::string> silent;
    if (!recent(rgb_seen_)) silent.push_back("colour (" + config_.rgb_topic + ")");
    if (!recent(depth_seen_)) silent.push_back("depth (" + config_.depth_topic + ")");
    if (!recent(info_seen_)) silent.push_back("camera_info (" + config_.camera_info_topic + ")");
    if (silent.empty()) {
      problem = "colour, depth and camera_info arrive but never synchronise (stamps differ by more than "
                "max_sync_dt_s = " + std::to_string(config_.max_sync_dt_s) + " s?)";
    } else {
      problem = "no synchronised frame for " + std::to_string(kSilentS) + " s: nothing on";
      for (size_t i = 0; i < silent.size(); ++i) problem += (i ? ", " : " ") + silent[i];
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  last_problem_ = problem;
  logProblem(ros::Time::now(), problem);
}

void SlamNodelet::onFrame(const sensor_msgs::ImageConstPtr& rgb_msg,
                          const sensor_msgs::ImageConstPtr& depth_msg,
                          const sensor_msgs::CameraInfoConstPtr& info_msg) {
  {
    std::lock_guard<std::mutex> input_lock(input_mutex_);
    synced_seen_ = ros::WallTime::now();  // here, not after processing: a slow frame is no missing input
  }
  {
    std::lock_guard<std::mutex> lock(pending_mutex_);
    // Full queue: the oldest waiting frame is dropped, so the nodelet never
    // falls further behind the camera than the queue.
    while (static_cast<int>(pending_.size()) >= config_.max_queued_frames) {
      pending_.pop_front();
      ++frames_dropped_;
    }
    pending_.push_back(PendingFrame{rgb_msg, depth_msg, info_msg, ros::WallTime::now(), ros::Time::now()});
  }
  pending_cv_.notify_one();
}

void SlamNodelet::processLoop() {
  for (;;) {
    PendingFrame f;
    {
      std::unique_lock<std::mutex> lock(pending_mutex_);
      pending_cv_.wait(lock, [this] { return !pending_.empty() || process_stop_; });
      if (process_stop_) return;
      f = std::move(pending_.front());
      pending_.pop_front();
    }
    // Behind real time (this frame waited for the previous one): track it
    // only, so that the next frame starts on time; the map is updated again
    // by the next frame that is not late, or after max_track_only_frames.
    const double backlog_s = (ros::WallTime::now() - f.arrived).toSec();
    const bool update_map = config_.track_only_backlog_s <= 0.0 ||
                            backlog_s <= config_.track_only_backlog_s ||
                            track_only_run_ >= config_.max_track_only_frames;
    processFrame(f.rgb, f.depth, f.info, update_map, (f.arrived_ros - f.depth->header.stamp).toSec(),
                 backlog_s);
  }
}

void SlamNodelet::processFrame(const sensor_msgs::ImageConstPtr& rgb_msg,
                               const sensor_msgs::ImageConstPtr& depth_msg,
                               const sensor_msgs::CameraInfoConstPtr& info_msg, bool update_map,
                               double arrival_delay_s, double queue_wait_s) {
  const ros::WallTime w_start = ros::WallTime::now();
  std::unique_lock<std::mutex> lock(mutex_);
  const ros::WallTime w_locked = ros::WallTime::now();
  last_arrival_delay_s_ = arrival_delay_s;
  last_queue_wait_s_ = queue_wait_s;
  ++frames_in_;
  const ros::Time stamp = depth_msg->header.stamp;
  auto reject = [&](const std::string& why) {
    ++frames_rejected_;
    last_problem_ = why;
    logProblem(stamp, why);
    publishHealth(stamp, why);
  };
  if (!last_stamp_.isZero() && stamp + ros::Duration(1.0) < last_stamp_) {
    NODELET_ERROR("time went backwards (%.3f after %.3f, e.g. a looping rosbag): resetting the map",
                  stamp.toSec(), last_stamp_.toSec());
    last_problem_ = "time went backwards from " + std::to_string(last_stamp_.toSec()) + " to " +
                    std::to_string(stamp.toSec()) + ": map reset";
    resetMapLocked();
    T_map_odom_ = gf::SE3();  // a new session (the odometry restarts with the bag)
    tf_buffer_->clear();
  } else if (!last_stamp_.isZero() && stamp <= last_stamp_) {
    // Small steps back or repeats (out-of-order or duplicated messages).
    return reject("image stamp " + std::to_string(stamp.toSec()) + " is not after the last processed " +
                  std::to_string(last_stamp_.toSec()) + " (time going backwards)");
  }
  cv::Mat rgb, depth;
  gf::PinholeCamera camera;
  std::string err;
  if (!imageToRgb(*rgb_msg, &rgb, &err)) return reject("colour " + rgb_msg->header.frame_id + ": " + err);
  if (!imageToDepth(*depth_msg, &depth, &err)) return reject("depth: " + err);
  if (!cameraInfoToPinhole(*info_msg, &camera, &err)) return reject(err);
  if (rgb.size() != depth.size() || depth.cols != camera.width || depth.rows != camera.height) {
    return reject("size mismatch: colour " + std::to_string(rgb.cols) + "x" + std::to_string(rgb.rows) +
                  ", depth " + std::to_string(depth.cols) + "x" + std::to_string(depth.rows) +
                  ", camera_info " + std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  bool no_odometry = false;
  std::optional<gf::SE3> first_odometry;
  if (!ensureSystem(camera, depth_msg->header.frame_id, stamp, &no_odometry, &first_odometry)) {
    if (no_odometry && waitForFirstOdometry(stamp, last_problem_)) return;
    return reject(last_problem_);
  }

  // Odometry at the image stamp through TF (the system's first frame: looked
  // up when the system was created).
  gf::SE3 T_O_B;
  bool have_odo = false;
  if (first_odometry) {
    T_O_B = *first_odometry;
    have_odo = true;
  } else {
    have_odo = lookupOdometry(stamp, &T_O_B, &err);
  }
  if (have_odo) {
    gf::OdometrySample s;
    s.t = stamp.toSec();
    s.x = T_O_B.translation().x();
    s.y = T_O_B.translation().y();
    s.yaw = gf::so3Log(T_O_B.rotation()).z();
    const gf::OdometryInsertResult ins = system_->addOdometry(s);
    if (ins.event != gf::OdometryEvent::kNone && ins.event != gf::OdometryEvent::kDuplicate) {
      NODELET_WARN_THROTTLE(2.0, "odometry: %s", ins.message.c_str());
    }
  } else if (system_config_.fusion.mode != gf::FusionMode::kVisual) {
    if (config_.require_odometry) {
      if (waitForFirstOdometry(stamp, err)) return;
      return reject(err);
    }
    NODELET_WARN_THROTTLE(5.0, "%s; tracking visually", err.c_str());
  }

  const ros::WallTime w_odometry = ros::WallTime::now();
  gf::SystemFrameResult r;
  try {
    r = system_->processFrame(gf::makeFrame(stamp.toSec(), rgb, depth), update_map);
  } catch (const std::exception& e) {
    return reject(std::string("processing failed: ") + e.what());
  }
  if (r.frame.rejected()) return reject(r.frame.message);
  // A change of tracking state (lost, re-acquired) is always logged; the
  // events of other frames (odometry unavailable, every frame while it lasts)
  // at most once a second. One throttled call site for both had swallowed a
  // re-acquisition that came within a second of the failure.
  if (r.state != logged_state_) {
    for (const std::string& e : r.events) {
      if (r.state == gf::TrackingState::kTracking) {
        NODELET_INFO("%s", e.c_str());
      } else {
        NODELET_WARN("%s", e.c_str());
      }
    }
    logged_state_ = r.state;
  } else {
    for (const std::string& e : r.events) NODELET_WARN_THROTTLE(1.0, "%s", e.c_str());
  }
  ++frames_processed_;
  if (update_map) {
    track_only_run_ = 0;
  } else {
    ++track_only_run_;
    ++frames_track_only_;
  }
  last_stamp_ = stamp;
  last_result_ = r;
  if (r.fused) maybeAddKeyframe(r.T_W_C, depth);

  const gf::SE3 T_map_C = T_map_W_ * r.T_W_C;
  geometry_msgs::PoseStamped pose;
  pose.header.stamp = stamp;
  pose.header.frame_id = config_.map_frame;
  pose.pose = toPose(T_map_C);
  pose_pub_.publish(pose);
  last_latency_s_ = (ros::Time::now() - stamp).toSec();
  path_.poses.push_back(pose);
  path_.header.stamp = stamp;
  path_pub_.publish(path_);
  if (have_odo) {
    // map -> odom such that map -> odom -> base equals the SLAM estimate.
    const gf::SE3 T_map_B = T_map_C * T_B_C_.inverse();
    T_map_odom_ = T_map_B * T_O_B.inverse();
    geometry_msgs::TransformStamped tf;
    tf.header.stamp = stamp;
    tf.header.frame_id = config_.map_frame;
    tf.child_frame_id = config_.odom_frame;
    tf.transform = toTransform(T_map_odom_);
    tf_broadcaster_.sendTransform(tf);
  }
  publishHealth(stamp, "");
  const ros::WallTime w_end = ros::WallTime::now();
  if ((w_end - w_start).toSec() > 0.1) {
    NODELET_WARN_THROTTLE(5.0,
                 "slow frame: %.1f ms (waiting for the map lock %.1f, conversion + odometry %.1f, "
                 "pipeline %.1f, publishing %.1f)",
                 (w_end - w_start).toSec() * 1e3, (w_locked - w_start).toSec() * 1e3,
                 (w_odometry - w_locked).toSec() * 1e3, r.frame.times.total_ms,
                 (w_end - w_odometry).toSec() * 1e3 - r.frame.times.total_ms);
  }
}

MapSnapshot SlamNodelet::takeSnapshot(bool with_surfels) {
  MapSnapshot s;
  std::lock_guard<std::mutex> lock(mutex_);
  s.T_map_W = T_map_W_;
  s.keyframes = keyframes_;  // shallow cv::Mat copies: stored keyframes are never written
  if (!system_) return s;
  const gf::SurfelMap& map = system_->map();
  s.surfels_total = map.active().size() + map.inactive().size();
  if (with_surfels) {
    const float stable = map.config().confidence_stable;
    s.positions_W.reserve(s.surfels_total);
    s.normals_W.reserve(s.surfels_total);
    s.colours.reserve(s.surfels_total);
    for (const gf::SurfelArray* a : {&map.active(), &map.inactive()}) {
      for (size_t i = 0; i < a->size(); ++i) {
        if (a->confidence[i] < stable) continue;
        s.positions_W.emplace_back(a->px[i], a->py[i], a->pz[i]);
        s.normals_W.emplace_back(a->nx[i], a->ny[i], a->nz[i]);
        s.colours.push_back({static_cast<uint8_t>(std::clamp(a->red[i], 0.0f, 255.0f)),
                             static_cast<uint8_t>(std::clamp(a->green[i], 0.0f, 255.0f)),
                             static_cast<uint8_t>(std::clamp(a->blue[i], 0.0f, 255.0f))});
      }
    }
  }
  s.trajectory_map.reserve(system_->trajectory().size());
  for (const gf::StampedPose& p : system_->trajectory()) s.trajectory_map.push_back({p.t, T_map_W_ * p.T});
  return s;
}

void SlamNodelet::publishMapCloud(const ros::TimerEvent&) {
  if (cloud_pub_.getNumSubscribers() == 0) return;
  const MapSnapshot s = takeSnapshot(true);
  if (s.positions_W.empty()) return;
  cloud_pub_.publish(toPointCloud2(s, config_.map_frame, ros::Time::now(), config_.map_cloud_voxel_m));
}

void SlamNodelet::exportLoop() {
  // The OctoMap build takes seconds of CPU on a large map; at nice 10 it
  // still took enough of the two cores, every octomap_period_s, for the
  // tracking thread to drop frames (office_loop in real time: 94 dropped vs
  // 2 without the periodic build). The build runs in a short-lived worker
  // under SCHED_IDLE (only on otherwise idle CPU time; nice 19 where that is
  // refused). This thread keeps its normal priority for what holds the
  // tracking thread's mutex (the snapshot, the floor), since an
  // idle-priority holder would stall tracking (priority inversion), and an
  // unprivileged thread cannot raise its priority again.
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(export_mutex_);
      export_cv_.wait(lock, [this] { return export_requested_ || export_stop_; });
      if (export_stop_) return;
      export_requested_ = false;
    }
    try {
      MapSnapshot s = takeSnapshot(true);
      if (s.positions_W.empty()) continue;
      const ros::WallTime t0 = ros::WallTime::now();
      gf::OctoMapStats stats;
      FloorFit floor;
      nav_msgs::OccupancyGrid grid_msg;
      visualization_msgs::MarkerArray markers;
      std::exception_ptr failure;
      const bool with_markers = markers_pub_.getNumSubscribers() > 0;
      // The build and the messages at idle priority. Publishing stays here at
      // normal priority: roscpp serialises a latched message inside publish()
      // while holding its process-wide topic lock, which the tracking thread
      // needs for its own messages.
      std::thread worker([&] {
        sched_param idle{};
        if (pthread_setschedparam(pthread_self(), SCHED_IDLE, &idle) != 0) {
          setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
        }
        try {
          // Levelled on the floor for the grid and the markers (see map_outputs.h).
          floor = fitFloor(s, config_.floor_z_m);
          if (floor.ok) s.T_map_W = floor.T_level_map * s.T_map_W;  // levelled(), without copying the surfels
          // The grid straight from the voxels; the tree (hundreds of thousands of
          // nodes) only for the markers, when a viewer subscribes (the next
          // export, octomap_period_s later, serves one that subscribes later).
          const gf::VoxelOccupancy voxels =
              gf::classifyVoxels(s.positions_W, s.keyframes, s.T_map_W, octomapConfig(), &stats);
          const ros::Time stamp = ros::Time::now();
          grid_msg = toOccupancyGridMsg(gf::projectToGrid(voxels, gridConfig()), config_.map_frame, stamp,
                                        config_.floor_z_m);
          if (with_markers) {
            markers = octomapMarkers(*gf::buildOctoMap(voxels, octomapConfig()), config_.map_frame, stamp,
                                     config_.floor_z_m, config_.floor_z_m + config_.max_obstacle_height_m);
          }
        } catch (...) {
          failure = std::current_exception();
        }
      });
      worker.join();
      if (failure) std::rethrow_exception(failure);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        floor_ = floor;
      }
      grid_pub_.publish(grid_msg);
      if (with_markers) markers_pub_.publish(markers);
      NODELET_DEBUG("OctoMap export: %zu occupied / %zu free voxels from %zu surfels and %zu keyframes in %.2f s",
                    stats.occupied_leaves, stats.free_leaves, stats.surfels_used, s.keyframes.size(),
                    (ros::WallTime::now() - t0).toSec());
    } catch (const std::exception& e) {
      NODELET_ERROR_THROTTLE(10.0, "OctoMap / grid export failed: %s", e.what());
    }
  }
}

bool SlamNodelet::onSaveMap(groundfusion_msgs::SaveMap::Request& req, groundfusion_msgs::SaveMap::Response& res) {
  const MapSnapshot s = takeSnapshot(true);
  SaveResult r;
  if (s.positions_W.empty()) {
    r.message = "save_map: the map is empty (no stable surfels yet); nothing written";
  } else {
    r = saveMapFiles(req.directory, s, octomapConfig(), gridConfig());
  }
  res.success = r.success;
  res.message = r.message;
  res.files = r.files;
  if (r.success) {
    NODELET_INFO("%s", r.message.c_str());
  } else {
    NODELET_ERROR("%s", r.message.c_str());
  }
  return true;
}

void SlamNodelet::publishDiagnostics(const ros::TimerEvent&) {
  diagnostic_msgs::DiagnosticArray array;
  array.header.stamp = ros::Time::now();
  diagnostic_msgs::DiagnosticStatus status;
  status.name = getName() + ": configuration";
  status.hardware_id = "groundfusion";
  auto add = [&](diagnostic_msgs::DiagnosticStatus& s, const std::string& k, const std::string& v) {
    diagnostic_msgs::KeyValue kv;
    kv.key = k;
    kv.value = v;
    s.values.push_back(kv);
  };
  if (!configured_) {
    status.level = diagnostic_msgs::DiagnosticStatus::ERROR;
    status.message = config_error_;
    array.status.push_back(status);
    diagnostics_pub_.publish(array);
    return;
  }
  diagnostic_msgs::DiagnosticStatus track;
  track.name = getName() + ": tracking";
  track.hardware_id = "groundfusion";
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status.level = diagnostic_msgs::DiagnosticStatus::OK;
    status.message = "configured";
    for (const auto& [key, value] : config_.toKeyValues()) add(status, key, value);
    if (!system_) {
      track.level = diagnostic_msgs::DiagnosticStatus::WARN;
      track.message = last_problem_.empty() ? "waiting for RGB-D input" : last_problem_;
    } else {
      const bool ok = system_->state() == gf::TrackingState::kTracking;
      track.level = ok ? diagnostic_msgs::DiagnosticStatus::OK : diagnostic_msgs::DiagnosticStatus::WARN;
      track.message = gf::toString(system_->state());
      const auto& h = last_result_.frame.tracking.health;
      add(track, "state", gf::toString(system_->state()));
      add(track, "fusion_weight", std::to_string(last_result_.fusion.weight));
      add(track, "fusion_distance", std::to_string(last_result_.fusion.distance));
      add(track, "fusion_interval_periods", std::to_string(last_result_.fusion.interval_periods));
      add(track, "icp_inlier_ratio", std::to_string(h.icp_inlier_ratio));
      add(track, "icp_rmse_m", std::to_string(h.icp_rmse_m));
      add(track, "odometry_used", last_result_.odometry_used ? "true" : "false");
      add(track, "failures", std::to_string(failures_base_ + system_->stats().failures));
      add(track, "recoveries", std::to_string(recoveries_base_ + system_->stats().recoveries));
      add(track, "frames_fused_at_odometry", std::to_string(system_->stats().frames_fused_at_odometry));
      add(track, "keyframes", std::to_string(keyframes_.size()));
      add(track, "floor_tilt_deg", floor_.ok ? std::to_string(floor_.tilt_deg) : "n/a (no floor fit yet)");
      if (system_->fusionConfig().planar_weight > 0.0) {
        add(track, "planar_constraint",
            last_result_.fusion.planar ? "on"
                                       : (system_->floorNormal().ready() ? "ready" : "waiting for floor fits"));
        add(track, "planar_floor_fits", std::to_string(system_->stats().floor_fits));
        add(track, "planar_floor_refused", std::to_string(system_->stats().floor_refused));
        add(track, "planar_correction_m", std::to_string(last_result_.fusion.planar_correction_m));
      } else {
        add(track, "planar_constraint", "off");
      }
    }
    add(track, "frames_in", std::to_string(frames_in_));
    add(track, "frames_processed", std::to_string(frames_processed_));
    add(track, "frames_dropped_busy", std::to_string(frames_dropped_.load()));
    add(track, "frames_track_only", std::to_string(frames_track_only_));
    add(track, "frames_rejected", std::to_string(frames_rejected_));
    add(track, "frames_waiting_for_odometry", std::to_string(frames_waiting_for_odometry_));
    if (!last_problem_.empty()) add(track, "last_problem", last_problem_);
  }
  array.status.push_back(status);
  array.status.push_back(track);
  diagnostics_pub_.publish(array);
}

}  // namespace groundfusion_ros

PLUGINLIB_EXPORT_CLASS(groundfusion_ros::SlamNodelet, nodelet::Nodelet)
