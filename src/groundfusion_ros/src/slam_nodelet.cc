#include "groundfusion_ros/slam_nodelet.h"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <pluginlib/class_list_macros.hpp>

#include <boost/bind/bind.hpp>
#include <sstream>

#include "groundfusion_core/camera/rgbd_frame.h"
#include "groundfusion_core/odometry/camera_odometry.h"
#include "groundfusion_core/pipeline/config_yaml.h"
#include "groundfusion_ros/conversions.h"

namespace groundfusion_ros {

namespace gf = groundfusion;

SlamNodelet::~SlamNodelet() { diagnostics_timer_.stop(); }

void SlamNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  diagnostics_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 1);

  try {
    config_ = loadSlamNodeConfig(pnh);
    // Core parameter files, then the ROS parameters that override them.
    if (!config_.tracking_config.empty()) system_config_.slam = gf::loadDenseSlamConfig(config_.tracking_config);
    if (!config_.fusion_config.empty()) gf::loadFusionConfig(config_.fusion_config, &system_config_);
    system_config_.fusion.mode = gf::fusionModeFromString(config_.fusion_mode);
    system_config_.fusion.balance_scale = config_.balance_scale;
    system_config_.fusion.fixed_weight = config_.fixed_weight;
    system_config_.fusion.weight_min = config_.weight_min;
    system_config_.fusion.weight_max = config_.weight_max;
    system_config_.fusion.validate();
    if (config_.extrinsic_source != "tf") {
      T_B_C_ = gf::readExtrinsicYaml(config_.extrinsic_source).T_parent_child;
    }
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
    path_.header.frame_id = config_.map_frame;
    const int q = config_.sync_queue_size;
    rgb_sub_.subscribe(nh, config_.rgb_topic, q);
    depth_sub_.subscribe(nh, config_.depth_topic, q);
    info_sub_.subscribe(nh, config_.camera_info_topic, q);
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
  }

  const double period = configured_ ? config_.diagnostics_period_s : 1.0;
  if (period > 0.0) {
    diagnostics_timer_ = nh.createTimer(ros::Duration(period), &SlamNodelet::publishDiagnostics, this);
  }
}

bool SlamNodelet::lookupOdometry(const ros::Time& stamp, gf::SE3* T_O_B, std::string* error) {
  try {
    const geometry_msgs::TransformStamped t = tf_buffer_->lookupTransform(
        config_.odom_frame, config_.base_frame, stamp, ros::Duration(config_.tf_wait_s));
    *T_O_B = toSE3(t.transform);
    return true;
  } catch (const tf2::TransformException& e) {
    *error = std::string("no odometry (") + config_.odom_frame + " -> " + config_.base_frame +
             ") at the image stamp: " + e.what();
    return false;
  }
}

bool SlamNodelet::ensureSystem(const gf::PinholeCamera& camera, const std::string& camera_frame,
                               const ros::Time& stamp) {
  if (system_) {
    if (camera.width != camera_.width || camera.height != camera_.height) {
      last_problem_ = "camera_info changed size from " + camera_.toString() + " to " + camera.toString();
      return false;
    }
    return true;
  }
  if (config_.extrinsic_source == "tf") {
    try {
      const geometry_msgs::TransformStamped t = tf_buffer_->lookupTransform(
          config_.base_frame, camera_frame, stamp, ros::Duration(config_.tf_wait_s));
      T_B_C_ = toSE3(t.transform);
    } catch (const tf2::TransformException& e) {
      last_problem_ = "no camera extrinsic (" + config_.base_frame + " -> " + camera_frame + "): " + e.what();
      return false;
    }
  }
  camera_ = camera;
  gf::SlamSystemConfig c = system_config_;
  c.slam.camera = camera;
  try {
    system_ = std::make_unique<gf::SlamSystem>(c, T_B_C_);
  } catch (const std::exception& e) {
    last_problem_ = std::string("cannot start the SLAM system: ") + e.what();
    return false;
  }
  gf::SE3 T_O_B0;
  std::string err;
  T_map_W_ = (lookupOdometry(stamp, &T_O_B0, &err) ? T_O_B0 : gf::SE3()) * T_B_C_;
  NODELET_INFO("SLAM started: camera %s in frame %s, fusion mode %s", camera.toString().c_str(),
               camera_frame.c_str(), config_.fusion_mode.c_str());
  return true;
}

void SlamNodelet::onFrame(const sensor_msgs::ImageConstPtr& rgb_msg,
                          const sensor_msgs::ImageConstPtr& depth_msg,
                          const sensor_msgs::CameraInfoConstPtr& info_msg) {
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) {
    ++frames_dropped_;  // still busy with the previous frame: stay real-time
    return;
  }
  ++frames_in_;
  const ros::Time stamp = depth_msg->header.stamp;
  auto reject = [&](const std::string& why) {
    ++frames_rejected_;
    last_problem_ = why;
    NODELET_ERROR_THROTTLE(2.0, "frame at %.3f skipped: %s", stamp.toSec(), why.c_str());
  };
  if (!last_stamp_.isZero() && stamp + ros::Duration(1.0) < last_stamp_) {
    NODELET_WARN("time went backwards (%.3f after %.3f, e.g. a looping rosbag): resetting the map",
                 stamp.toSec(), last_stamp_.toSec());
    system_.reset();
    path_.poses.clear();
    last_stamp_ = ros::Time();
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
  if (!ensureSystem(camera, depth_msg->header.frame_id, stamp)) return reject(last_problem_);

  // Odometry at the image stamp through TF; without it the frame is tracked visually.
  gf::SE3 T_O_B;
  const bool have_odo = lookupOdometry(stamp, &T_O_B, &err);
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
    NODELET_WARN_THROTTLE(5.0, "%s; tracking visually", err.c_str());
  }

  gf::SystemFrameResult r;
  try {
    r = system_->processFrame(gf::makeFrame(stamp.toSec(), rgb, depth));
  } catch (const std::exception& e) {
    return reject(std::string("processing failed: ") + e.what());
  }
  if (r.frame.rejected()) return reject(r.frame.message);
  for (const std::string& e : r.events) NODELET_WARN_THROTTLE(1.0, "%s", e.c_str());
  ++frames_processed_;
  last_stamp_ = stamp;
  last_result_ = r;

  const gf::SE3 T_map_C = T_map_W_ * r.T_W_C;
  geometry_msgs::PoseStamped pose;
  pose.header.stamp = stamp;
  pose.header.frame_id = config_.map_frame;
  pose.pose = toPose(T_map_C);
  pose_pub_.publish(pose);
  path_.poses.push_back(pose);
  path_.header.stamp = stamp;
  path_pub_.publish(path_);
  if (have_odo) {
    // map -> odom such that map -> odom -> base equals the SLAM estimate.
    const gf::SE3 T_map_B = T_map_C * T_B_C_.inverse();
    geometry_msgs::TransformStamped tf;
    tf.header.stamp = stamp;
    tf.header.frame_id = config_.map_frame;
    tf.child_frame_id = config_.odom_frame;
    tf.transform = toTransform(T_map_B * T_O_B.inverse());
    tf_broadcaster_.sendTransform(tf);
  }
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
  status.level = diagnostic_msgs::DiagnosticStatus::OK;
  status.message = "configured";
  for (const auto& [key, value] : config_.toKeyValues()) add(status, key, value);
  array.status.push_back(status);

  diagnostic_msgs::DiagnosticStatus track;
  track.name = getName() + ": tracking";
  track.hardware_id = "groundfusion";
  {
    std::lock_guard<std::mutex> lock(mutex_);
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
      add(track, "icp_inlier_ratio", std::to_string(h.icp_inlier_ratio));
      add(track, "icp_rmse_m", std::to_string(h.icp_rmse_m));
      add(track, "odometry_used", last_result_.odometry_used ? "true" : "false");
      add(track, "failures", std::to_string(system_->stats().failures));
      add(track, "recoveries", std::to_string(system_->stats().recoveries));
    }
    add(track, "frames_in", std::to_string(frames_in_));
    add(track, "frames_processed", std::to_string(frames_processed_));
    add(track, "frames_dropped_busy", std::to_string(frames_dropped_));
    add(track, "frames_rejected", std::to_string(frames_rejected_));
    if (!last_problem_.empty()) add(track, "last_problem", last_problem_);
  }
  array.status.push_back(track);
  diagnostics_pub_.publish(array);
}

}  // namespace groundfusion_ros

PLUGINLIB_EXPORT_CLASS(groundfusion_ros::SlamNodelet, nodelet::Nodelet)
