// calibration_node: the camera-to-base extrinsic T_B_C of a TurtleBot's camera
// from a checkerboard (DESIGN.md 2.1, groundfusion_core/calibration).
//
// Colour, registered depth and camera info come synchronised; the base's
// odometry from nav_msgs/Odometry (the Kobuki's /odom). While the base stands
// still the node takes a few views of the board per stop (the core's
// CalibrationViewSelector), each with the floor fitted in its depth. On the
// ~calibrate service, or by itself after ~solve_after_stops complete stops, it
// solves T_B_C, writes it with its residuals to ~output atomically (the
// format of calibration/camera_to_base.yaml) and publishes it as a static
// transform base_frame -> ~tf_child_frame. Bad input (encodings, sizes,
// camera info, odometry going back in time) is reported, throttled, and the
// frame skipped; nothing collected is lost. Bad parameters stop the node at
// start-up with their names.
#include <geometry_msgs/TransformStamped.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "groundfusion_core/calibration/extrinsic_calibration.h"
#include "groundfusion_core/odometry/camera_odometry.h"
#include "groundfusion_core/odometry/odometry_buffer.h"
#include "groundfusion_ros_common/conversions.h"
#include "groundfusion_ros_common/param_reader.h"

namespace gf = groundfusion;

namespace {

using groundfusion_ros::param;
using groundfusion_ros::yawOf;
using ParamError = groundfusion_ros::ParameterError;

struct Config {
  gf::CheckerboardSpec board;
  gf::ExtrinsicCalibrationConfig calib;
  gf::ViewSelectorConfig selector;
  std::string initial_extrinsic, output, board_pose_file, base_frame, tf_child_frame;
  std::string parent_frame, child_frame;  // written into the YAML
  int solve_after_stops = 0;
  bool publish_tf = true, shutdown_when_done = false;
  double max_sync_dt_s = 0.02;
};

Config readConfig(const ros::NodeHandle& pnh) {
  Config c;
  auto bad = [&](const std::string& name, const std::string& why) {
    throw ParamError("parameter " + pnh.getNamespace() + "/" + name + ": " + why);
  };
  c.board.cols = param(pnh, "board_cols", c.board.cols);
  c.board.rows = param(pnh, "board_rows", c.board.rows);
  c.board.square_size_m = param(pnh, "square_size_m", c.board.square_size_m);
  try {
    c.board.validate();
  } catch (const std::invalid_argument& e) {
    bad("board_cols, board_rows, square_size_m", e.what());
  }
  const std::string method = param<std::string>(pnh, "method", "hand_eye");
  try {
    c.calib.method = gf::calibrationMethodFromString(method);
  } catch (const std::invalid_argument& e) {
    bad("method", e.what());
  }
  c.initial_extrinsic = param<std::string>(pnh, "initial_extrinsic", "");
  if (c.initial_extrinsic.empty()) bad("initial_extrinsic", "required (the nominal mount's YAML)");
  try {
    const gf::Extrinsic init = gf::readExtrinsicYaml(c.initial_extrinsic);
    c.calib.T_B_C_initial = init.T_parent_child;
    c.parent_frame = init.parent_frame;
    c.child_frame = init.child_frame;
  } catch (const std::exception& e) {
    bad("initial_extrinsic", e.what());
  }
  c.output = param<std::string>(pnh, "output", "");
  if (c.output.empty()) bad("output", "required (the YAML to write)");
  c.board_pose_file = param<std::string>(pnh, "board_pose", "");
  if (c.calib.method == gf::CalibrationMethod::kKnownBoard) {
    if (c.board_pose_file.empty()) {
      bad("board_pose", "required by method known_board: FILE or FILE:BLOCK with the board in the base frame");
    }
    try {
      c.calib.T_B_board = gf::readExtrinsicSpec(c.board_pose_file).T_parent_child;
    } catch (const std::exception& e) {
      bad("board_pose", e.what());
    }
  } else if (!c.board_pose_file.empty()) {
    bad("board_pose", "given with method hand_eye, which solves the board's pose (use method known_board)");
  }
  c.calib.use_floor = param(pnh, "use_floor", c.calib.use_floor);
  c.calib.corner_sigma_px = param(pnh, "corner_sigma_px", c.calib.corner_sigma_px);
  c.calib.model_odometry_noise = param(pnh, "model_odometry_noise", c.calib.model_odometry_noise);
  c.calib.min_views = param(pnh, "min_views", c.calib.min_views);
  c.selector.views_per_stop = param(pnh, "views_per_stop", c.selector.views_per_stop);
  try {
    c.calib.validate();
    c.selector.validate();
  } catch (const std::invalid_argument& e) {
    bad("corner_sigma_px, min_views, views_per_stop", e.what());
  }
  c.solve_after_stops = param(pnh, "solve_after_stops", c.solve_after_stops);
  if (c.solve_after_stops < 0) bad("solve_after_stops", "must be >= 0 (0: only on the ~calibrate service)");
  c.base_frame = param<std::string>(pnh, "base_frame", "base_footprint");
  c.publish_tf = param(pnh, "publish_tf", c.publish_tf);
  c.tf_child_frame = param<std::string>(pnh, "tf_child_frame", "camera_rgb_optical_frame_calibrated");
  if (c.publish_tf && (c.tf_child_frame.empty() || c.tf_child_frame == c.base_frame)) {
    bad("tf_child_frame", "must be a frame name other than base_frame");
  }
  c.shutdown_when_done = param(pnh, "shutdown_when_done", c.shutdown_when_done);
  c.max_sync_dt_s = param(pnh, "max_sync_dt_s", c.max_sync_dt_s);
  if (!(c.max_sync_dt_s > 0.0)) bad("max_sync_dt_s", "must be > 0");
  return c;
}

class CalibrationNode {
 public:
  CalibrationNode(ros::NodeHandle nh, ros::NodeHandle pnh)
      : nh_(nh), pnh_(pnh), config_(readConfig(pnh)), selector_(config_.selector) {
    gf::OdometryBufferConfig oc;
    oc.buffer_length_s = 60.0;
    odometry_ = gf::OdometryBuffer(oc);
    const std::string rgb = param<std::string>(pnh_, "rgb_topic", "/camera/rgb/image_raw");
    const std::string depth = param<std::string>(pnh_, "depth_topic", "/camera/depth_registered/image_raw");
    const std::string info = param<std::string>(pnh_, "camera_info_topic", "/camera/rgb/camera_info");
    const std::string odom = param<std::string>(pnh_, "odom_topic", "/odom");
    rgb_sub_.subscribe(nh_, rgb, 5);
    depth_sub_.subscribe(nh_, depth, 5);
    info_sub_.subscribe(nh_, info, 5);
    sync_ = std::make_unique<Sync>(Policy(10), rgb_sub_, depth_sub_, info_sub_);
    sync_->setMaxIntervalDuration(ros::Duration(config_.max_sync_dt_s));
    sync_->registerCallback(&CalibrationNode::onFrame, this);
    odom_sub_ = nh_.subscribe(odom, 100, &CalibrationNode::onOdometry, this);
    progress_pub_ = pnh_.advertise<std_msgs::String>("progress", 10, true);
    calibrate_srv_ = pnh_.advertiseService("calibrate", &CalibrationNode::onCalibrate, this);
    reset_srv_ = pnh_.advertiseService("reset", &CalibrationNode::onReset, this);
    ROS_INFO("calibration: %s, %dx%d board of %.3f m squares, %d views per stop; %s; writes %s",
             gf::toString(config_.calib.method), config_.board.cols, config_.board.rows,
             config_.board.square_size_m, config_.selector.views_per_stop,
             config_.solve_after_stops > 0
                 ? ("solves after " + std::to_string(config_.solve_after_stops) + " stops").c_str()
                 : "solves on ~calibrate",
             config_.output.c_str());
  }

 private:
  using Policy = message_filters::sync_policies::ApproximateTime<sensor_msgs::Image, sensor_msgs::Image,
                                                                 sensor_msgs::CameraInfo>;
  using Sync = message_filters::Synchronizer<Policy>;

  void onOdometry(const nav_msgs::Odometry::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    gf::OdometrySample s;
    s.t = msg->header.stamp.toSec();
    s.x = msg->pose.pose.position.x;
    s.y = msg->pose.pose.position.y;
    s.yaw = yawOf(msg->pose.pose.orientation);
    const gf::OdometryInsertResult r = odometry_.insert(s);
    if (r.event == gf::OdometryEvent::kTimeJumpBack || r.event == gf::OdometryEvent::kPoseJump) {
      // The stops so far are in the old odom frame: the views are kept (each
      // stop's pose is corrected in the solve) but a jump makes them
      // inconsistent, so say so.
      ROS_WARN("calibration: odometry %s: %s; views taken before it may not fit the ones after "
               "(call ~reset to start over)",
               gf::toString(r.event), r.message.c_str());
    } else if (r.event == gf::OdometryEvent::kInvalid) {
      ROS_ERROR_THROTTLE(5.0, "calibration: odometry sample dropped: %s", r.message.c_str());
    }
  }

  void onFrame(const sensor_msgs::Image::ConstPtr& rgb, const sensor_msgs::Image::ConstPtr& depth,
               const sensor_msgs::CameraInfo::ConstPtr& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++frames_;
    if (done_) return;
    const double t = rgb->header.stamp.toSec();
    gf::SE3 T_O_B;
    const int stop = selector_.consider(frames_, t, odometry_, &T_O_B);
    if (stop < 0) {
      if (odometry_.empty()) ROS_WARN_THROTTLE(5.0, "calibration: no odometry yet on the odom topic");
      return;
    }
    gf::PinholeCamera camera;
    gf::LensDistortion distortion;
    cv::Mat rgb8, depth_m;
    std::string err;
    if (!groundfusion_ros::cameraInfoToPinhole(*info, &camera, &distortion, &err) ||
        !groundfusion_ros::imageToRgb(*rgb, &rgb8, &err) ||
        !groundfusion_ros::imageToDepth(*depth, &depth_m, &err)) {
      ROS_ERROR_THROTTLE(2.0, "calibration: frame skipped: %s", err.c_str());
      return;
    }
    if (rgb8.cols != camera.width || rgb8.rows != camera.height || depth_m.size() != rgb8.size()) {
      ROS_ERROR_THROTTLE(2.0, "calibration: frame skipped: colour %dx%d, depth %dx%d, camera info %dx%d differ",
                         rgb8.cols, rgb8.rows, depth_m.cols, depth_m.rows, camera.width, camera.height);
      return;
    }
    if (have_camera_ && (camera.fx != camera_.fx || camera.fy != camera_.fy || camera.cx != camera_.cx ||
                         camera.cy != camera_.cy || camera.width != camera_.width ||
                         distortion != undistorter_.distortion())) {
      ROS_ERROR_THROTTLE(2.0, "calibration: frame skipped: the camera info changed (%s, was %s)",
                         camera.toString().c_str(), camera_.toString().c_str());
      return;
    }
    camera_ = camera;
    have_camera_ = true;
    // A camera with lens distortion: the board and the floor in rectified images.
    undistorter_.setCalibration(camera, distortion);  // both checked: does not throw
    rgb8 = undistorter_.rectifyColour(rgb8);
    depth_m = undistorter_.rectifyDepth(depth_m);
    cv::Mat bgr;
    cv::cvtColor(rgb8, bgr, cv::COLOR_RGB2BGR);
    gf::BoardView v;
    std::string floor_why;
    if (!gf::makeBoardView(bgr, config_.calib.use_floor ? depth_m : cv::Mat(), t, T_O_B, stop, config_.board,
                           camera, config_.calib.T_B_C_initial, &v, &err, &floor_why)) {
      ROS_WARN_THROTTLE(2.0, "calibration: the base stands still but %s", err.c_str());
      return;
    }
    if (config_.calib.use_floor && !v.has_floor) {
      ROS_INFO_THROTTLE(5.0, "calibration: no floor in this view (%s)", floor_why.c_str());
    }
    views_.push_back(v);
    selector_.accepted(frames_);
    std_msgs::String p;
    std::ostringstream os;
    os << views_.size() << " views at " << selector_.stops() << " stops (stop " << stop + 1 << ": "
       << selector_.viewsAtCurrentStop() << " of " << config_.selector.views_per_stop << ")";
    p.data = os.str();
    progress_pub_.publish(p);
    ROS_INFO_THROTTLE(1.0, "calibration: %s", p.data.c_str());
    if (config_.solve_after_stops > 0 && selector_.stops() >= config_.solve_after_stops &&
        selector_.viewsAtCurrentStop() >= config_.selector.views_per_stop) {
      std::string msg;
      const bool ok = solve(&msg);
      if (ok) {
        ROS_INFO("calibration: %s", msg.c_str());
      } else {
        ROS_ERROR("calibration: %s", msg.c_str());
      }
      done_ = ok;
      if (ok && config_.shutdown_when_done) ros::shutdown();
    }
  }

  // With mutex_ held.
  bool solve(std::string* message) {
    if (!have_camera_) {
      *message = "no views yet (no frame with the base standing still and the board in view)";
      return false;
    }
    gf::ExtrinsicCalibrationResult r;
    try {
      r = gf::calibrateExtrinsic(views_, config_.board, camera_, config_.calib);
    } catch (const std::exception& e) {
      *message = std::string("calibration failed: ") + e.what();
      return false;
    }
    if (!r.ok) {
      *message = "calibration failed: " + r.message;
      return false;
    }
    const gf::Extrinsic out =
        gf::calibratedExtrinsic(r, config_.calib, config_.parent_frame, config_.child_frame, "calibration_node");
    try {
      gf::writeExtrinsicYaml(config_.output, out);
    } catch (const std::exception& e) {
      *message = std::string("solved (") + r.message + ") but not written: " + e.what();
      return false;
    }
    if (config_.publish_tf) {
      geometry_msgs::TransformStamped tf;
      tf.header.stamp = ros::Time::now();
      tf.header.frame_id = config_.base_frame;
      tf.child_frame_id = config_.tf_child_frame;
      tf.transform = groundfusion_ros::toTransform(r.T_B_C);
      static_tf_.sendTransform(tf);
    }
    const Eigen::Vector3d t = r.T_B_C.translation();
    std::ostringstream os;
    os.precision(4);
    os << std::fixed << r.message << "; camera at (" << t.x() << ", " << t.y() << ", " << t.z()
       << ") m; wrote " << config_.output;
    *message = os.str();
    return true;
  }

  bool onCalibrate(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    std::lock_guard<std::mutex> lock(mutex_);
    res.success = solve(&res.message);
    if (res.success) {
      ROS_INFO("calibration: %s", res.message.c_str());
    } else {
      ROS_ERROR("calibration: %s", res.message.c_str());
    }
    return true;
  }

  bool onReset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    std::lock_guard<std::mutex> lock(mutex_);
    views_.clear();
    selector_ = gf::CalibrationViewSelector(config_.selector);
    done_ = false;
    res.success = true;
    res.message = "views cleared";
    return true;
  }

  ros::NodeHandle nh_, pnh_;
  Config config_;
  std::mutex mutex_;
  gf::OdometryBuffer odometry_;
  gf::CalibrationViewSelector selector_;
  std::vector<gf::BoardView> views_;
  gf::PinholeCamera camera_;
  gf::Undistorter undistorter_;  // camera_info's distortion (identity without)
  bool have_camera_ = false;
  bool done_ = false;
  long frames_ = 0;
  message_filters::Subscriber<sensor_msgs::Image> rgb_sub_, depth_sub_;
  message_filters::Subscriber<sensor_msgs::CameraInfo> info_sub_;
  std::unique_ptr<Sync> sync_;
  ros::Subscriber odom_sub_;
  ros::Publisher progress_pub_;
  ros::ServiceServer calibrate_srv_, reset_srv_;
  tf2_ros::StaticTransformBroadcaster static_tf_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "groundfusion_calibration");
  ros::NodeHandle nh, pnh("~");
  std::unique_ptr<CalibrationNode> node;
  try {
    node = std::make_unique<CalibrationNode>(nh, pnh);
  } catch (const std::exception& e) {
    ROS_FATAL("calibration: %s", e.what());
    return 1;
  }
  ros::spin();
  return 0;
}
