// The SLAM nodelet: owns a groundfusion::SlamSystem (dense tracking + surfel map
// + odometry fusion) and translates between it and ROS.
//
//  subscribes  rgb_topic, depth_topic, camera_info_topic (message_filters sync,
//              approximate or exact by parameter); odometry through TF
//              (odom_frame -> base_frame at each image stamp, waiting tf_wait_s)
//  publishes   ~pose (geometry_msgs/PoseStamped, camera in map_frame), ~path
//              (nav_msgs/Path, latched), ~health (groundfusion_msgs/TrackingHealth,
//              every frame taken), ~health_text (visualization_msgs/Marker, the
//              health as text above the camera for rviz, while subscribed), ~map_cloud (sensor_msgs/PointCloud2, stable
//              surfels, every map_publish_period_s while subscribed),
//              ~octomap_markers (visualization_msgs/MarkerArray, latched),
//              grid_topic (nav_msgs/OccupancyGrid, latched, default /map),
//              TF map_frame -> odom_frame (REP-105), /diagnostics
//  services    ~save_map (groundfusion_msgs/SaveMap), ~reset (std_srvs/Trigger),
//              ~set_fusion_mode (groundfusion_msgs/SetFusionMode);
//              dynamic_reconfigure (cfg/SlamFusion.cfg) for the fusion parameters
// The map frame is the odom frame at the first processed frame (z up, floor
// plane), so the map is gravity-aligned for the OctoMap and the 2D grid.
//
// Threading: the sync callback (a manager thread) only puts the frame into a
// queue of max_queued_frames; a processing thread takes them from there,
// tracking only (not fusing) a frame that waited longer than
// track_only_backlog_s. A frame that finds the queue full drops the oldest
// waiting one (counted), so the node never falls further behind the camera
// than the queue and the subscriber queues never overflow silently. `mutex_` guards the system, keyframes and
// statistics; the timers and services take it only to copy a MapSnapshot (a
// few ms). The OctoMap, markers and grid are built from the snapshot on a
// background thread at a lower CPU priority (nice +10), so heavy exports never
// stall tracking; the map cloud is converted outside the lock.
#pragma once

#include <dynamic_reconfigure/server.h>
#include <groundfusion_msgs/SaveMap.h>
#include <groundfusion_msgs/SetFusionMode.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <boost/thread/recursive_mutex.hpp>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "groundfusion_core/navmap/octomap_export.h"
#include "groundfusion_core/system/slam_system.h"
#include "groundfusion_ros/SlamFusionConfig.h"
#include "groundfusion_ros/map_outputs.h"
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
  void processLoop();  // the processing thread
  // update_map = false: tracked only (see track_only_backlog_s). arrival_delay_s
  // (image stamp -> synchronised, ROS time) and queue_wait_s (wall) go into ~health.
  void processFrame(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth,
                    const sensor_msgs::CameraInfoConstPtr& info, bool update_map, double arrival_delay_s,
                    double queue_wait_s);
  void publishDiagnostics(const ros::TimerEvent&);
  void publishMapCloud(const ros::TimerEvent&);
  void exportLoop();  // the background OctoMap / grid thread
  bool onSaveMap(groundfusion_msgs::SaveMap::Request& req, groundfusion_msgs::SaveMap::Response& res);
  bool onReset(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool onSetFusionMode(groundfusion_msgs::SetFusionMode::Request& req,
                       groundfusion_msgs::SetFusionMode::Response& res);
  void onReconfigure(SlamFusionConfig& config, uint32_t level);
  /// Validates and applies fusion parameters (to the running system too).
  /// Caller holds mutex_. Returns false with a message naming the bad value.
  /// planar_weight is the fusion config's (dynamic_reconfigure only).
  bool applyFusion(const std::string& mode, double balance_scale, double fixed_weight,
                   double weight_min, double weight_max, double planar_weight, std::string* error);
  /// Creates the system on the first frame (needs intrinsics and the extrinsic,
  /// and odometry in a fused mode with require_odometry: *no_odometry is set
  /// when that was what was missing). *first_odometry: the odometry pose it
  /// looked up at `stamp` when it created the system (so that the frame does
  /// not look it up again), empty otherwise.
  bool ensureSystem(const groundfusion::PinholeCamera& camera, const std::string& camera_frame,
                    const ros::Time& stamp, bool* no_odometry,
                    std::optional<groundfusion::SE3>* first_odometry);
  /// Before the first processed frame (since the start or a map reset), a
  /// frame without odometry is skipped as a wait for the base's first
  /// odometry: counted, warned, its health published. True when it was;
  /// false once kOdometryStartupWaitS of image time have passed (reject it).
  bool waitForFirstOdometry(const ros::Time& stamp, const std::string& why);
  bool lookupOdometry(const ros::Time& stamp, groundfusion::SE3* T_O_B, std::string* error);
  /// target <- source at `stamp`, waiting up to `wait_s` of ROS time but never
  /// more than max(1 s, 10 wait_s) of wall time: with /use_sim_time a clock that
  /// stops (a player that ended) must not block the processing thread forever.
  bool lookup(const std::string& target, const std::string& source, const ros::Time& stamp, double wait_s,
              groundfusion::SE3* T, std::string* error);
  /// Drops the map, keyframes and path (caller holds mutex_); the next frame
  /// starts a new map at the current map -> odom correction.
  void resetMapLocked();
  void maybeAddKeyframe(const groundfusion::SE3& T_W_C, const cv::Mat& depth_m);
  /// Copies the stable surfels, keyframes and trajectory (takes mutex_).
  MapSnapshot takeSnapshot(bool with_surfels);
  void publishHealth(const ros::Time& stamp, const std::string& problem);
  /// Logs `why` as an error at most once per kProblemThrottleS for each kind of
  /// problem (the text up to its first ':' or digit), so that different
  /// problems in a row are all named. Caller holds mutex_.
  void logProblem(const ros::Time& stamp, const std::string& why);
  /// Wall-clock watchdog: one input topic publishing while another is silent
  /// (e.g. no camera_info) means no synchronised frame: say which is missing.
  void checkInputs(const ros::WallTimerEvent&);
  static constexpr double kProblemThrottleS = 2.0;
  /// Before the first processed frame, frames without odometry are skipped as
  /// a wait (a warning, frames_waiting_for_odometry) for this long of image
  /// time from the first such frame; then rejected (an error).
  static constexpr double kOdometryStartupWaitS = 2.0;
  groundfusion::OctoMapConfig octomapConfig() const;
  groundfusion::OccupancyGridConfig gridConfig() const;

  SlamNodeConfig config_;
  bool configured_ = false;
  std::string config_error_;
  groundfusion::SlamSystemConfig system_config_;

  std::mutex mutex_;
  std::unique_ptr<groundfusion::SlamSystem> system_;
  groundfusion::PinholeCamera camera_;
  std::string camera_frame_;
  groundfusion::SE3 T_B_C_;
  groundfusion::SE3 T_map_W_;     // SLAM world (first camera frame) in the map
  groundfusion::SE3 T_map_odom_;  // last published map -> odom correction
  ros::Time last_stamp_;
  std::string last_problem_;
  groundfusion::SystemFrameResult last_result_;
  double last_latency_s_ = 0.0;
  double last_arrival_delay_s_ = 0.0;  // image stamp -> onFrame (ROS time)
  double last_queue_wait_s_ = 0.0;     // onFrame -> processing started (wall time)
  std::vector<groundfusion::KeyframeDepth> keyframes_;
  FloorFit floor_;  // last floor fit of the exporter (diagnostics)
  unsigned long frames_in_ = 0, frames_processed_ = 0, frames_rejected_ = 0;
  unsigned long frames_waiting_for_odometry_ = 0;  // skipped at start-up (kOdometryStartupWaitS)
  ros::Time odometry_wait_start_;                 // first of them since the (re)start
  std::atomic<unsigned long> frames_dropped_{0};
  unsigned long frames_track_only_ = 0;  // tracked, not fused (behind real time)
  int track_only_run_ = 0;               // consecutive track-only frames
  // Tracking state of the last frame whose events were logged.
  groundfusion::TrackingState logged_state_ = groundfusion::TrackingState::kInitializing;

  // The queue (max_queued_frames) between the sync callback and the processing thread.
  struct PendingFrame {
    sensor_msgs::ImageConstPtr rgb, depth;
    sensor_msgs::CameraInfoConstPtr info;
    ros::WallTime arrived;  // when the synchroniser delivered it
    ros::Time arrived_ros;  // the same in ROS time (simulated time in simulation)
  };
  std::mutex pending_mutex_;
  std::condition_variable pending_cv_;
  std::deque<PendingFrame> pending_;  // at most config_.max_queued_frames, oldest first
  bool process_stop_ = false;
  std::thread process_thread_;
  unsigned long failures_base_ = 0, recoveries_base_ = 0;  // from systems before a reset

  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  message_filters::Subscriber<sensor_msgs::Image> rgb_sub_, depth_sub_;
  message_filters::Subscriber<sensor_msgs::CameraInfo> info_sub_;
  std::unique_ptr<message_filters::Synchronizer<ApproxPolicy>> approx_sync_;
  std::unique_ptr<message_filters::Synchronizer<ExactPolicy>> exact_sync_;
  ros::Publisher pose_pub_, path_pub_, diagnostics_pub_, health_pub_, health_text_pub_, cloud_pub_, markers_pub_,
      grid_pub_;
  ros::ServiceServer save_srv_, reset_srv_, mode_srv_;
  nav_msgs::Path path_;
  ros::Timer diagnostics_timer_, cloud_timer_, octomap_timer_;
  ros::WallTimer input_watchdog_;
  std::map<std::string, ros::WallTime> problem_logged_;  // throttle per kind of problem
  // Last wall time a message arrived on rgb / depth / camera_info, and a frame was synchronised.
  std::mutex input_mutex_;
  ros::WallTime rgb_seen_, depth_seen_, info_seen_, synced_seen_;

  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<SlamFusionConfig>> reconfigure_server_;

  // Background export thread: woken by octomap_timer_ or stop.
  std::thread export_thread_;
  std::mutex export_mutex_;
  std::condition_variable export_cv_;
  bool export_requested_ = false;
  bool export_stop_ = false;
};

}  // namespace groundfusion_ros
