#include "groundfusion_ros/slam_nodelet.h"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <pluginlib/class_list_macros.hpp>

#include <sstream>

namespace groundfusion_ros {

SlamNodelet::~SlamNodelet() {
  diagnostics_timer_.stop();
  // NODELET_* macros need getName(), which is still valid here.
  NODELET_DEBUG("SLAM nodelet shutting down");
}

void SlamNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  diagnostics_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 1);

  try {
    config_ = loadSlamNodeConfig(pnh);
    configured_ = true;
  } catch (const ParameterError& e) {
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
  }

  const double period = configured_ ? config_.diagnostics_period_s : 1.0;
  if (period > 0.0) {
    diagnostics_timer_ =
        nh.createTimer(ros::Duration(period), &SlamNodelet::publishDiagnostics, this);
  }
}

void SlamNodelet::publishDiagnostics(const ros::TimerEvent&) {
  diagnostic_msgs::DiagnosticArray array;
  array.header.stamp = ros::Time::now();
  diagnostic_msgs::DiagnosticStatus status;
  status.name = getName() + ": configuration";
  status.hardware_id = "groundfusion";
  if (configured_) {
    status.level = diagnostic_msgs::DiagnosticStatus::OK;
    status.message = "configured; waiting for RGB-D input";
    for (const auto& [key, value] : config_.toKeyValues()) {
      diagnostic_msgs::KeyValue kv;
      kv.key = key;
      kv.value = value;
      status.values.push_back(kv);
    }
  } else {
    status.level = diagnostic_msgs::DiagnosticStatus::ERROR;
    status.message = config_error_;
  }
  array.status.push_back(status);
  diagnostics_pub_.publish(array);
}

}  // namespace groundfusion_ros

PLUGINLIB_EXPORT_CLASS(groundfusion_ros::SlamNodelet, nodelet::Nodelet)
