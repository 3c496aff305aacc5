// The camera nodelet: a thin ROS layer over a FrameSource kept streaming by a
// SourceSupervisor, with FramePublisherLogic deciding what is published.
//
//  publishes (in the nodelet's namespace, e.g. /camera when launched in ns camera)
//    rgb/image_raw (sensor_msgs/Image, rgb8) + rgb/camera_info
//    depth_registered/image_raw (16UC1, mm, in the colour optical frame) +
//      depth_registered/camera_info, when the device registers depth;
//      depth/image_raw + depth/camera_info (depth optical frame) otherwise
//    static TF camera_link -> camera_{rgb,depth}_frame -> ..._optical_frame
//    /diagnostics (diagnostic_msgs/DiagnosticArray)
//  Images are converted straight into the messages' buffers and published as
//  shared pointers: a nodelet in the same manager receives them without a copy.
//
// Threading: one grab thread owns the device (opening it, grabbing, closing
// it; the driver libraries are not to be called from several threads) and
// publishes; device I/O never blocks the manager's callback threads, which the
// SLAM nodelet shares. Between open attempts it waits retry_period_s on a
// condition variable that shutdown wakes. The diagnostics wall timer reads a
// status copy under `status_mutex_`. A bad parameter leaves the nodelet inert
// (named in the log and on /diagnostics) without taking the manager down.
#pragma once

#include <diagnostic_msgs/DiagnosticArray.h>
#include <image_transport/image_transport.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "groundfusion_camera/camera_params.h"
#include "groundfusion_camera/frame_publisher_logic.h"
#include "groundfusion_camera/source_supervisor.h"

namespace groundfusion_camera {

class CameraNodelet : public nodelet::Nodelet {
 public:
  CameraNodelet() = default;
  ~CameraNodelet() override;

 private:
  struct Status {
    std::string state = "starting";
    int attempts = 0;
    int opens = 0;
    int losses = 0;
    int64_t frames = 0;
    int64_t published = 0;
    PublisherStats publisher;
    bool registered = false;
    double stamp_offset_s = 0.0;
    int stamp_resets = 0;
    std::string device;
    std::string last_error;
    bool failing = false;  // waiting after a failure
  };

  void onInit() override;
  bool configure();
  void grabLoop();
  void handle(const StepResult& r, const RawFrame& raw);
  void onOpened();
  void logFailure(const std::string& what, const SourceStatus& status);
  void publish(const RawFrame& raw);
  void publishStaticTf();
  void publishDiagnostics(const ros::WallTimerEvent&);

  CameraNodeConfig config_;
  bool configured_ = false;
  std::string config_error_;

  std::unique_ptr<SourceSupervisor> supervisor_;  // grab thread only
  std::unique_ptr<FramePublisherLogic> logic_;    // grab thread only
  CameraModels models_;                           // grab thread only
  bool warned_unregistered_ = false;

  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::mutex wait_mutex_;
  std::condition_variable wake_;

  std::mutex status_mutex_;
  Status status_;
  std::string last_logged_error_;
  ros::WallTime last_logged_time_;

  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::CameraPublisher rgb_pub_, depth_registered_pub_, depth_pub_;
  ros::Publisher diagnostics_pub_;
  std::unique_ptr<tf2_ros::StaticTransformBroadcaster> static_tf_;
  ros::WallTimer diagnostics_timer_;
  int64_t last_diag_published_ = 0;
  ros::WallTime last_diag_time_;
};

}  // namespace groundfusion_camera
