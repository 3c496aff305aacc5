// The SLAM nodelet: a thin ROS layer over groundfusion::Mapper (the mapping
// runtime that run_dataset drives offline too).
//
//  subscribes  rgb_topic, depth_topic, camera_info_topic (message_filters sync,
//              approximate or exact by parameter); odometry through TF
//              (odom_frame -> base_frame at each image stamp, waiting tf_wait_s)
//  publishes   ~pose (geometry_msgs/PoseStamped, camera in map_frame), ~path
//              (nav_msgs/Path, latched), ~health (groundfusion_msgs/TrackingHealth,
//              every frame taken), ~health_text (visualization_msgs/Marker, while
//              subscribed), ~map_cloud (sensor_msgs/PointCloud2, while subscribed),
//              ~octomap_markers (visualization_msgs/MarkerArray, latched),
//              ~octomap_binary (groundfusion_msgs/Octomap, octomap_msgs' layout,
//              latched, while subscribed),
//              grid_topic (nav_msgs/OccupancyGrid, latched, default /map),
//              TF map_frame -> odom_frame (REP-105; on a timer, every
//              transform_publish_period, from the latest estimate), /diagnostics
//              (diagnostic_updater: configuration, tracking, camera frame rate,
//              frames and queue, odometry age, TF)
//  services    ~save_map (groundfusion_msgs/SaveMap), ~reset (std_srvs/Trigger),
//              ~set_fusion_mode (groundfusion_msgs/SetFusionMode);
//              dynamic_reconfigure (cfg/SlamFusion.cfg) for the fusion parameters
//
// Threading: the sync callback (a manager thread) converts nothing; it puts
// the messages into a FrameQueue (the oldest dropped when full) and ticks the
// frame-rate diagnostic. One processing thread converts (and rectifies, with
// a camera_info's lens distortion) and hands each frame to the Mapper, which
// says whether a frame that waited is tracked only. `mutex_` guards the Mapper
// and the path; the timers and services take it only to copy a snapshot. The
// OctoMap markers and the grid are built by a BackgroundExporter off the
// tracking thread.
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/publisher.h>
#include <dynamic_reconfigure/server.h>
#include <image_transport/image_transport.h>
#include <image_transport/subscriber_filter.h>
#include <groundfusion_msgs/SaveMap.h>
#include <groundfusion_msgs/SetFusionMode.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <boost/thread/recursive_mutex.hpp>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "groundfusion_core/camera/undistorter.h"
#include "groundfusion_core/mapper/background_export.h"
#include "groundfusion_core/mapper/frame_queue.h"
#include "groundfusion_core/mapper/mapper.h"
#include "groundfusion_ros/SlamFusionConfig.h"
#include "groundfusion_ros/ros_params.h"
#include "groundfusion_ros/slam_status.h"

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
  struct PendingFrame {
    sensor_msgs::ImageConstPtr rgb, depth;
    sensor_msgs::CameraInfoConstPtr info;
    ros::WallTime arrived;  // when the synchroniser delivered it
    ros::Time arrived_ros;  // the same in ROS time (simulated time in simulation)
  };

  void onInit() override;
  bool configure();
  void advertise();
  void subscribe();
  void onFrame(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth,
               const sensor_msgs::CameraInfoConstPtr& info);
  void processLoop();
  void processFrame(const PendingFrame& f);
  /// The frame as the Mapper takes it, with the odometry and the extrinsic
  /// looked up in TF; false (and *why) when it cannot be converted.
  bool prepareFrame(const PendingFrame& f, groundfusion::MapperInput* in, std::string* why);
  void publishResult(const groundfusion::MapperFrameResult& r, const ros::Time& stamp);
  void reject(const ros::Time& stamp, const std::string& why);
  bool onSaveMap(groundfusion_msgs::SaveMap::Request& req, groundfusion_msgs::SaveMap::Response& res);
  bool onReset(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool onSetFusionMode(groundfusion_msgs::SetFusionMode::Request& req,
                       groundfusion_msgs::SetFusionMode::Response& res);
  void onReconfigure(SlamFusionConfig& config, uint32_t level);
  void publishMapCloud(const ros::TimerEvent&);
  /// The diagnostic_updater's tasks (configuration only when not configured).
  void addDiagnostics();
  void publishDiagnostics(const ros::TimerEvent&);
  /// map -> odom from the latest estimate (the timer), or at `stamp`.
  void publishMapToOdom(const ros::Time& stamp);
  /// Takes the Mapper's map -> odom for the timer (mutex_ held).
  void updateMapToOdom();

  SlamNodeConfig config_;
  bool configured_ = false;
  std::string config_error_;

  std::mutex mutex_;  // the Mapper, the path, the last result
  std::unique_ptr<groundfusion::Mapper> mapper_;
  SlamStatus status_;  // what ~health and /diagnostics report
  groundfusion::Undistorter undistorter_;  // the processing thread's (mutex_ held)
  nav_msgs::Path path_;
  ProblemThrottle problems_;

  std::unique_ptr<groundfusion::FrameQueue<PendingFrame>> queue_;
  std::thread process_thread_;
  std::unique_ptr<groundfusion::BackgroundExporter> exporter_;
  InputWatchdog watchdog_;

  // map -> odom as the timer publishes it: its own lock, so that the timer
  // never waits for a frame's processing.
  std::mutex tf_mutex_;
  groundfusion::SE3 map_to_odom_;
  ros::Time last_tf_stamp_;
  ros::Time last_tf_sent_;  // when last_tf_stamp_ was broadcast
  ros::CallbackQueue tf_queue_;
  std::unique_ptr<ros::AsyncSpinner> tf_spinner_;
  ros::Timer tf_timer_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  std::unique_ptr<image_transport::ImageTransport> image_transport_;
  image_transport::SubscriberFilter rgb_sub_, depth_sub_;
  message_filters::Subscriber<sensor_msgs::CameraInfo> info_sub_;
  std::unique_ptr<message_filters::Synchronizer<ApproxPolicy>> approx_sync_;
  std::unique_ptr<message_filters::Synchronizer<ExactPolicy>> exact_sync_;
  ros::Publisher pose_pub_, path_pub_, health_pub_, health_text_pub_, cloud_pub_, markers_pub_,
      octomap_pub_, grid_pub_;
  ros::ServiceServer save_srv_, reset_srv_, mode_srv_;
  ros::Timer diagnostics_timer_, cloud_timer_, octomap_timer_;
  // /diagnostics: published by the timer every diagnostics_period_s.
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  double camera_rate_hz_ = 30.0;  // the frame-rate check's target (min = max)
  std::unique_ptr<diagnostic_updater::TopicDiagnostic> frames_rate_;  // ticked per synchronised frame
  unsigned long dropped_at_last_report_ = 0;
  ros::WallTimer watchdog_timer_;
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<SlamFusionConfig>> reconfigure_server_;
};

}  // namespace groundfusion_ros
