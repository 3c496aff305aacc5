// pattern_executor: drives the base through Movement Pattern 1 or 2
// (groundfusion_core/motion/movement_patterns.h) closed-loop on odometry.
//
// At rate_hz it publishes the executor's velocity command on the Kobuki's
// velocity topic. It stops at once on a bumper press, a cliff, or ~stop
// (until ~resume); it pauses, braking within the acceleration limits, while
// the depth image shows an obstacle ahead, while the odometry is older than
// odom_timeout_s, or (with obstacle checks on) while the depth is older than
// depth_timeout_s, and goes on once that is over. Progress goes to ~progress.
// Bad parameters stop the node at start-up with their names; bad messages are
// reported (throttled) and treated as missing.
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

#include "groundfusion_core/motion/movement_patterns.h"
#include "groundfusion_core/odometry/camera_odometry.h"
#include "groundfusion_msgs/BumperEvent.h"
#include "groundfusion_msgs/CliffEvent.h"
#include "groundfusion_ros_common/conversions.h"
#include "groundfusion_ros_common/param_reader.h"

namespace gf = groundfusion;

namespace {

using groundfusion_ros::param;
using groundfusion_ros::yawOf;
using ParamError = groundfusion_ros::ParameterError;

const char* side(uint8_t s) { return s == 0 ? "left" : s == 1 ? "centre" : s == 2 ? "right" : "?"; }

class PatternNode {
 public:
  PatternNode(ros::NodeHandle nh, ros::NodeHandle pnh) : nh_(nh), pnh_(pnh) {
    auto bad = [&](const std::string& name, const std::string& why) {
      throw ParamError("parameter " + pnh_.getNamespace() + "/" + name + ": " + why);
    };
    const int pattern = param(pnh_, "pattern", 1);
    std::vector<gf::DriveSegment> segments;
    try {
      if (pattern == 1) {
        gf::Pattern1Config p;
        p.spots = param(pnh_, "spots", p.spots);
        p.spacing_m = param(pnh_, "spacing_m", p.spacing_m);
        p.circle_rad = param(pnh_, "circle_deg", p.circle_rad * 180.0 / M_PI) * M_PI / 180.0;
        p.settle_s = param(pnh_, "settle_s", p.settle_s);
        segments = gf::pattern1Segments(p);
        char buf[96];
        std::snprintf(buf, sizeof(buf), "Pattern 1: %d spots %.2f m apart", p.spots, p.spacing_m);
        description_ = buf;
      } else if (pattern == 2) {
        gf::Pattern2Config p;
        p.loops = param(pnh_, "loops", p.loops);
        p.length_m = param(pnh_, "length_m", p.length_m);
        p.width_m = param(pnh_, "width_m", p.width_m);
        p.growth_m = param(pnh_, "growth_m", p.growth_m);
        p.clockwise = param(pnh_, "clockwise", p.clockwise);
        p.settle_s = param(pnh_, "settle_s", p.settle_s);
        segments = gf::pattern2Segments(p);
        char buf[96];
        std::snprintf(buf, sizeof(buf), "Pattern 2: %d loops from %.2f x %.2f m, growing %.2f m", p.loops,
                      p.length_m, p.width_m, p.growth_m);
        description_ = buf;
      } else {
        bad("pattern", "must be 1 or 2, got " + std::to_string(pattern));
      }
    } catch (const std::invalid_argument& e) {
      bad("pattern " + std::to_string(pattern), e.what());
    }
    gf::PatternExecutorConfig ec;
    ec.follower.linear_speed_mps = param(pnh_, "linear_speed_mps", ec.follower.linear_speed_mps);
    ec.follower.angular_speed_radps = param(pnh_, "angular_speed_radps", ec.follower.angular_speed_radps);
    ec.max_v_mps = param(pnh_, "max_v_mps", ec.max_v_mps);
    ec.max_w_radps = param(pnh_, "max_w_radps", ec.max_w_radps);
    ec.max_accel_mps2 = param(pnh_, "max_accel_mps2", ec.max_accel_mps2);
    ec.max_alpha_radps2 = param(pnh_, "max_alpha_radps2", ec.max_alpha_radps2);
    ec.obstacle_clear_s = param(pnh_, "obstacle_clear_s", ec.obstacle_clear_s);
    try {
      executor_ = std::make_unique<gf::PatternExecutor>(segments, ec);
    } catch (const std::invalid_argument& e) {
      bad("linear_speed_mps, angular_speed_radps, max_*", e.what());
    }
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
    autostart_ = param(pnh_, "autostart", true);
    shutdown_when_done_ = param(pnh_, "shutdown_when_done", false);

    cmd_pub_ = nh_.advertise<geometry_msgs::Twist>(
        param<std::string>(pnh_, "cmd_topic", "/mobile_base/commands/velocity"), 10);
    progress_pub_ = pnh_.advertise<std_msgs::String>("progress", 10, true);
    odom_sub_ = nh_.subscribe(param<std::string>(pnh_, "odom_topic", "/odom"), 50, &PatternNode::onOdom, this);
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
    ROS_INFO("patterns: %s, %zu segments, at most %.2f m/s and %.2f rad/s; obstacle check %s; %s",
             description_.c_str(), segments.size(), ec.max_v_mps, ec.max_w_radps,
             check_obstacles_ ? "on" : "off", autostart_ ? "starts with the first odometry" : "waits for ~start");
  }

 private:
  void onOdom(const nav_msgs::Odometry::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    const double x = m->pose.pose.position.x, y = m->pose.pose.position.y;
    const double yaw = yawOf(m->pose.pose.orientation);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(yaw)) {
      ROS_ERROR_THROTTLE(2.0, "patterns: odometry with non-finite values ignored");
      return;
    }
    // The follower needs the yaw unwrapped (a circle is 2 pi of it).
    if (have_odom_) {
      yaw_unwrapped_ += std::remainder(yaw - last_yaw_, 2.0 * M_PI);
    } else {
      yaw_unwrapped_ = yaw;
    }
    last_yaw_ = yaw;
    pose_ = {x, y, yaw_unwrapped_};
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
    if (!groundfusion_ros::cameraInfoToPinhole(*m, &c, &err)) {
      ROS_ERROR_THROTTLE(5.0, "patterns: camera info ignored: %s", err.c_str());
      return;
    }
    camera_ = c;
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
    const ros::Time now = ros::Time::now();
    if (autostart_ && !started_ && have_odom_) {
      executor_->start(now.toSec(), pose_);
      started_ = true;
      ROS_INFO("patterns: started at odometry (%.3f, %.3f, %.1f deg)", pose_.x, pose_.y, pose_.yaw * 180 / M_PI);
    }
    if (!started_) return;
    std::string hold;
    if (!have_odom_ || (now - odom_stamp_).toSec() > odom_timeout_s_) {
      char buf[64];
      std::snprintf(buf, sizeof(buf), "no odometry for %.1f s", have_odom_ ? (now - odom_stamp_).toSec() : 0.0);
      hold = buf;
    } else if (check_obstacles_ && (!have_depth_ || (now - depth_stamp_).toSec() > depth_timeout_s_)) {
      hold = "no depth image for the obstacle check";
    }
    const gf::PatternState before = executor_->state();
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
    std::string p = executor_->progress();
    if (executor_->state() == gf::PatternState::kPaused && executor_->reason() == "obstacle ahead") {
      char buf[32];
      std::snprintf(buf, sizeof(buf), " at %.2f m", nearest_m_);
      p += buf;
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
    if (executor_->state() == gf::PatternState::kDone && !last_cmd_nonzero_ && shutdown_when_done_) {
      ros::shutdown();
    }
  }

  bool onStart(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!have_odom_) {
      res.success = false;
      res.message = "no odometry yet";
      return true;
    }
    executor_->start(ros::Time::now().toSec(), pose_);
    started_ = true;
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
  std::unique_ptr<gf::PatternExecutor> executor_;
  std::string description_;
  gf::ObstacleConfig obstacle_;
  bool check_obstacles_ = true;
  gf::SE3 T_B_C_;
  gf::PinholeCamera camera_;
  bool have_camera_ = false, have_depth_ = false, have_odom_ = false, blocked_ = false;
  double nearest_m_ = 0.0;
  double rate_hz_ = 20.0, odom_timeout_s_ = 0.5, depth_timeout_s_ = 1.0;
  bool autostart_ = true, started_ = false, shutdown_when_done_ = false;
  bool last_cmd_nonzero_ = true;
  gf::DrivePose2 pose_;
  double last_yaw_ = 0.0, yaw_unwrapped_ = 0.0;
  ros::Time odom_stamp_, depth_stamp_, last_progress_stamp_;
  std::string last_progress_;
  ros::Publisher cmd_pub_, progress_pub_;
  ros::Subscriber odom_sub_, bumper_sub_, cliff_sub_, depth_sub_, info_sub_;
  ros::ServiceServer start_srv_, stop_srv_, resume_srv_;
  ros::Timer timer_;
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
