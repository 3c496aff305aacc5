// The SLAM nodelet: owns the dense SLAM pipeline of groundfusion_core and
// translates between it and ROS.
//
// Present stage: reads and validates its parameters (ros_params.h), prints the
// effective values once, and publishes its state on /diagnostics from a
// ros::Timer. The RGB-D subscription, tracking, fusion and map outputs arrive
// with the SLAM nodelet issue.
//
// Threading: callbacks run on the nodelet manager's threads; the timer callback
// only reads `config_` and `state_`, which are written once in onInit().
#pragma once

#include <nodelet/nodelet.h>
#include <ros/ros.h>

#include <string>

#include "groundfusion_ros/ros_params.h"

namespace groundfusion_ros {

class SlamNodelet : public nodelet::Nodelet {
 public:
  SlamNodelet() = default;
  ~SlamNodelet() override;

 private:
  void onInit() override;
  void publishDiagnostics(const ros::TimerEvent&);

  SlamNodeConfig config_;
  bool configured_ = false;
  std::string config_error_;
  ros::Publisher diagnostics_pub_;
  ros::Timer diagnostics_timer_;
};

}  // namespace groundfusion_ros
