#include "sim_node.h"

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <thread>

#include <visualization_msgs/MarkerArray.h>

#include "groundfusion_msgs/BumperEvent.h"
#include "groundfusion_ros_common/conversions.h"
#include "groundfusion_ros_common/param_reader.h"
#include "groundfusion_sim/scene_mesh.h"

namespace groundfusion {
namespace sim {

namespace {

geometry_msgs::TransformStamped toTransform(const SE3& T, const ros::Time& stamp,
                                            const std::string& parent, const std::string& child) {
  geometry_msgs::TransformStamped tf;
  tf.header.stamp = stamp;
  tf.header.frame_id = parent;
  tf.child_frame_id = child;
  const geometry_msgs::Pose p = groundfusion_ros::toPose(T);
  tf.transform.translation.x = p.position.x;
  tf.transform.translation.y = p.position.y;
  tf.transform.translation.z = p.position.z;
  tf.transform.rotation = p.orientation;
  return tf;
}

bool fileExists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

}  // namespace

SimNodeConfig SimNodeConfig::load(const ros::NodeHandle& pnh) {
  SimNodeConfig c;
  groundfusion_ros::ParamReader r(pnh);
  r.get("scenario", c.scenario);
  r.get("world", c.world);
  r.get("realtime_factor", c.realtime_factor);
  r.get("max_lag_s", c.max_lag_s);
  r.get("drive_script", c.drive_script);
  r.get("shutdown_when_done", c.shutdown_when_done);
  r.get("cmd_timeout_s", c.cmd_timeout_s);
  r.get("start_time_s", c.start_time_s);
  r.get("duration_s", c.duration_s);
  r.get("depth_encoding", c.depth_encoding);
  r.get("camera_tf", c.camera_tf);
  r.get("path_publish_period_s", c.path_publish_period_s);
  r.get("odom_frame", c.odom_frame);
  r.get("base_frame", c.base_frame);
  r.get("camera_link_frame", c.camera_link_frame);
  r.get("optical_frame", c.optical_frame);
  r.get("gt_world_frame", c.gt_world_frame);
  r.get("gt_base_frame", c.gt_base_frame);

  auto bad = [&](const std::string& name, const std::string& why) {
    throw std::invalid_argument("parameter " + pnh.resolveName(name) + ": " + why);
  };
  if (c.scenario.empty()) bad("scenario", "is required (a scenario YAML path or a name in config/scenarios/)");
  if (!fileExists(c.scenario)) {
    const std::string named = defaultConfigDir() + "/scenarios/" + c.scenario +
                              (c.scenario.size() > 5 && c.scenario.substr(c.scenario.size() - 5) == ".yaml" ? "" : ".yaml");
    if (!fileExists(named)) bad("scenario", "'" + c.scenario + "' is neither a file nor a shipped scenario (" + named + ")");
    c.scenario = named;
  }
  if (!c.world.empty() && !fileExists(c.world)) {
    const std::string named = defaultConfigDir() + "/worlds/" + c.world +
                              (c.world.size() > 5 && c.world.substr(c.world.size() - 5) == ".yaml" ? "" : ".yaml");
    if (!fileExists(named)) bad("world", "'" + c.world + "' is neither a file nor a shipped world (" + named + ")");
    c.world = named;
  }
  if (!(c.realtime_factor >= 0.0) || !std::isfinite(c.realtime_factor)) bad("realtime_factor", "must be >= 0");
  if (!(c.max_lag_s >= 0.0) || !std::isfinite(c.max_lag_s)) bad("max_lag_s", "must be >= 0");
  if (!(c.cmd_timeout_s > 0.0)) bad("cmd_timeout_s", "must be > 0");
  if (!(c.start_time_s > 0.0)) bad("start_time_s", "must be > 0 (stamp 0 means 'latest' in TF)");
  if (c.depth_encoding != "16UC1" && c.depth_encoding != "32FC1") {
    bad("depth_encoding", "must be 16UC1 or 32FC1, got '" + c.depth_encoding + "'");
  }
  if (c.camera_tf != "nominal" && c.camera_tf != "true") {
    bad("camera_tf", "must be 'nominal' or 'true', got '" + c.camera_tf + "'");
  }
  for (const std::string* f : {&c.odom_frame, &c.base_frame, &c.camera_link_frame, &c.optical_frame,
                               &c.gt_world_frame, &c.gt_base_frame}) {
    if (f->empty() || f->front() == '/') bad("*_frame", "frame names must be non-empty and not start with '/'");
  }
  if (c.gt_world_frame == c.odom_frame || c.gt_base_frame == c.base_frame) {
    bad("gt_world_frame", "the ground-truth frames must differ from the robot's frames");
  }
  return c;
}

SimNode::SimNode(ros::NodeHandle nh, ros::NodeHandle pnh, const SimNodeConfig& config,
                 const Scenario& scenario)
    : nh_(nh), pnh_(pnh), config_(config), sim_(std::make_unique<Simulator>(scenario)) {
  nh_.param("/use_sim_time", use_sim_time_, false);
  if (!use_sim_time_ && config_.realtime_factor != 1.0) {
    ROS_WARN("realtime_factor %.2f needs /use_sim_time; running in real time", config_.realtime_factor);
    config_.realtime_factor = 1.0;
  }
  velocity_sub_ = nh_.subscribe("/mobile_base/commands/velocity", 10, &SimNode::onVelocity, this);
  odom_pub_ = nh_.advertise<nav_msgs::Odometry>("/odom", 50);
  bumper_pub_ = nh_.advertise<groundfusion_msgs::BumperEvent>("/mobile_base/events/bumper", 10);
  rgb_pub_ = nh_.advertise<sensor_msgs::Image>("/camera/rgb/image_raw", 5);
  rgb_info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>("/camera/rgb/camera_info", 5);
  depth_pub_ = nh_.advertise<sensor_msgs::Image>("/camera/depth_registered/image_raw", 5);
  depth_info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>("/camera/depth_registered/camera_info", 5);
  gt_odom_pub_ = nh_.advertise<nav_msgs::Odometry>("/ground_truth/odom", 50);
  gt_camera_pub_ = nh_.advertise<geometry_msgs::PoseStamped>("/ground_truth/camera_pose", 10);
  gt_path_pub_ = nh_.advertise<nav_msgs::Path>("/ground_truth/path", 1, true);
  world_markers_pub_ = nh_.advertise<visualization_msgs::MarkerArray>("/ground_truth/world_markers", 1, true);
  if (use_sim_time_) clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
  gt_path_.header.frame_id = config_.gt_world_frame;
}

ros::Time SimNode::stampOf(double t_s) const { return base_stamp_ + ros::Duration(t_s); }

void SimNode::onVelocity(const geometry_msgs::Twist::ConstPtr& msg) {
  if (!std::isfinite(msg->linear.x) || !std::isfinite(msg->angular.z)) {
    ROS_ERROR_THROTTLE(1.0, "velocity command with non-finite values ignored");
    return;
  }
  if (config_.drive_script) {
    ROS_WARN_THROTTLE(5.0, "velocity command ignored: the scenario's scripted drive is driving");
    return;
  }
  sim_->setVelocityCommand(msg->linear.x, msg->angular.z);
  last_cmd_t_s_ = sim_->timeS();
  cmd_active_ = true;
}

void SimNode::publishStaticTransforms(const ros::Time& stamp) {
  const SE3 T_B_C = config_.camera_tf == "true" ? sim_->cameraToBase() : sim_->nominalCameraToBase();
  const SE3 T_link_C = Simulator::linkToOptical();
  const SE3 T_B_link = T_B_C * T_link_C.inverse();
  std::vector<geometry_msgs::TransformStamped> tfs{
      toTransform(T_B_link, stamp, config_.base_frame, config_.camera_link_frame),
      toTransform(T_link_C, stamp, config_.camera_link_frame, config_.optical_frame)};
  static_tf_.sendTransform(tfs);
}

void SimNode::publishWorldMarkers(const ros::Time& stamp) {
  const SceneMesh mesh = buildStaticScene(sim_->world());
  visualization_msgs::Marker m;
  m.header.stamp = stamp;
  m.header.frame_id = config_.gt_world_frame;
  m.ns = "world";
  m.id = 0;
  m.type = visualization_msgs::Marker::TRIANGLE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = 1.0;
  m.color.a = 1.0;
  // Leave out ceilings (downward faces above the robot) so rviz can look in.
  const double ceiling_z = sim_->scenario().robot.height_m + 0.3;
  for (int i = 0; i < mesh.static_triangles; ++i) {
    const MeshTriangle& tri = mesh.triangles[i];
    if (tri.normal.z() < -0.9f && tri.v[0].z() > ceiling_z) continue;
    const Face& face = mesh.faces[tri.face];
    if (!face.truth_visible) continue;
    const Eigen::Vector3f c = mesh.materials[face.material].color;
    // Simple shading by the normal so walls and floor read apart.
    const float shade = 0.6f + 0.4f * std::abs(tri.normal.z());
    std_msgs::ColorRGBA rgba;
    rgba.r = std::min(1.0f, c.x() * shade);
    rgba.g = std::min(1.0f, c.y() * shade);
    rgba.b = std::min(1.0f, c.z() * shade);
    rgba.a = 1.0f;
    for (const Eigen::Vector3f& v : tri.v) {
      geometry_msgs::Point p;
      p.x = v.x();
      p.y = v.y();
      p.z = v.z();
      m.points.push_back(p);
      m.colors.push_back(rgba);
    }
  }
  visualization_msgs::MarkerArray array;
  array.markers.push_back(m);
  world_markers_pub_.publish(array);
}

void SimNode::publishOdometry(const ros::Time& stamp) {
  const OdometryReading o = sim_->odometry();
  const SE3 T_O_B = SE3::fromXYYaw(o.x_m, o.y_m, o.yaw_rad);
  nav_msgs::Odometry msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = config_.odom_frame;
  msg.child_frame_id = config_.base_frame;
  msg.pose.pose = groundfusion_ros::toPose(T_O_B);
  msg.twist.twist.linear.x = o.v_mps;
  msg.twist.twist.angular.z = o.w_radps;
  // Kobuki-like covariances: x, y, yaw small; z, roll, pitch unobserved (large).
  for (int i : {0, 7}) msg.pose.covariance[i] = 1e-3;
  for (int i : {14, 21, 28}) msg.pose.covariance[i] = 1e6;
  msg.pose.covariance[35] = 1e-3;
  odom_pub_.publish(msg);
  tf_.sendTransform(toTransform(T_O_B, stamp, config_.odom_frame, config_.base_frame));

  const bool pressed = sim_->bumperPressed();
  if (pressed != bumper_pressed_) {
    groundfusion_msgs::BumperEvent ev;
    ev.bumper = groundfusion_msgs::BumperEvent::CENTER;
    ev.state = pressed ? groundfusion_msgs::BumperEvent::PRESSED : groundfusion_msgs::BumperEvent::RELEASED;
    bumper_pub_.publish(ev);
    bumper_pressed_ = pressed;
    if (pressed) ROS_WARN("bumper pressed at t = %.2f s: the base stopped at an obstacle", sim_->timeS());
  }
}

void SimNode::publishGroundTruth(const ros::Time& stamp) {
  const SE3 T_W_B = sim_->groundTruthBasePose();
  nav_msgs::Odometry gt;
  gt.header.stamp = stamp;
  gt.header.frame_id = config_.gt_world_frame;
  gt.child_frame_id = config_.gt_base_frame;
  gt.pose.pose = groundfusion_ros::toPose(T_W_B);
  const auto vw = sim_->groundTruthVelocity();
  gt.twist.twist.linear.x = vw.first;
  gt.twist.twist.angular.z = vw.second;
  gt_odom_pub_.publish(gt);
  tf_.sendTransform(toTransform(T_W_B, stamp, config_.gt_world_frame, config_.gt_base_frame));

  geometry_msgs::PoseStamped cam;
  cam.header.stamp = stamp;
  cam.header.frame_id = config_.gt_world_frame;
  cam.pose = groundfusion_ros::toPose(sim_->groundTruthCameraPose());
  gt_camera_pub_.publish(cam);

  if (config_.path_publish_period_s > 0.0) {
    geometry_msgs::PoseStamped p;
    p.header = cam.header;
    p.pose = gt.pose.pose;
    if (gt_path_.poses.empty() ||
        std::hypot(p.pose.position.x - gt_path_.poses.back().pose.position.x,
                   p.pose.position.y - gt_path_.poses.back().pose.position.y) > 0.01) {
      gt_path_.poses.push_back(p);
    }
    if (sim_->timeS() >= next_path_publish_s_) {
      gt_path_.header.stamp = stamp;
      gt_path_pub_.publish(gt_path_);
      next_path_publish_s_ = sim_->timeS() + config_.path_publish_period_s;
    }
  }
}

void SimNode::publishCamera(const ros::Time& stamp) {
  RenderedFrame frame = sim_->renderFrame();
  if (frame.dropped) {
    ++frames_dropped_;
    return;
  }
  const PinholeCamera cam = sim_->camera();
  sensor_msgs::CameraInfo info;
  info.header.stamp = stamp;
  info.header.frame_id = config_.optical_frame;
  info.width = cam.width;
  info.height = cam.height;
  const LensDistortion& lens = sim_->distortion();
  if (lens.isZero()) {
    info.distortion_model = "plumb_bob";
    info.D.assign(5, 0.0);
  } else {
    info.distortion_model = lens.model;
    info.D = lens.coefficients;
  }
  info.K = {cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0};
  info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.P = {cam.fx, 0.0, cam.cx, 0.0, 0.0, cam.fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0};

  sensor_msgs::Image rgb;
  rgb.header = info.header;
  rgb.width = cam.width;
  rgb.height = cam.height;
  rgb.encoding = "rgb8";
  rgb.step = cam.width * 3;
  rgb.data.resize(rgb.step * rgb.height);
  for (int y = 0; y < frame.rgb.rows; ++y) {
    std::memcpy(&rgb.data[y * rgb.step], frame.rgb.ptr<uint8_t>(y), rgb.step);
  }

  sensor_msgs::Image depth;
  depth.header = info.header;
  depth.width = cam.width;
  depth.height = cam.height;
  if (config_.depth_encoding == "16UC1") {
    depth.encoding = "16UC1";
    depth.step = cam.width * 2;
    depth.data.resize(depth.step * depth.height);
    for (int y = 0; y < frame.depth_m.rows; ++y) {
      const float* d = frame.depth_m.ptr<float>(y);
      uint16_t* out = reinterpret_cast<uint16_t*>(&depth.data[y * depth.step]);
      for (int x = 0; x < frame.depth_m.cols; ++x) {
        const float mm = d[x] * 1000.0f + 0.5f;
        out[x] = (d[x] > 0.0f && mm < 65535.0f) ? static_cast<uint16_t>(mm) : 0;
      }
    }
  } else {
    depth.encoding = "32FC1";
    depth.step = cam.width * 4;
    depth.data.resize(depth.step * depth.height);
    for (int y = 0; y < frame.depth_m.rows; ++y) {
      std::memcpy(&depth.data[y * depth.step], frame.depth_m.ptr<float>(y), depth.step);
    }
  }
  rgb_info_pub_.publish(info);
  depth_info_pub_.publish(info);
  rgb_pub_.publish(rgb);
  depth_pub_.publish(depth);
  ++frames_published_;
}

int SimNode::run() {
  const double cam_period = 1.0 / sim_->scenario().camera.rate_hz;
  const double odom_period = 1.0 / sim_->scenario().odometry.rate_hz;
  if (use_sim_time_) {
    base_stamp_ = ros::Time(config_.start_time_s);
    rosgraph_msgs::Clock clock;
    clock.clock = base_stamp_;
    clock_pub_.publish(clock);
  } else {
    base_stamp_ = ros::Time::now();
  }
  publishStaticTransforms(base_stamp_);
  publishWorldMarkers(base_stamp_);
  ROS_INFO("simulating scenario '%s' (%s), %s, realtime factor %.2f, %s",
           sim_->scenario().name.c_str(), sim_->scenario().file.c_str(),
           use_sim_time_ ? "simulated time on /clock" : "wall-clock time", config_.realtime_factor,
           config_.drive_script ? "scripted drive" : "driven by /mobile_base/commands/velocity");

  auto wall_start = std::chrono::steady_clock::now();
  // Slowing down changes stamps relative to the wall clock: only in simulated time.
  const bool slow_down = use_sim_time_ && config_.max_lag_s > 0.0;
  long cam_count = 0, odom_count = 0;
  double done_since_s = -1.0;
  while (ros::ok()) {
    const double t_cam = cam_count * cam_period, t_odom = odom_count * odom_period;
    const double t_next = std::min(t_cam, t_odom);
    if (config_.duration_s > 0.0 && t_next > config_.duration_s) break;
    if (config_.realtime_factor > 0.0) {
      const auto due = wall_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(t_next / config_.realtime_factor));
      const auto now = std::chrono::steady_clock::now();
      const double lag_s = std::chrono::duration<double>(now - due).count();
      if (slow_down && lag_s > config_.max_lag_s) {
        wall_start += now - due;  // this event is on time from now on; no burst
        slowed_s_ += lag_s;
        ++slowdowns_;
        ROS_WARN_THROTTLE(10.0, "simulation %.0f ms behind real time at t = %.2f s (rendering short of CPU: the "
                          "last camera frame took %.0f ms to render and publish, the slowest so far %.0f ms, "
                          "for a %.0f ms period): simulated time slows down (%.2f s in all so far)",
                          1e3 * lag_s, t_next, last_camera_ms_, max_camera_ms_, 1e3 * cam_period, slowed_s_);
      } else {
        std::this_thread::sleep_until(due);
      }
    }
    if (t_next > sim_->timeS()) sim_->step(t_next - sim_->timeS());
    const ros::Time stamp = stampOf(t_next);
    if (use_sim_time_) {
      rosgraph_msgs::Clock clock;
      clock.clock = stamp;
      clock_pub_.publish(clock);
    }
    ros::spinOnce();

    if (t_odom <= t_next) {
      if (config_.drive_script) {
        const auto vw = sim_->scriptedCommand();
        sim_->setVelocityCommand(vw.first, vw.second);
      } else if (cmd_active_ && sim_->timeS() - last_cmd_t_s_ > config_.cmd_timeout_s) {
        sim_->setVelocityCommand(0.0, 0.0);  // as the Kobuki: stop without commands
        cmd_active_ = false;
      }
      publishOdometry(stamp);
      publishGroundTruth(stamp);
      ++odom_count;
    }
    if (t_cam <= t_next) {
      const auto c0 = std::chrono::steady_clock::now();
      publishCamera(stamp);
      last_camera_ms_ = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
      max_camera_ms_ = std::max(max_camera_ms_, last_camera_ms_);
      ++cam_count;
    }
    if (config_.drive_script && config_.shutdown_when_done && sim_->scriptFinished()) {
      if (done_since_s < 0.0) done_since_s = sim_->timeS();
      if (sim_->timeS() - done_since_s >= sim_->scenario().settle_s) break;
    }
  }
  ROS_INFO("simulation ended at t = %.2f s: %lu frames published, %lu dropped", sim_->timeS(),
           frames_published_, frames_dropped_);
  if (slowdowns_ > 0) {
    ROS_INFO("the simulation fell more than max_lag_s = %.3f s behind real time %lu times and slowed "
             "down by %.2f s in all (achieved real-time factor %.3f of %.2f)",
             config_.max_lag_s, slowdowns_, slowed_s_,
             sim_->timeS() / (sim_->timeS() / config_.realtime_factor + slowed_s_), config_.realtime_factor);
  }
  return 0;
}

}  // namespace sim
}  // namespace groundfusion

int main(int argc, char** argv) {
  ros::init(argc, argv, "groundfusion_sim");
  ros::NodeHandle nh, pnh("~");
  using groundfusion::sim::SimNodeConfig;
  SimNodeConfig config;
  groundfusion::sim::Scenario scenario;
  try {
    config = SimNodeConfig::load(pnh);
    scenario = groundfusion::sim::loadScenario(config.scenario);
    if (!config.world.empty()) {
      scenario.world = groundfusion::sim::loadWorld(config.world);
      scenario.world_path = config.world;
    }
  } catch (const std::exception& e) {
    ROS_FATAL("groundfusion_sim not started: %s", e.what());
    return 1;
  }
  try {
    groundfusion::sim::SimNode node(nh, pnh, config, scenario);
    return node.run();
  } catch (const std::exception& e) {
    ROS_FATAL("groundfusion_sim failed: %s", e.what());
    return 1;
  }
}
