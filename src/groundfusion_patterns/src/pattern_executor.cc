// pattern_executor: drives the base through Movement Pattern 1 or 2
// (groundfusion_core/motion/movement_patterns.h, or planned over an area by
// motion/pattern_planner.h) closed-loop on odometry.
//
// At rate_hz it publishes the executor's velocity command on the Kobuki's
// velocity topic. It stops at once on a bumper press, a cliff, or ~stop
// (until ~resume); it pauses, braking within the acceleration limits, while
// the depth image shows an obstacle ahead, while the odometry is older than
// odom_timeout_s, or (with obstacle checks on) while the depth is older than
// depth_timeout_s, and goes on once that is over. Progress goes to ~progress.
// Bad parameters stop the node at start-up with their names; bad messages are
// reported (throttled) and treated as missing.
//
// Two ways to drive: the parameters' pattern through the services (~start, or
// autostart at the first odometry), and the ~execute action
// (groundfusion_msgs/ExecutePattern: the pattern, its parameters or an area,
// speeds and limits; groundfusion_patterns/pattern_request.h checks and plans
// it). A goal first brakes whatever runs, is refused with the reason if it
// cannot be driven (nothing moves), and ends completed, preempted (braked
// within the limits, the result once the base stands), or aborted (bumper,
// cliff, ~stop, odometry lost for odom_abort_s).
//
// Threading: one mutex guards the state. The spin thread runs the timer, the
// subscriptions, the services and the action server's goal / cancel
// callbacks (the preemption brakes at once from there); the action server's
// own thread runs onGoal (waits for the grid and TF, plans, then publishes
// feedback and the result). Lock order: the action server's lock, then the
// mutex; the action server is never called with the mutex held.
#include <actionlib/server/simple_action_server.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <ros/topic.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>

#include "groundfusion_core/motion/movement_patterns.h"
#include "groundfusion_core/odometry/camera_odometry.h"
#include "groundfusion_msgs/BumperEvent.h"
#include "groundfusion_msgs/CliffEvent.h"
#include "groundfusion_msgs/ExecutePatternAction.h"
#include "groundfusion_patterns/pattern_request.h"
#include "groundfusion_ros_common/conversions.h"
#include "groundfusion_ros_common/param_reader.h"
#include "groundfusion_ros_common/tf_lookup.h"

namespace gf = groundfusion;
namespace gp = groundfusion_patterns;

namespace {

using groundfusion_ros::param;
using groundfusion_ros::yawOf;
using ParamError = groundfusion_ros::ParameterError;
using Goal = groundfusion_msgs::ExecutePatternGoal;
using Result = groundfusion_msgs::ExecutePatternResult;
using Feedback = groundfusion_msgs::ExecutePatternFeedback;
using ActionServer = actionlib::SimpleActionServer<groundfusion_msgs::ExecutePatternAction>;

const char* side(uint8_t s) { return s == 0 ? "left" : s == 1 ? "centre" : s == 2 ? "right" : "?"; }

std::string fmt(const char* f, double a) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), f, a);
  return buf;
}

/// The goal onto the node's request: fields marked (*) in the action take
/// the node's value when 0; the others are taken as given.
bool requestFromGoal(const Goal& g, const gp::PatternRequest& node, gp::PatternRequest* r, std::string* why) {
  *r = node;
  r->pattern = g.pattern;
  switch (g.area) {
    case Goal::AREA_NONE: r->area = gp::PatternArea::kNone; break;
    case Goal::AREA_RECTANGLE: r->area = gp::PatternArea::kRectangle; break;
    case Goal::AREA_GRID: r->area = gp::PatternArea::kGrid; break;
    default:
      *why = "area must be 0 (none), 1 (rectangle) or 2 (grid), got " + std::to_string(g.area);
      return false;
  }
  auto pick = [](double v, double def) { return v == 0.0 ? def : v; };
  auto picki = [](int v, int def) { return v == 0 ? def : v; };
  r->pattern1.spots = picki(g.spots, node.pattern1.spots);
  r->pattern1.spacing_m = pick(g.spacing_m, node.pattern1.spacing_m);
  r->pattern1.circle_rad = g.circle_deg == 0.0 ? node.pattern1.circle_rad : g.circle_deg * M_PI / 180.0;
  r->pattern1.settle_s = g.settle_s;
  r->pattern2.loops = picki(g.loops, node.pattern2.loops);
  r->pattern2.length_m = pick(g.length_m, node.pattern2.length_m);
  r->pattern2.width_m = pick(g.width_m, node.pattern2.width_m);
  r->pattern2.growth_m = g.growth_m;
  r->pattern2.clockwise = g.clockwise;
  r->pattern2.settle_s = g.settle_s;
  r->rectangle.origin_x_m = g.rect_x_m;
  r->rectangle.origin_y_m = g.rect_y_m;
  r->rectangle.yaw_rad = g.rect_yaw_rad;
  r->rectangle.size_x_m = g.rect_size_x_m;
  r->rectangle.size_y_m = g.rect_size_y_m;
  gf::PatternPlannerConfig& p = r->planner;
  p.safety_margin_m = pick(g.safety_margin_m, node.planner.safety_margin_m);
  p.spot_spacing_m = pick(g.spot_spacing_m, node.planner.spot_spacing_m);
  p.loop_length_m = pick(g.loop_length_m, node.planner.loop_length_m);
  p.loop_width_m = pick(g.loop_width_m, node.planner.loop_width_m);
  p.overlap = g.overlap;
  p.circle_rad = r->pattern1.circle_rad;
  p.clockwise = g.clockwise;
  p.spot_settle_s = p.loop_settle_s = g.settle_s;
  gf::PatternExecutorConfig& e = r->executor;
  e.follower.linear_speed_mps = pick(g.linear_speed_mps, node.executor.follower.linear_speed_mps);
  e.follower.angular_speed_radps = pick(g.angular_speed_radps, node.executor.follower.angular_speed_radps);
  e.max_v_mps = pick(g.max_v_mps, node.executor.max_v_mps);
  e.max_w_radps = pick(g.max_w_radps, node.executor.max_w_radps);
  e.max_accel_mps2 = pick(g.max_accel_mps2, node.executor.max_accel_mps2);
  e.max_alpha_radps2 = pick(g.max_alpha_radps2, node.executor.max_alpha_radps2);
  return true;
}

gf::PlanningGrid gridFromMsg(const nav_msgs::OccupancyGrid& m) {
  gf::PlanningGrid g;
  g.width = static_cast<int>(m.info.width);
  g.height = static_cast<int>(m.info.height);
  g.resolution_m = m.info.resolution;
  g.origin_x_m = m.info.origin.position.x;
  g.origin_y_m = m.info.origin.position.y;
  g.origin_yaw_rad = yawOf(m.info.origin.orientation);
  g.data = m.data;
  return g;
}

class PatternNode {
 public:
  PatternNode(ros::NodeHandle nh, ros::NodeHandle pnh) : nh_(nh), pnh_(pnh) {
    auto bad = [&](const std::string& name, const std::string& why) {
      throw ParamError("parameter " + pnh_.getNamespace() + "/" + name + ": " + why);
    };
    // The parameters' pattern, also the defaults of the goals' fields.
    gp::PatternRequest& r = node_request_;
    r.pattern = param(pnh_, "pattern", 1);
    gf::Pattern1Config& p1 = r.pattern1;
    p1.spots = param(pnh_, "spots", p1.spots);
    p1.spacing_m = param(pnh_, "spacing_m", p1.spacing_m);
    p1.circle_rad = param(pnh_, "circle_deg", p1.circle_rad * 180.0 / M_PI) * M_PI / 180.0;
    gf::Pattern2Config& p2 = r.pattern2;
    p2.loops = param(pnh_, "loops", p2.loops);
    p2.length_m = param(pnh_, "length_m", p2.length_m);
    p2.width_m = param(pnh_, "width_m", p2.width_m);
    p2.growth_m = param(pnh_, "growth_m", p2.growth_m);
    p2.clockwise = param(pnh_, "clockwise", p2.clockwise);
    p1.settle_s = p2.settle_s = param(pnh_, "settle_s", p1.settle_s);
    gf::PatternPlannerConfig& pc = r.planner;
    pc.safety_margin_m = param(pnh_, "safety_margin_m", pc.safety_margin_m);
    pc.spot_spacing_m = param(pnh_, "spot_spacing_m", pc.spot_spacing_m);
    pc.loop_length_m = param(pnh_, "loop_length_m", pc.loop_length_m);
    pc.loop_width_m = param(pnh_, "loop_width_m", pc.loop_width_m);
    pc.overlap = param(pnh_, "overlap", pc.overlap);
    pc.free_threshold = param(pnh_, "free_threshold", pc.free_threshold);
    pc.base_max_v_mps = param(pnh_, "base_max_v_mps", pc.base_max_v_mps);
    pc.base_max_w_radps = param(pnh_, "base_max_w_radps", pc.base_max_w_radps);
    pc.base_max_accel_mps2 = param(pnh_, "base_max_accel_mps2", pc.base_max_accel_mps2);
    pc.base_max_alpha_radps2 = param(pnh_, "base_max_alpha_radps2", pc.base_max_alpha_radps2);
    pc.circle_rad = p1.circle_rad;
    pc.clockwise = p2.clockwise;
    pc.spot_settle_s = pc.loop_settle_s = p1.settle_s;
    gf::PatternExecutorConfig& ec = r.executor;
    ec.follower.linear_speed_mps = param(pnh_, "linear_speed_mps", ec.follower.linear_speed_mps);
    ec.follower.angular_speed_radps = param(pnh_, "angular_speed_radps", ec.follower.angular_speed_radps);
    ec.max_v_mps = param(pnh_, "max_v_mps", ec.max_v_mps);
    ec.max_w_radps = param(pnh_, "max_w_radps", ec.max_w_radps);
    ec.max_accel_mps2 = param(pnh_, "max_accel_mps2", ec.max_accel_mps2);
    ec.max_alpha_radps2 = param(pnh_, "max_alpha_radps2", ec.max_alpha_radps2);
    ec.max_decel_mps2 = param(pnh_, "max_decel_mps2", ec.max_decel_mps2);
    ec.max_decel_alpha_radps2 = param(pnh_, "max_decel_alpha_radps2", ec.max_decel_alpha_radps2);
    ec.obstacle_clear_s = param(pnh_, "obstacle_clear_s", ec.obstacle_clear_s);
    const gp::PlannedRequest planned = gp::planRequest(r, gf::DrivePose2{}, nullptr, nullptr);
    if (!planned.ok) bad("pattern " + std::to_string(r.pattern), planned.message);
    try {
      gp::plannerConfigOf(r).validate();
    } catch (const std::invalid_argument& e) {
      bad("safety_margin_m, spot_spacing_m, loop_*, overlap, free_threshold", e.what());
    }
    node_segments_ = planned.segments;
    node_description_ = planned.description;
    node_limits_ = gp::limitsOf(planned.executor);
    executor_ = std::make_unique<gf::PatternExecutor>(node_segments_, planned.executor);
    description_ = node_description_;

    check_obstacles_ = param(pnh_, "check_obstacles", true);
    obstacle_.stop_distance_m = param(pnh_, "obstacle_stop_distance_m", obstacle_.stop_distance_m);
    obstacle_.half_width_m = param(pnh_, "obstacle_half_width_m", obstacle_.half_width_m);
    obstacle_.min_height_m = param(pnh_, "obstacle_min_height_m", obstacle_.min_height_m);
    obstacle_.max_height_m = param(pnh_, "obstacle_max_height_m", obstacle_.max_height_m);
    obstacle_.min_points = param(pnh_, "obstacle_min_points", obstacle_.min_points);
    try {
      obstacle_.validate();
    } catch (const std::invalid_argument& e) {
      bad("obstacle_*", e.what());
    }
    if (check_obstacles_) {
      const std::string ext = param<std::string>(pnh_, "extrinsic", "");
      if (ext.empty()) bad("extrinsic", "required with check_obstacles (the camera-to-base calibration YAML)");
      try {
        T_B_C_ = gf::readExtrinsicYaml(ext).T_parent_child;
      } catch (const std::exception& e) {
        bad("extrinsic", e.what());
      }
    }
    rate_hz_ = param(pnh_, "rate_hz", 20.0);
    if (!(rate_hz_ >= 5.0 && rate_hz_ <= 200.0)) bad("rate_hz", "must be in [5, 200]");
    odom_timeout_s_ = param(pnh_, "odom_timeout_s", 0.5);
    depth_timeout_s_ = param(pnh_, "depth_timeout_s", 1.0);
    if (!(odom_timeout_s_ > 0.0)) bad("odom_timeout_s", "must be > 0");
    if (!(depth_timeout_s_ > 0.0)) bad("depth_timeout_s", "must be > 0");
    odom_abort_s_ = param(pnh_, "odom_abort_s", 5.0);
    if (!(odom_abort_s_ >= odom_timeout_s_)) bad("odom_abort_s", "must be >= odom_timeout_s");
    feedback_rate_hz_ = param(pnh_, "feedback_rate_hz", 5.0);
    if (!(feedback_rate_hz_ >= 0.5 && feedback_rate_hz_ <= 50.0)) bad("feedback_rate_hz", "must be in [0.5, 50]");
    grid_topic_ = param<std::string>(pnh_, "grid_topic", "/map");
    grid_timeout_s_ = param(pnh_, "grid_timeout_s", 2.0);
    if (!(grid_timeout_s_ > 0.0)) bad("grid_timeout_s", "must be > 0");
    autostart_ = param(pnh_, "autostart", false);
    shutdown_when_done_ = param(pnh_, "shutdown_when_done", false);

    cmd_pub_ = nh_.advertise<geometry_msgs::Twist>(
        param<std::string>(pnh_, "cmd_topic", "/mobile_base/commands/velocity"), 10);
    progress_pub_ = pnh_.advertise<std_msgs::String>("progress", 10, true);
    odom_topic_ = param<std::string>(pnh_, "odom_topic", "/odom");
    odom_sub_ = nh_.subscribe(odom_topic_, 50, &PatternNode::onOdom, this);
    bumper_sub_ = nh_.subscribe(param<std::string>(pnh_, "bumper_topic", "/mobile_base/events/bumper"), 10,
                                &PatternNode::onBumper, this);
    cliff_sub_ = nh_.subscribe(param<std::string>(pnh_, "cliff_topic", "/mobile_base/events/cliff"), 10,
                               &PatternNode::onCliff, this);
    if (check_obstacles_) {
      depth_sub_ = nh_.subscribe(param<std::string>(pnh_, "depth_topic", "/camera/depth_registered/image_raw"),
                                 2, &PatternNode::onDepth, this);
      info_sub_ = nh_.subscribe(param<std::string>(pnh_, "camera_info_topic", "/camera/rgb/camera_info"), 2,
                                &PatternNode::onInfo, this);
    }
    start_srv_ = pnh_.advertiseService("start", &PatternNode::onStart, this);
    stop_srv_ = pnh_.advertiseService("stop", &PatternNode::onStop, this);
    resume_srv_ = pnh_.advertiseService("resume", &PatternNode::onResume, this);
    timer_ = nh_.createTimer(ros::Duration(1.0 / rate_hz_), &PatternNode::onTimer, this);
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_, nh_);
    action_ = std::make_unique<ActionServer>(
        pnh_, "execute", [this](const Goal::ConstPtr& g) { onGoal(g); }, false);
    action_->registerPreemptCallback([this] { onPreempt(); });
    action_->start();
    ROS_INFO("patterns: %s, %zu segments, at most %.2f m/s and %.2f rad/s; obstacle check %s; %s; "
             "action %s",
             description_.c_str(), node_segments_.size(), ec.max_v_mps, ec.max_w_radps,
             check_obstacles_ ? "on" : "off", autostart_ ? "starts with the first odometry" : "waits for ~start",
             pnh_.resolveName("execute").c_str());
  }

 private:
  enum class GoalPhase { kNone, kPreparing, kDriving };

  void onOdom(const nav_msgs::Odometry::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    const double x = m->pose.pose.position.x, y = m->pose.pose.position.y;
    const double yaw = yawOf(m->pose.pose.orientation);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(yaw)) {
      ROS_ERROR_THROTTLE(2.0, "patterns: odometry with non-finite values ignored");
      return;
    }
    // The follower needs the yaw unwrapped (a circle is 2 pi of it).
    double dyaw = 0.0;
    if (have_odom_) {
      dyaw = std::remainder(yaw - last_yaw_, 2.0 * M_PI);
      yaw_unwrapped_ += dyaw;
    } else {
      yaw_unwrapped_ = yaw;
    }
    last_yaw_ = yaw;
    if (phase_ == GoalPhase::kDriving && !goal_end_) {
      driven_m_ += std::hypot(x - pose_.x, y - pose_.y);
      turned_rad_ += std::abs(dyaw);
    }
    pose_ = {x, y, yaw_unwrapped_};
    if (!m->header.frame_id.empty()) odom_frame_ = m->header.frame_id;
    // The message's stamp (the receipt time can be 0 before the first /clock).
    odom_stamp_ = m->header.stamp.isZero() ? ros::Time::now() : m->header.stamp;
    have_odom_ = true;
  }

  void onBumper(const groundfusion_msgs::BumperEvent::ConstPtr& m) {
    if (m->state != groundfusion_msgs::BumperEvent::PRESSED) return;
    std::lock_guard<std::mutex> lock(mutex_);
    executor_->stop(std::string("bumper ") + side(m->bumper) + " pressed");
    publishStop();
    ROS_WARN("patterns: %s (call ~resume to go on)", executor_->progress().c_str());
  }

  void onCliff(const groundfusion_msgs::CliffEvent::ConstPtr& m) {
    if (m->state != groundfusion_msgs::CliffEvent::CLIFF) return;
    std::lock_guard<std::mutex> lock(mutex_);
    executor_->stop(std::string("cliff ") + side(m->sensor));
    publishStop();
    ROS_WARN("patterns: %s (call ~resume to go on)", executor_->progress().c_str());
  }

  void onInfo(const sensor_msgs::CameraInfo::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string err;
    gf::PinholeCamera c;
    gf::LensDistortion d;
    if (!groundfusion_ros::cameraInfoToPinhole(*m, &c, &d, &err)) {
      ROS_ERROR_THROTTLE(5.0, "patterns: camera info ignored: %s", err.c_str());
      return;
    }
    camera_ = c;
    undistorter_.setCalibration(c, d);  // both checked: does not throw
    have_camera_ = true;
  }

  void onDepth(const sensor_msgs::Image::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!have_camera_) return;
    cv::Mat d;
    std::string err;
    if (!groundfusion_ros::imageToDepth(*m, &d, &err)) {
      ROS_ERROR_THROTTLE(2.0, "patterns: depth ignored: %s", err.c_str());
      return;
    }
    // Depth of a camera with lens distortion, rectified (nearest raw pixel).
    if (d.size() == cv::Size(camera_.width, camera_.height)) d = undistorter_.rectifyDepth(d);
    const gf::ObstacleCheck c = gf::checkObstacles(d, camera_, T_B_C_, obstacle_);
    if (!c.ok) {
      ROS_ERROR_THROTTLE(2.0, "patterns: depth ignored: %s", c.message.c_str());
      return;
    }
    blocked_ = c.blocked;
    nearest_m_ = c.nearest_m;
    depth_stamp_ = m->header.stamp.isZero() ? ros::Time::now() : m->header.stamp;
    have_depth_ = true;
  }

  void publishStop() {
    cmd_pub_.publish(geometry_msgs::Twist());
  }

  void onTimer(const ros::TimerEvent&) {
    std::lock_guard<std::mutex> lock(mutex_);
    tick(ros::Time::now());
  }

  /// One control step (the mutex held): the command, the braking of a
  /// preemption, the end of a goal, the progress.
  void tick(const ros::Time& now) {
    if (autostart_ && !autostarted_ && !started_ && have_odom_ && phase_ == GoalPhase::kNone) {
      executor_->start(now.toSec(), pose_);
      started_ = autostarted_ = true;
      ROS_INFO("patterns: started at odometry (%.3f, %.3f, %.1f deg)", pose_.x, pose_.y, pose_.yaw * 180 / M_PI);
    }
    if (!started_) {
      if (!braking_.empty()) {
        braking_.clear();
        cv_.notify_all();
      }
      return;
    }
    std::string hold = braking_;  // braking first: it pauses like a hold, down the ramp
    if (hold.empty() && (!have_odom_ || (now - odom_stamp_).toSec() > odom_timeout_s_)) {
      hold = "no odometry for " + fmt("%.1f s", have_odom_ ? (now - odom_stamp_).toSec() : 0.0);
    } else if (hold.empty() && check_obstacles_ &&
               (!have_depth_ || (now - depth_stamp_).toSec() > depth_timeout_s_)) {
      hold = "no depth image for the obstacle check";
    }
    const gf::PatternState before = executor_->state();
    const int segment_before = executor_->segmentIndex();
    const auto cmd = executor_->update(now.toSec(), pose_, check_obstacles_ && blocked_, hold);
    // Once done, commands go on until one is zero (the ramp ends at a stand):
    // the base must not keep the last small speed until its own timeout.
    if (executor_->state() != gf::PatternState::kDone || last_cmd_nonzero_) {
      geometry_msgs::Twist t;
      t.linear.x = cmd.first;
      t.angular.z = cmd.second;
      cmd_pub_.publish(t);
    }
    last_cmd_nonzero_ = cmd.first != 0.0 || cmd.second != 0.0;
    if (executor_->segmentIndex() != segment_before) segment_since_ = now;

    // A preemption (or a goal taking over the services' pattern) ends once
    // the ramp has brought the command to zero.
    if (!braking_.empty() && !last_cmd_nonzero_) {
      executor_->stop(braking_);
      if (phase_ == GoalPhase::kDriving && !goal_end_) endGoal(now, Result::PREEMPTED, braking_);
      braking_.clear();
      cv_.notify_all();
    }
    if (phase_ == GoalPhase::kDriving && !goal_end_) {
      const gf::PatternState s = executor_->state();
      if (s == gf::PatternState::kDone && !last_cmd_nonzero_) {
        endGoal(now, Result::COMPLETED, "completed");
      } else if (s == gf::PatternState::kStopped) {
        endGoal(now, Result::ABORTED, executor_->reason());
      } else if (s == gf::PatternState::kPaused && have_odom_ && (now - odom_stamp_).toSec() > odom_abort_s_) {
        const std::string why = "no odometry for " + fmt("%.1f s", (now - odom_stamp_).toSec());
        executor_->stop(why);
        publishStop();
        last_cmd_nonzero_ = false;
        endGoal(now, Result::ABORTED, why);
      }
    }

    std::string p = executor_->progress();
    if (executor_->state() == gf::PatternState::kPaused && executor_->reason() == "obstacle ahead") {
      p += fmt(" at %.2f m", nearest_m_);
    }
    if (p != last_progress_ || (now - last_progress_stamp_).toSec() >= 1.0) {
      if (executor_->state() != before) ROS_INFO("patterns: %s", p.c_str());
      std_msgs::String s;
      s.data = p;
      progress_pub_.publish(s);
      last_progress_ = p;
      last_progress_stamp_ = now;
    }
    if (executor_->state() == gf::PatternState::kDone && before != gf::PatternState::kDone) {
      ROS_INFO("patterns: %s done", description_.c_str());
    }
    if (executor_->state() == gf::PatternState::kDone && !last_cmd_nonzero_ && shutdown_when_done_ &&
        !goal_owned_) {
      ros::shutdown();
    }
    // A goal's pattern that has ended (its last command zero) publishes no more.
    if (goal_owned_ && goal_end_ && !last_cmd_nonzero_) started_ = false;
  }

  /// The result of the driving goal (the mutex held); onGoal sends it.
  void endGoal(const ros::Time& now, uint8_t outcome, const std::string& why) {
    Result r = goal_result_;
    r.outcome = outcome;
    r.message = why;
    r.segments_done = std::min(executor_->segmentIndex(), executor_->segmentCount());
    r.segment_count = executor_->segmentCount();
    r.distance_m = driven_m_;
    r.turned_rad = turned_rad_;
    r.duration_s = (now - goal_start_).toSec();
    r.end_x_m = pose_.x;
    r.end_y_m = pose_.y;
    r.end_yaw_rad = std::remainder(pose_.yaw, 2.0 * M_PI);
    goal_end_ = r;
    cv_.notify_all();
  }

  Feedback feedback(const ros::Time& now) const {
    Feedback f;
    const int i = executor_->segmentIndex(), n = executor_->segmentCount();
    f.segment = std::min(i + 1, n);
    f.segment_count = n;
    if (i < n) f.segment_type = gp::describeSegment(goal_segments_[static_cast<size_t>(i)]);
    const gp::PlanProgress::Left left = progress_.left(i, pose_, (now - segment_since_).toSec());
    f.progress = left.progress;
    f.distance_left_m = left.distance_m;
    f.time_left_s = left.time_s;
    f.distance_driven_m = driven_m_;
    if (!braking_.empty()) {
      f.state = Feedback::BRAKING;
      f.reason = braking_;
    } else if (executor_->state() == gf::PatternState::kPaused) {
      f.state = Feedback::PAUSED;
      f.reason = executor_->reason();
    } else if (executor_->state() == gf::PatternState::kStopped) {
      f.state = Feedback::STOPPED;
      f.reason = executor_->reason();
    } else {
      f.state = Feedback::RUNNING;
    }
    return f;
  }

  /// The action server's thread: one goal from its arrival to its result.
  void onGoal(const Goal::ConstPtr& goal) {
    using Clock = std::chrono::steady_clock;
    Result res;
    auto refuse = [&](const std::string& why) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        phase_ = GoalPhase::kNone;
      }
      res.outcome = Result::REFUSED;
      res.message = why;
      res.planned_coverage = -1.0;
      ROS_WARN("patterns: goal refused: %s", why.c_str());
      action_->setAborted(res, why);
    };
    {
      // Whatever runs (the services' pattern) brakes to a stand first.
      std::unique_lock<std::mutex> lock(mutex_);
      phase_ = GoalPhase::kPreparing;
      goal_end_.reset();
      const gf::PatternState s = executor_->state();
      if (started_ && (s == gf::PatternState::kRunning || s == gf::PatternState::kPaused) && braking_.empty()) {
        braking_ = "preempted by an action goal";
      }
      if (!cv_.wait_for(lock, std::chrono::seconds(10), [&] { return braking_.empty() || !ros::ok(); }) ||
          !ros::ok()) {
        lock.unlock();
        refuse("the running pattern did not come to a stand within 10 s");
        return;
      }
    }
    gp::PatternRequest request;
    std::string why;
    if (!requestFromGoal(*goal, node_request_, &request, &why)) return refuse(why);

    gf::DrivePose2 start;
    std::string frame;
    bool odometry = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      odometry = have_odom_ && (ros::Time::now() - odom_stamp_).toSec() <= odom_timeout_s_;
      start = pose_;
      frame = odom_frame_;
    }
    if (!odometry) return refuse("no odometry on " + odom_topic_ + " for the start pose");
    // An occupancy grid: the latest on its topic, the start pose in its frame.
    std::optional<gf::PlanningGrid> grid;
    gf::DrivePose2 start_in_area = start;
    if (request.area == gp::PatternArea::kGrid) {
      const std::string topic = goal->grid_topic.empty() ? grid_topic_ : goal->grid_topic;
      const auto m = ros::topic::waitForMessage<nav_msgs::OccupancyGrid>(topic, nh_, ros::Duration(grid_timeout_s_));
      if (!m) return refuse("no nav_msgs/OccupancyGrid on " + topic + fmt(" within %.1f s", grid_timeout_s_));
      grid = gridFromMsg(*m);
      const std::string grid_frame = m->header.frame_id.empty() ? frame : m->header.frame_id;
      if (grid_frame != frame) {
        gf::SE3 T;
        std::string err;
        if (!groundfusion_ros::lookupTransform(tf_buffer_, grid_frame, frame, ros::Time(0), grid_timeout_s_, &T,
                                               &err)) {
          return refuse("the grid's frame: " + err);
        }
        const Eigen::Vector3d p = T * Eigen::Vector3d(start.x, start.y, 0.0);
        start_in_area = {p.x(), p.y(), start.yaw + std::atan2(T.rotation()(1, 0), T.rotation()(0, 0))};
      }
    }
    const gp::PlannedRequest planned =
        gp::planRequest(request, start_in_area, grid ? &*grid : nullptr, &node_limits_);
    if (!planned.ok) return refuse(planned.message);
    if (action_->isPreemptRequested()) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        phase_ = GoalPhase::kNone;
      }
      res.outcome = Result::PREEMPTED;
      res.message = "preempted before it started";
      res.description = planned.description;
      action_->setPreempted(res, res.message);
      return;
    }

    {
      std::lock_guard<std::mutex> lock(mutex_);
      const ros::Time now = ros::Time::now();
      executor_ = std::make_unique<gf::PatternExecutor>(planned.segments, planned.executor);
      executor_->start(now.toSec(), pose_);
      goal_segments_ = planned.segments;
      progress_ = gp::PlanProgress(planned.segments, pose_,
                                   {planned.executor.follower.linear_speed_mps,
                                    planned.executor.follower.angular_speed_radps,
                                    planned.executor.max_accel_mps2, planned.executor.max_alpha_radps2});
      description_ = planned.description;
      goal_result_ = Result();
      goal_result_.description = planned.description;
      goal_result_.planned_distance_m = planned.estimate.length_m;
      goal_result_.planned_duration_s = planned.estimate.duration_s;
      goal_result_.planned_coverage = planned.coverage;
      goal_result_.frame_id = frame;
      goal_result_.start_x_m = pose_.x;
      goal_result_.start_y_m = pose_.y;
      goal_result_.start_yaw_rad = std::remainder(pose_.yaw, 2.0 * M_PI);
      goal_start_ = segment_since_ = now;
      driven_m_ = turned_rad_ = 0.0;
      goal_end_.reset();
      goal_owned_ = started_ = true;
      last_cmd_nonzero_ = true;
      phase_ = GoalPhase::kDriving;
    }
    ROS_INFO("patterns: goal accepted: %s (%zu segments, about %.1f m and %.0f s)%s%s", planned.description.c_str(),
             planned.segments.size(), planned.estimate.length_m, planned.estimate.duration_s,
             planned.coverage >= 0.0 ? "; " : "", planned.coverage >= 0.0 ? planned.message.c_str() : "");

    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / feedback_rate_hz_));
    auto next_feedback = Clock::now();
    bool ended = false;
    while (!ended) {
      std::optional<Feedback> fb;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait_until(lock, next_feedback, [&] { return goal_end_.has_value() || !ros::ok(); });
        if (!goal_end_ && !ros::ok()) {
          executor_->stop("shutting down");
          publishStop();
          endGoal(ros::Time::now(), Result::ABORTED, "shutting down");
        }
        if (goal_end_) {
          res = *goal_end_;
          phase_ = GoalPhase::kNone;
          ended = true;
        } else if (Clock::now() >= next_feedback) {
          fb = feedback(ros::Time::now());
          next_feedback = std::max(next_feedback + period, Clock::now());
        }
      }
      if (fb) action_->publishFeedback(*fb);
      // Also a cancel that came between the goal's acceptance and its start.
      if (!ended && action_->isPreemptRequested()) onPreempt();
    }
    ROS_INFO("patterns: goal %s: %s (%.2f m, %.1f s)",
             res.outcome == Result::COMPLETED ? "completed" : res.outcome == Result::PREEMPTED ? "preempted"
                                                                                              : "aborted",
             res.message.c_str(), res.distance_m, res.duration_s);
    if (res.outcome == Result::COMPLETED) {
      action_->setSucceeded(res, res.message);
    } else if (res.outcome == Result::PREEMPTED) {
      action_->setPreempted(res, res.message);
    } else {
      action_->setAborted(res, res.message);
    }
  }

  /// A cancel or a new goal (the spin thread, under the action server's
  /// lock; also from onGoal): the driving goal brakes now.
  void onPreempt() {
    const bool replaced = action_->isNewGoalAvailable();
    std::lock_guard<std::mutex> lock(mutex_);
    if (phase_ != GoalPhase::kDriving || goal_end_ || !braking_.empty()) return;
    braking_ = replaced ? "preempted by a new goal" : "preempted";
    ROS_INFO("patterns: %s: braking", braking_.c_str());
    tick(ros::Time::now());  // the first braking command at once
  }

  bool onStart(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (phase_ != GoalPhase::kNone) {
      res.success = false;
      res.message = "an action goal is running: cancel it first";
      return true;
    }
    if (!have_odom_) {
      res.success = false;
      res.message = "no odometry yet";
      return true;
    }
    if (goal_owned_) {  // the parameters' pattern again
      executor_ = std::make_unique<gf::PatternExecutor>(node_segments_, node_request_.executor);
      description_ = node_description_;
      goal_owned_ = false;
    }
    executor_->start(ros::Time::now().toSec(), pose_);
    started_ = true;
    last_cmd_nonzero_ = true;
    res.success = true;
    res.message = "started " + description_ + " at the current pose";
    return true;
  }

  bool onStop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    std::lock_guard<std::mutex> lock(mutex_);
    executor_->stop("stop command");
    publishStop();
    res.success = true;
    res.message = executor_->progress();
    return true;
  }

  bool onResume(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (goal_owned_) {
      res.success = false;
      res.message = "the stopped pattern was an action goal's, which has ended: send a new goal (or ~start)";
      return true;
    }
    if (executor_->state() != gf::PatternState::kStopped) {
      res.success = false;
      res.message = std::string("not stopped (") + gf::toString(executor_->state()) + ")";
      return true;
    }
    executor_->resume();
    res.success = true;
    res.message = executor_->progress();
    return true;
  }

  ros::NodeHandle nh_, pnh_;
  std::mutex mutex_;
  std::condition_variable cv_;  // goal_end_ set, braking_ over
  // The parameters' pattern (~start, autostart), the defaults of goals.
  gp::PatternRequest node_request_;
  std::vector<gf::DriveSegment> node_segments_;
  std::string node_description_;
  gp::CommandLimits node_limits_;
  std::unique_ptr<gf::PatternExecutor> executor_;  // the parameters' or a goal's
  std::string description_;
  gf::ObstacleConfig obstacle_;
  bool check_obstacles_ = true;
  gf::SE3 T_B_C_;
  gf::PinholeCamera camera_;
  gf::Undistorter undistorter_;  // camera_info's distortion (identity without)
  bool have_camera_ = false, have_depth_ = false, have_odom_ = false, blocked_ = false;
  double nearest_m_ = 0.0;
  double rate_hz_ = 20.0, odom_timeout_s_ = 0.5, depth_timeout_s_ = 1.0, odom_abort_s_ = 5.0;
  double feedback_rate_hz_ = 5.0, grid_timeout_s_ = 2.0;
  bool autostart_ = false, autostarted_ = false, started_ = false, shutdown_when_done_ = false;
  bool last_cmd_nonzero_ = true;
  gf::DrivePose2 pose_;
  double last_yaw_ = 0.0, yaw_unwrapped_ = 0.0;
  std::string odom_topic_, odom_frame_ = "odom", grid_topic_;
  ros::Time odom_stamp_, depth_stamp_, last_progress_stamp_;
  std::string last_progress_;
  // The action goal.
  GoalPhase phase_ = GoalPhase::kNone;
  bool goal_owned_ = false;   // executor_ is a goal's
  std::string braking_;       // non-empty: braking to a stand, for this reason
  std::vector<gf::DriveSegment> goal_segments_;
  gp::PlanProgress progress_;
  Result goal_result_;                 // filled at the start
  std::optional<Result> goal_end_;     // set when the goal has ended
  ros::Time goal_start_, segment_since_;
  double driven_m_ = 0.0, turned_rad_ = 0.0;
  ros::Publisher cmd_pub_, progress_pub_;
  ros::Subscriber odom_sub_, bumper_sub_, cliff_sub_, depth_sub_, info_sub_;
  ros::ServiceServer start_srv_, stop_srv_, resume_srv_;
  ros::Timer timer_;
  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::unique_ptr<ActionServer> action_;  // last: destroyed (its thread joined) first
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "groundfusion_patterns");
  ros::NodeHandle nh, pnh("~");
  std::unique_ptr<PatternNode> node;
  try {
    node = std::make_unique<PatternNode>(nh, pnh);
  } catch (const std::exception& e) {
    ROS_FATAL("patterns: %s", e.what());
    return 1;
  }
  ros::spin();
  return 0;
}
