// The SLAM nodelet: owns a groundfusion::SlamSystem (dense tracking + surfel map
// + odometry fusion) and translates between it and ROS.
//
//  subscribes  rgb_topic, depth_topic, camera_info_topic (message_filters sync,
//              approximate or exact by parameter); odometry through TF
//              (odom_frame -> base_frame at each image stamp, waiting tf_wait_s)
//  publishes   ~pose (geometry_msgs/PoseStamped, camera in map_frame), ~path
//              (nav_msgs/Path), TF map_frame -> odom_frame (REP-105), /diagnostics
//              (configuration, tracking state, fusion weight a, disagreement d,
//              inlier ratio, residual, frames in / processed / dropped / rejected)
// The map frame is the odom frame at the first processed frame (z up, floor
// plane), so the map is gravity-aligned for the OctoMap and the 2D grid.
//
// Threading: the sync callback runs on a manager thread; a frame that arrives
// while the previous one is still being processed is dropped (counted), so the
// node never falls behind the camera. `mutex_` guards the system and the
// statistics; the diagnostics timer takes it too.
#pragma once

#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <memory>
#include <mutex>
#include <string>

#include "groundfusion_core/system/slam_system.h"
#include "groundfusion_ros/ros_params.h"

namespace groundfusion_ros {

class SlamNodelet : public nodelet::Nodelet {
 public:
  SlamNodelet() = default;
  ~SlamNodelet() override;

 private:
  using ApproxPolicy = message_filters::sync_policies::ApproximateTime<
      sensor_msgs::Image, sensor_msgs::Image, sensor_msgs::CameraInfo>;
  using ExactPolicy = message_filters::sync_policies::ExactTime<
      sensor_msgs::Image, sensor_msgs::Image, sensor_msgs::CameraInfo>;

  void onInit() override;
  void onFrame(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth,
               const sensor_msgs::CameraInfoConstPtr& info);
  void publishDiagnostics(const ros::TimerEvent&);
  /// Creates the system on the first frame (needs intrinsics and the extrinsic).
  bool ensureSystem(const groundfusion::PinholeCamera& camera, const std::string& camera_frame,
                    const ros::Time& stamp);
  bool lookupOdometry(const ros::Time& stamp, groundfusion::SE3* T_O_B, std::string* error);

  SlamNodeConfig config_;
  bool configured_ = false;
  std::string config_error_;
  groundfusion::SlamSystemConfig system_config_;

  std::mutex mutex_;
  std::unique_ptr<groundfusion::SlamSystem> system_;
  groundfusion::PinholeCamera camera_;
  groundfusion::SE3 T_B_C_;
  groundfusion::SE3 T_map_W_;  // first camera frame in the map (= odom at start)
  ros::Time last_stamp_;
  std::string last_problem_;
  groundfusion::SystemFrameResult last_result_;
  unsigned long frames_in_ = 0, frames_processed_ = 0, frames_dropped_ = 0, frames_rejected_ = 0;

  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  message_filters::Subscriber<sensor_msgs::Image> rgb_sub_, depth_sub_;
  message_filters::Subscriber<sensor_msgs::CameraInfo> info_sub_;
  std::unique_ptr<message_filters::Synchronizer<ApproxPolicy>> approx_sync_;
  std::unique_ptr<message_filters::Synchronizer<ExactPolicy>> exact_sync_;
  ros::Publisher pose_pub_, path_pub_, diagnostics_pub_;
  nav_msgs::Path path_;
  ros::Timer diagnostics_timer_;
};

}  // namespace groundfusion_ros
