#include "groundfusion_camera/camera_nodelet.h"

#include <geometry_msgs/TransformStamped.h>
#include <pluginlib/class_list_macros.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include <boost/make_shared.hpp>
#include <chrono>
#include <sstream>

#include "groundfusion_camera/frame_source_factory.h"
#include "groundfusion_ros_common/param_reader.h"

namespace groundfusion_camera {

namespace {

double steadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

sensor_msgs::CameraInfoPtr toCameraInfo(const CameraCalibration& c, const std_msgs::Header& header) {
  auto info = boost::make_shared<sensor_msgs::CameraInfo>();
  info->header = header;
  info->width = c.width;
  info->height = c.height;
  info->distortion_model = c.distortion_model;
  info->D = c.D;
  std::copy(c.K.begin(), c.K.end(), info->K.begin());
  std::copy(c.R.begin(), c.R.end(), info->R.begin());
  std::copy(c.P.begin(), c.P.end(), info->P.begin());
  return info;
}

geometry_msgs::TransformStamped staticTransform(const std::string& parent, const std::string& child, double y,
                                                bool optical) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = ros::Time::now();
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.y = y;
  if (optical) {
    // z forward, x right, y down (REP-103's optical frame): roll -90 deg, yaw -90 deg.
    t.transform.rotation.x = -0.5;
    t.transform.rotation.y = 0.5;
    t.transform.rotation.z = -0.5;
    t.transform.rotation.w = 0.5;
  } else {
    t.transform.rotation.w = 1.0;
  }
  return t;
}

}  // namespace

CameraNodelet::~CameraNodelet() {
  diagnostics_timer_.stop();
  stopping_ = true;
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  supervisor_.reset();
}

bool CameraNodelet::configure() {
  try {
    config_ = loadCameraNodeConfig(getPrivateNodeHandle());
    logic_ = std::make_unique<FramePublisherLogic>(config_.publisher);
    // The source stamps arrivals in ROS time: the stamps are mapped onto it.
    auto source = makeFrameSource(config_.ros.backend, config_.synthetic, [] { return ros::Time::now().toSec(); });
    supervisor_ = std::make_unique<SourceSupervisor>(config_.supervisor, std::move(source), config_.source);
  } catch (const std::exception& e) {
    // Stay inert: shutting the manager down would take the SLAM nodelet with it.
    config_error_ = e.what();
    NODELET_FATAL("groundfusion camera nodelet not started: %s", e.what());
    return false;
  }
  NODELET_INFO("%s", groundfusion_ros::effectiveParametersText("groundfusion camera nodelet", config_.effective).c_str());
  for (const std::string& name : config_.unknown) {
    NODELET_WARN("%s", groundfusion_ros::unknownParameterText(getPrivateNodeHandle().getNamespace(), name).c_str());
  }
  return true;
}

void CameraNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  diagnostics_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 1);
  configured_ = configure();
  const double period = configured_ ? config_.ros.diagnostics_period_s : 1.0;
  last_diag_time_ = ros::WallTime::now();
  if (period > 0.0) {
    diagnostics_timer_ = nh.createWallTimer(ros::WallDuration(period), &CameraNodelet::publishDiagnostics, this);
  }
  if (!configured_) return;
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    status_.device = config_.source.device.empty() ? "#" + std::to_string(config_.source.device_index)
                                                   : config_.source.device;
  }
  it_ = std::make_unique<image_transport::ImageTransport>(nh);
  const int q = config_.ros.queue_size;
  rgb_pub_ = it_->advertiseCamera("rgb/image_raw", q);
  depth_registered_pub_ = it_->advertiseCamera("depth_registered/image_raw", q);
  depth_pub_ = it_->advertiseCamera("depth/image_raw", q);
  if (config_.ros.publish_tf) publishStaticTf();
  thread_ = std::thread(&CameraNodelet::grabLoop, this);
}

void CameraNodelet::publishStaticTf() {
  static_tf_ = std::make_unique<tf2_ros::StaticTransformBroadcaster>();
  const CameraFrames& f = config_.publisher.frames;
  static_tf_->sendTransform(std::vector<geometry_msgs::TransformStamped>{
      staticTransform(f.link, f.rgb, config_.ros.rgb_frame_y_m, false),
      staticTransform(f.rgb, f.rgb_optical, 0.0, true),
      staticTransform(f.link, f.depth, config_.ros.depth_frame_y_m, false),
      staticTransform(f.depth, f.depth_optical, 0.0, true)});
}

void CameraNodelet::grabLoop() {
  RawFrame raw;
  while (!stopping_) {
    const StepResult r = supervisor_->step(steadySeconds(), &raw);
    handle(r, raw);
    if (r.event == StepEvent::kFrame || r.event == StepEvent::kNoFrame || r.event == StepEvent::kOpened) continue;
    if (r.wait_s > 0.0) {
      std::unique_lock<std::mutex> lock(wait_mutex_);
      wake_.wait_for(lock, std::chrono::duration<double>(r.wait_s), [this] { return stopping_.load(); });
    }
  }
  supervisor_->stop();
}

void CameraNodelet::handle(const StepResult& r, const RawFrame& raw) {
  switch (r.event) {
    case StepEvent::kFrame:
      publish(raw);
      break;
    case StepEvent::kOpened:
      onOpened();
      break;
    case StepEvent::kOpenFailed:
      logFailure("cannot open the camera", r.status);
      break;
    case StepEvent::kLost:
      logFailure("camera stream lost", r.status);
      break;
    case StepEvent::kFinished:
      NODELET_INFO("camera (%s): %s; the nodelet stays idle", supervisor_->source().backend(),
                   r.status.message.c_str());
      break;
    case StepEvent::kNoFrame:
    case StepEvent::kIdle:
      break;
  }
  std::lock_guard<std::mutex> lock(status_mutex_);
  status_.state = toString(supervisor_->state());
  status_.attempts = supervisor_->attempts();
  status_.opens = supervisor_->opens();
  status_.losses = supervisor_->losses();
  status_.frames = supervisor_->frames();
  status_.publisher = logic_->stats();
  status_.stamp_offset_s = logic_->stampMapper().offsetS();
  status_.stamp_resets = logic_->stampMapper().resets();
  if (r.event == StepEvent::kOpenFailed || r.event == StepEvent::kLost || r.event == StepEvent::kFinished) {
    status_.last_error = r.status.message;
    status_.failing = r.event != StepEvent::kFinished;
  } else if (r.event == StepEvent::kOpened) {
    status_.failing = false;
  }
}

void CameraNodelet::onOpened() {
  const DeviceInfo d = supervisor_->source().deviceInfo();
  try {
    models_ = resolveCameraModels(config_.ros.rgb_calibration_file, config_.ros.depth_calibration_file, d,
                                  config_.source.width, config_.source.height);
  } catch (const std::exception& e) {
    // Read at start-up already; a file changed since. Keep the previous models.
    NODELET_ERROR("camera: %s; keeping the previous camera models", e.what());
  }
  logic_->restart();
  warned_unregistered_ = false;
  NODELET_INFO("camera (%s): streaming %s from %s '%s' (attempt %d); depth %s; rgb camera_info from %s (%s); "
               "depth camera_info from %s",
               d.backend.c_str(), config_.source.modeString().c_str(), d.name.c_str(), d.uri.c_str(),
               supervisor_->attempts(), d.registered ? "registered to colour" : "NOT registered to colour",
               models_.rgb_source.c_str(), models_.rgb.describe().c_str(), models_.depth_source.c_str());
  for (const std::string& note : d.notes) NODELET_WARN("camera (%s): %s", d.backend.c_str(), note.c_str());
  std::lock_guard<std::mutex> lock(status_mutex_);
  status_.registered = d.registered;
  status_.device = d.uri;
}

void CameraNodelet::logFailure(const std::string& what, const SourceStatus& status) {
  const ros::WallTime now = ros::WallTime::now();
  const bool repeat = status.message == last_logged_error_ &&
                      (now - last_logged_time_).toSec() < config_.ros.repeat_error_period_s;
  if (repeat) {
    NODELET_DEBUG("camera (%s): %s: %s; retrying (attempt %d)", supervisor_->source().backend(), what.c_str(),
                  status.message.c_str(), supervisor_->attempts());
    return;
  }
  NODELET_ERROR("camera (%s): %s: %s; retrying every %.1f s (attempt %d)", supervisor_->source().backend(),
                what.c_str(), status.message.c_str(), config_.supervisor.retry_period_s, supervisor_->attempts());
  last_logged_error_ = status.message;
  last_logged_time_ = now;
}

void CameraNodelet::publish(const RawFrame& raw) {
  FrameMeta meta;
  std::string why;
  if (!logic_->account(raw, &meta, &why)) {
    NODELET_ERROR_THROTTLE(2.0, "camera: frame skipped: %s", why.c_str());
    return;
  }
  if (meta.dropped_before > 0) {
    NODELET_WARN_THROTTLE(5.0, "camera: %ld frame(s) lost before this one (%ld in all)",
                          static_cast<long>(meta.dropped_before), static_cast<long>(logic_->stats().dropped));
  }
  if (config_.source.depth_registration && !meta.depth_registered && !warned_unregistered_) {
    NODELET_WARN("camera: the device does not register depth to colour: publishing depth/image_raw (in %s), "
                 "not depth_registered/image_raw",
                 config_.publisher.frames.depth_optical.c_str());
    warned_unregistered_ = true;
  }
  const int w = config_.source.width, h = config_.source.height;
  bool sent = false;
  if (rgb_pub_.getNumSubscribers() > 0) {
    auto img = boost::make_shared<sensor_msgs::Image>();
    img->header.stamp = ros::Time(meta.rgb_stamp_s);
    img->header.frame_id = config_.publisher.frames.rgb_optical;
    img->height = h;
    img->width = w;
    img->encoding = sensor_msgs::image_encodings::RGB8;
    img->is_bigendian = 0;
    img->step = w * 3;
    img->data.resize(static_cast<size_t>(img->step) * h);
    cv::Mat view(h, w, CV_8UC3, img->data.data(), img->step);
    logic_->convertColour(raw, &view);
    rgb_pub_.publish(img, toCameraInfo(models_.rgb, img->header));
    sent = true;
  }
  const DepthOutput out = logic_->depthOutput(meta.depth_registered, models_);
  image_transport::CameraPublisher& depth_pub = meta.depth_registered ? depth_registered_pub_ : depth_pub_;
  if (depth_pub.getNumSubscribers() > 0) {
    auto img = boost::make_shared<sensor_msgs::Image>();
    img->header.stamp = ros::Time(meta.depth_stamp_s);
    img->header.frame_id = out.frame_id;
    img->height = h;
    img->width = w;
    img->encoding = sensor_msgs::image_encodings::TYPE_16UC1;
    img->is_bigendian = 0;
    img->step = w * 2;
    img->data.resize(static_cast<size_t>(img->step) * h);
    cv::Mat view(h, w, CV_16UC1, img->data.data(), img->step);
    logic_->convertDepth(raw, &view);
    depth_pub.publish(img, toCameraInfo(*out.calibration, img->header));
    sent = true;
  }
  if (sent) {
    std::lock_guard<std::mutex> lock(status_mutex_);
    ++status_.published;
  }
}

void CameraNodelet::publishDiagnostics(const ros::WallTimerEvent&) {
  diagnostic_msgs::DiagnosticArray array;
  array.header.stamp = ros::Time::now();
  diagnostic_msgs::DiagnosticStatus s;
  s.name = getName() + ": camera";
  auto add = [&s](const std::string& key, const std::string& value) {
    diagnostic_msgs::KeyValue kv;
    kv.key = key;
    kv.value = value;
    s.values.push_back(kv);
  };
  if (!configured_) {
    s.level = diagnostic_msgs::DiagnosticStatus::ERROR;
    s.message = "not started: " + config_error_;
    array.status.push_back(s);
    diagnostics_pub_.publish(array);
    return;
  }
  Status st;
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    st = status_;
  }
  const ros::WallTime now = ros::WallTime::now();
  const double dt = (now - last_diag_time_).toSec();
  const double rate = dt > 0.0 ? (st.published - last_diag_published_) / dt : 0.0;
  last_diag_time_ = now;
  last_diag_published_ = st.published;
  s.hardware_id = config_.ros.backend + ":" + st.device;
  if (st.state == "streaming") {
    s.level = diagnostic_msgs::DiagnosticStatus::OK;
    s.message = "streaming";
  } else if (st.state == "finished") {
    s.level = diagnostic_msgs::DiagnosticStatus::OK;
    s.message = "finished: " + st.last_error;
  } else if (st.failing) {
    s.level = diagnostic_msgs::DiagnosticStatus::ERROR;
    std::ostringstream os;
    os << st.last_error << "; retrying every " << config_.supervisor.retry_period_s << " s (attempt " << st.attempts
       << ")";
    s.message = os.str();
  } else {
    s.level = diagnostic_msgs::DiagnosticStatus::WARN;
    s.message = "opening the camera";
  }
  add("backend", config_.ros.backend);
  add("device", st.device);
  add("state", st.state);
  add("mode", config_.source.modeString());
  add("open_attempts", std::to_string(st.attempts));
  add("opens", std::to_string(st.opens));
  add("streams_lost", std::to_string(st.losses));
  add("frames", std::to_string(st.frames));
  add("frames_published", std::to_string(st.published));
  add("publish_rate_hz", std::to_string(rate));
  add("frames_dropped", std::to_string(st.publisher.dropped));
  add("frames_rejected", std::to_string(st.publisher.rejected));
  add("depth_registered", st.registered ? "true" : "false");
  add("stamp_source", config_.publisher.stamp_source);
  add("stamp_offset_s", std::to_string(st.stamp_offset_s));
  add("stamp_resets", std::to_string(st.stamp_resets));
  add("stamp_clamps", std::to_string(st.publisher.stamp_clamps));
  add("last_error", st.last_error);
  for (const auto& [key, value] : config_.effective) add("param/" + key, value);
  array.status.push_back(s);
  diagnostics_pub_.publish(array);
}

}  // namespace groundfusion_camera

PLUGINLIB_EXPORT_CLASS(groundfusion_camera::CameraNodelet, nodelet::Nodelet)
