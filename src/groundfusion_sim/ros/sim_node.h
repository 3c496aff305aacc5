// The simulator's ROS node: runs a groundfusion_sim::Simulator live and speaks
// the topics and frames of the real TurtleBot2 (Kobuki) and OpenNI2 camera.
//
//  subscribes  /mobile_base/commands/velocity   geometry_msgs/Twist
//  publishes   /odom                           nav_msgs/Odometry (odom -> base_footprint)
//              /mobile_base/events/bumper      groundfusion_msgs/BumperEvent (on change)
//              /camera/rgb/image_raw           sensor_msgs/Image rgb8
//              /camera/rgb/camera_info         sensor_msgs/CameraInfo
//              /camera/depth_registered/image_raw    sensor_msgs/Image 16UC1 (mm) or 32FC1 (m)
//              /camera/depth_registered/camera_info  sensor_msgs/CameraInfo
//              /ground_truth/odom              nav_msgs/Odometry (gt_world -> gt_base_footprint)
//              /ground_truth/camera_pose       geometry_msgs/PoseStamped (gt_world)
//              /ground_truth/path              nav_msgs/Path (gt_world, base_footprint)
//              /ground_truth/world_markers     visualization_msgs/MarkerArray (latched:
//                                              the static world without its ceiling)
//              /clock                          rosgraph_msgs/Clock (when /use_sim_time)
//  TF          odom -> base_footprint (50 Hz), static base_footprint -> camera_link ->
//              camera_rgb_optical_frame; ground truth in a separate tree rooted at
//              gt_world so that it never disturbs map -> odom.
//
// Time: the simulation advances in events (odometry at 50 Hz, camera at 30 Hz).
// With /use_sim_time the node publishes /clock itself and paces simulated time at
// `realtime_factor` times the wall clock (0: as fast as possible); without it,
// it runs in real time and stamps are wall time.
//
// Threading: single-threaded; all callbacks run from run() via spinOnce().
#pragma once

#include <geometry_msgs/Twist.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>

#include <memory>
#include <string>

#include "groundfusion_sim/simulator.h"

namespace groundfusion {
namespace sim {

/// Parameters of the node (private namespace); units in the names.
struct SimNodeConfig {
  std::string scenario;               // scenario YAML: a path or a name in config/scenarios/
  std::string world;                  // optional: replaces the scenario's world (path or name)
  double realtime_factor = 1.0;       // simulated seconds per wall second; 0 = unpaced
  // With /use_sim_time: when the simulation falls further behind its schedule
  // than this (wall seconds; rendering starved of CPU), simulated time slows
  // down instead of catching up with a burst of frames, as Gazebo does and as
  // a camera never delivers faster than its rate. 0: catch up.
  double max_lag_s = 0.25;
  bool drive_script = false;          // drive the scenario's scripted drive
  bool shutdown_when_done = false;    // exit once the script is done (+ settle_s)
  double cmd_timeout_s = 0.6;         // stop the base without a command for this long
  double start_time_s = 100.0;        // simulated stamp of t = 0 (with /use_sim_time)
  double duration_s = 0.0;            // > 0: stop after this much simulated time
  std::string depth_encoding = "16UC1";  // 16UC1 (mm, as OpenNI2) or 32FC1 (m)
  std::string camera_tf = "nominal";  // static camera TF: nominal mount or true (with error)
  double path_publish_period_s = 0.5; // ground-truth path; <= 0 disables
  std::string odom_frame = "odom";
  std::string base_frame = "base_footprint";
  std::string camera_link_frame = "camera_link";
  std::string optical_frame = "camera_rgb_optical_frame";
  std::string gt_world_frame = "gt_world";
  std::string gt_base_frame = "gt_base_footprint";

  /// Reads and validates; throws std::invalid_argument naming the parameter.
  static SimNodeConfig load(const ros::NodeHandle& pnh);
};

class SimNode {
 public:
  SimNode(ros::NodeHandle nh, ros::NodeHandle pnh, const SimNodeConfig& config,
          const Scenario& scenario);
  /// Runs until ros::ok() is false, the duration is over, or the script is done
  /// (with shutdown_when_done). Returns the process exit code.
  int run();

 private:
  void onVelocity(const geometry_msgs::Twist::ConstPtr& msg);
  void publishOdometry(const ros::Time& stamp);
  void publishGroundTruth(const ros::Time& stamp);
  void publishCamera(const ros::Time& stamp);
  void publishStaticTransforms(const ros::Time& stamp);
  void publishWorldMarkers(const ros::Time& stamp);
  ros::Time stampOf(double t_s) const;

  ros::NodeHandle nh_, pnh_;
  SimNodeConfig config_;
  std::unique_ptr<Simulator> sim_;
  bool use_sim_time_ = false;
  ros::Time base_stamp_;

  ros::Subscriber velocity_sub_;
  ros::Publisher odom_pub_, bumper_pub_, rgb_pub_, rgb_info_pub_, depth_pub_, depth_info_pub_;
  ros::Publisher gt_odom_pub_, gt_camera_pub_, gt_path_pub_, clock_pub_, world_markers_pub_;
  tf2_ros::TransformBroadcaster tf_;
  tf2_ros::StaticTransformBroadcaster static_tf_;

  double last_cmd_t_s_ = -1e9;  // simulated time of the last velocity command
  bool cmd_active_ = false;
  bool bumper_pressed_ = false;
  nav_msgs::Path gt_path_;
  double next_path_publish_s_ = 0.0;
  unsigned long frames_published_ = 0, frames_dropped_ = 0;
  double slowed_s_ = 0.0;        // wall time added to the schedule (max_lag_s)
  unsigned long slowdowns_ = 0;  // times the schedule was moved
  double last_camera_ms_ = 0.0, max_camera_ms_ = 0.0;  // wall time of publishCamera (render + publish)
};

}  // namespace sim
}  // namespace groundfusion
