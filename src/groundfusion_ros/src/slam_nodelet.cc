#include "groundfusion_ros/slam_nodelet.h"

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <pluginlib/class_list_macros.hpp>

#include <boost/bind/bind.hpp>
#include <limits>

#include "groundfusion_core/camera/rgbd_frame.h"
#include "groundfusion_core/mapper/process_memory.h"
#include "groundfusion_core/odometry/camera_odometry.h"
#include "groundfusion_ros/map_outputs.h"
#include "groundfusion_ros_common/conversions.h"
#include "groundfusion_ros_common/param_reader.h"
#include "groundfusion_ros_common/tf_lookup.h"

namespace groundfusion_ros {

namespace gf = groundfusion;

SlamNodelet::~SlamNodelet() {
  diagnostics_timer_.stop();
  tf_timer_.stop();
  if (tf_spinner_) tf_spinner_->stop();
  watchdog_timer_.stop();
  cloud_timer_.stop();
  octomap_timer_.stop();
  rgb_sub_.unsubscribe();
  depth_sub_.unsubscribe();
  info_sub_.unsubscribe();
  if (queue_) queue_->stop();
  if (process_thread_.joinable()) process_thread_.join();
  exporter_.reset();
  if (!configured_ || config_.ros.shutdown_octomap_path.empty()) return;
  try {
    gf::MapSnapshot s;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      s = mapper_->snapshot(true);
    }
    const std::unique_ptr<octomap::OcTree> tree = gf::buildMapOctoMap(s, config_.mapper.exports.octomap);
    gf::writeOctoMapBinary(*tree, config_.ros.shutdown_octomap_path);
    ROS_INFO("groundfusion SLAM: OctoMap (%zu leaves) written to %s at shutdown",
             static_cast<size_t>(tree->getNumLeafNodes()), config_.ros.shutdown_octomap_path.c_str());
  } catch (const std::exception& e) {
    ROS_ERROR("groundfusion SLAM: cannot write the OctoMap at shutdown: %s", e.what());
  }
}

bool SlamNodelet::configure() {
  try {
    config_ = loadSlamNodeConfig(getPrivateNodeHandle());
    mapper_ = std::make_unique<gf::Mapper>(config_.mapper);
    mapper_->setBeforeTimeReset([this](const gf::Mapper& m, const std::string& why) {
      const std::string dir = mapDirectory(config_.ros) + "/before_reset_" + std::to_string(m.lastStamp());
      NODELET_ERROR("%s: %s", why.c_str(), !config_.ros.save_before_reset ? "not saved (~save_before_reset false)"
                                                                            : m.save(dir).message.c_str());
    });
    if (config_.ros.extrinsic_source != "tf") {
      mapper_->setExtrinsic(gf::readExtrinsicYaml(config_.ros.extrinsic_source).T_parent_child);
    }
  } catch (const std::exception& e) {
    // Fail loudly and stay inert: shutting the manager down would take the other
    // nodelets (the camera driver) with it. The error is also on /diagnostics.
    config_error_ = e.what();
    mapper_.reset();
    NODELET_FATAL("groundfusion SLAM nodelet not started: %s", e.what());
    return false;
  }
  NODELET_INFO("%s", effectiveParametersText("groundfusion SLAM nodelet", config_.effective).c_str());
  // Process-wide (the manager's other nodelets too): each frame's images reuse
  // the pages the previous frame freed instead of faulting in new ones.
  if (config_.ros.retain_freed_memory) NODELET_INFO("%s", gf::retainFreedFrameMemory().describe().c_str());
  for (const std::string& name : config_.unknown) {
    NODELET_WARN("%s", unknownParameterText(getPrivateNodeHandle().getNamespace(), name).c_str());
  }
  return true;
}

namespace {
// diagnostic_updater's Updater, without the placeholder status ("Node starting
// up", no values) it publishes for each task as it is added: a reader of
// /diagnostics takes the first status of a name for the real one.
class QuietUpdater : public diagnostic_updater::Updater {
 public:
  using Updater::Updater;

 private:
  void addedTaskCallback(DiagnosticTaskInternal&) override {}
};
}  // namespace

void SlamNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  configured_ = configure();
  // The Updater names a status "<node name without its first character>:
  // <task>"; given "/" + the nodelet's name ("/slam"), they read
  // "/slam: configuration", ... as the nodelet's statuses always have.
  updater_ = std::make_unique<QuietUpdater>(nh, getPrivateNodeHandle(), "/" + getName());
  updater_->setHardwareID("groundfusion");
  addDiagnostics();
  const double period = configured_ ? config_.ros.diagnostics_period_s : 1.0;
  if (!configured_) {
    diagnostics_timer_ = nh.createTimer(ros::Duration(period), &SlamNodelet::publishDiagnostics, this);
    return;
  }
  tf_buffer_ = std::make_unique<tf2_ros::Buffer>(ros::Duration(30.0));
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, nh);
  advertise();
  queue_ = std::make_unique<gf::FrameQueue<PendingFrame>>(config_.mapper.scheduling.max_queued_frames);
  gf::BackgroundExporter::Callbacks cb;
  cb.snapshot = [this] {
    std::lock_guard<std::mutex> lock(mutex_);
    return mapper_->snapshot(true, true, false);  // the exports need no trajectory
  };
  cb.want_tree = [this] { return markers_pub_.getNumSubscribers() > 0 || octomap_pub_.getNumSubscribers() > 0; };
  cb.deliver = [this](gf::NavigationMaps&& maps) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      status_.floor = maps.floor;
    }
    // Publishing at normal priority: roscpp serialises a latched message inside
    // publish() while holding a process-wide topic lock that tracking needs too.
    const ros::Time stamp = ros::Time::now();
    const double floor_z = config_.mapper.exports.grid.floor_z_m;
    grid_pub_.publish(toOccupancyGridMsg(maps.grid, config_.ros.map_frame, stamp, floor_z));
    if (maps.tree) {
      if (octomap_pub_.getNumSubscribers() > 0) {
        octomap_pub_.publish(octomapBinaryMsg(*maps.tree, config_.ros.map_frame, stamp));
      }
      markers_pub_.publish(octomapMarkers(*maps.tree, config_.ros.map_frame, stamp, floor_z,
                                          floor_z + config_.mapper.exports.grid.max_obstacle_height_m));
    }
  };
  cb.failed = [this](const std::string& e) { NODELET_ERROR_THROTTLE(10.0, "OctoMap / grid export failed: %s", e.c_str()); };
  exporter_ = std::make_unique<gf::BackgroundExporter>(config_.mapper.exports, cb);
  process_thread_ = std::thread(&SlamNodelet::processLoop, this);
  subscribe();
  if (config_.ros.transform_publish_period > 0.0) {
    // Identity until the first frame: the map starts at the odometry's origin.
    // On its own queue and thread: a manager busy with images (or another
    // nodelet) does not delay it.
    ros::NodeHandle tf_nh(nh);
    tf_nh.setCallbackQueue(&tf_queue_);
    tf_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &tf_queue_);
    tf_spinner_->start();
    tf_timer_ = tf_nh.createTimer(ros::Duration(config_.ros.transform_publish_period), [this](const ros::TimerEvent& e) {
      // Stamped from the event's schedule, so that two events a busy manager
      // runs together (or a simulated clock that advances in steps) still
      // give distinct, evenly spaced stamps; never behind now.
      const ros::Duration ahead(config_.ros.transform_tolerance);
      const ros::Time now = ros::Time::now();
      const ros::Time stamp = e.current_expected + ahead < now ? now + ahead : e.current_expected + ahead;
      publishMapToOdom(stamp);
    });
  }
  if (config_.ros.map_publish_period_s > 0.0) {
    cloud_timer_ = nh.createTimer(ros::Duration(config_.ros.map_publish_period_s), &SlamNodelet::publishMapCloud, this);
  }
  if (config_.ros.octomap_period_s > 0.0) {
    octomap_timer_ = nh.createTimer(ros::Duration(config_.ros.octomap_period_s),
                                    [this](const ros::TimerEvent&) { exporter_->request(); });
  }
  // Last: its tasks read the queue and TF buffer made above.
  if (period > 0.0) {
    diagnostics_timer_ = nh.createTimer(ros::Duration(period), &SlamNodelet::publishDiagnostics, this);
  }
}

void SlamNodelet::addDiagnostics() {
  using diagnostic_updater::DiagnosticStatusWrapper;
  updater_->add("configuration", [this](DiagnosticStatusWrapper& s) {
    configurationDiagnostics(configured_ ? &config_ : nullptr, config_error_, s);
  });
  if (!configured_) return;
  updater_->add("tracking", [this](DiagnosticStatusWrapper& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    trackingDiagnostics(*mapper_, status_, s);
  });
  // The synchronised frames' rate (OK within 50 % of expected_camera_rate_hz,
  // over the last 5 reports) and their stamps (-1 .. 1 s from now on arrival).
  camera_rate_hz_ = config_.ros.expected_camera_rate_hz;
  frames_rate_ = std::make_unique<diagnostic_updater::TopicDiagnostic>(
      "camera frames", *updater_,
      diagnostic_updater::FrequencyStatusParam(&camera_rate_hz_, &camera_rate_hz_, 0.5, 5),
      diagnostic_updater::TimeStampStatusParam(-1.0, 1.0));
  updater_->add("frames", [this](DiagnosticStatusWrapper& s) {
    FramesReport r;
    r.queue_depth = queue_ ? queue_->size() : 0;
    r.queue_capacity = static_cast<size_t>(config_.mapper.scheduling.max_queued_frames);
    std::lock_guard<std::mutex> lock(mutex_);
    r.frames_fused = status_.frames_fused;
    r.dropped_at_last_report = dropped_at_last_report_;
    r.rectification = undistorter_.active() ? undistorter_.distortion().toString() : "none";
    framesDiagnostics(mapper_->stats(), r, s);
    dropped_at_last_report_ = mapper_->stats().frames_dropped;
  });
  updater_->add("odometry", [this](DiagnosticStatusWrapper& s) {
    const SlamRosConfig& c = config_.ros;
    OdometryReport r;
    r.transform = c.odom_frame + " -> " + c.base_frame;
    r.required = config_.mapper.require_odometry;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      r.used = mapper_->config().system.fusion.mode != gf::FusionMode::kVisual;
    }
    try {
      const ros::Time newest = tf_buffer_->lookupTransform(c.odom_frame, c.base_frame, ros::Time(0)).header.stamp;
      r.available = true;
      r.age_s = (ros::Time::now() - newest).toSec();
    } catch (const tf2::TransformException& e) {
      r.problem = e.what();
    }
    odometryDiagnostics(r, s);
  });
  updater_->add("tf", [this](DiagnosticStatusWrapper& s) {
    const SlamRosConfig& c = config_.ros;
    TransformReport r;
    r.transform = c.map_frame + " -> " + c.odom_frame;
    r.period_s = c.transform_publish_period;
    r.extrinsic_source = c.extrinsic_source;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      r.extrinsic_known = mapper_->hasExtrinsic();
    }
    const ros::Time now = ros::Time::now();
    std::lock_guard<std::mutex> lock(tf_mutex_);
    r.published = !last_tf_stamp_.isZero();
    r.age_s = (now - last_tf_stamp_).toSec();
    r.since_last_s = (now - last_tf_sent_).toSec();
    transformDiagnostics(r, s);
  });
}

void SlamNodelet::advertise() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  pose_pub_ = pnh.advertise<geometry_msgs::PoseStamped>("pose", 10);
  path_pub_ = pnh.advertise<nav_msgs::Path>("path", 1, true);
  health_pub_ = pnh.advertise<groundfusion_msgs::TrackingHealth>("health", 10);
  health_text_pub_ = pnh.advertise<visualization_msgs::Marker>("health_text", 2);
  cloud_pub_ = pnh.advertise<sensor_msgs::PointCloud2>("map_cloud", 1);
  markers_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("octomap_markers", 1, true);
  octomap_pub_ = pnh.advertise<groundfusion_msgs::Octomap>("octomap_binary", 1, true);
  grid_pub_ = nh.advertise<nav_msgs::OccupancyGrid>(config_.ros.grid_topic, 1, true);
  path_.header.frame_id = config_.ros.map_frame;
  save_srv_ = pnh.advertiseService("save_map", &SlamNodelet::onSaveMap, this);
  if (!config_.ros.mutating_services) return;  // no reset, mode or parameter changes
  reset_srv_ = pnh.advertiseService("reset", &SlamNodelet::onReset, this);
  mode_srv_ = pnh.advertiseService("set_fusion_mode", &SlamNodelet::onSetFusionMode, this);
  reconfigure_server_ = std::make_unique<dynamic_reconfigure::Server<SlamFusionConfig>>(reconfigure_mutex_, pnh);
  reconfigure_server_->updateConfig(toReconfigure(config_.mapper.system.fusion));  // the values in effect
  reconfigure_server_->setCallback(
      boost::bind(&SlamNodelet::onReconfigure, this, boost::placeholders::_1, boost::placeholders::_2));
}

void SlamNodelet::subscribe() {
  ros::NodeHandle& nh = getNodeHandle();
  const int q = config_.ros.sync_queue_size;
  // image_transport: the transport by parameter (a depth image keeps its
  // encoding only with "raw" or a lossless plugin).
  image_transport_ = std::make_unique<image_transport::ImageTransport>(nh);
  const image_transport::TransportHints hints(config_.ros.image_transport);
  rgb_sub_.subscribe(*image_transport_, config_.ros.rgb_topic, q, hints);
  depth_sub_.subscribe(*image_transport_, config_.ros.depth_topic, q, hints);
  info_sub_.subscribe(nh, config_.ros.camera_info_topic, q);
  using Img = sensor_msgs::ImageConstPtr;
  rgb_sub_.registerCallback(boost::function<void(const Img&)>([this](const Img&) { watchdog_.seen(InputWatchdog::kRgb); }));
  depth_sub_.registerCallback(
      boost::function<void(const Img&)>([this](const Img&) { watchdog_.seen(InputWatchdog::kDepth); }));
  info_sub_.registerCallback(boost::function<void(const sensor_msgs::CameraInfoConstPtr&)>(
      [this](const sensor_msgs::CameraInfoConstPtr&) { watchdog_.seen(InputWatchdog::kInfo); }));
  watchdog_timer_ = nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) {
    const std::string problem = watchdog_.problem(config_.ros);
    if (problem.empty()) return;
    std::lock_guard<std::mutex> lock(mutex_);
    status_.last_problem = problem;
    if (problems_.shouldLog(problem)) NODELET_ERROR("%s", problem.c_str());
  });
  using namespace boost::placeholders;
  if (config_.ros.approximate_sync) {
    approx_sync_ = std::make_unique<message_filters::Synchronizer<ApproxPolicy>>(ApproxPolicy(q), rgb_sub_,
                                                                                 depth_sub_, info_sub_);
    approx_sync_->setMaxIntervalDuration(ros::Duration(config_.ros.max_sync_dt_s));
    approx_sync_->registerCallback(boost::bind(&SlamNodelet::onFrame, this, _1, _2, _3));
  } else {
    exact_sync_ = std::make_unique<message_filters::Synchronizer<ExactPolicy>>(ExactPolicy(q), rgb_sub_, depth_sub_,
                                                                               info_sub_);
    exact_sync_->registerCallback(boost::bind(&SlamNodelet::onFrame, this, _1, _2, _3));
  }
}

void SlamNodelet::onFrame(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth,
                          const sensor_msgs::CameraInfoConstPtr& info) {
  watchdog_.seen(InputWatchdog::kSynced);  // here, not after processing: a slow frame is no missing input
  frames_rate_->tick(depth->header.stamp);
  const size_t dropped = queue_->push(PendingFrame{rgb, depth, info, ros::WallTime::now(), ros::Time::now()});
  if (dropped > 0) {
    std::lock_guard<std::mutex> lock(mutex_);
    mapper_->noteDropped(dropped);
  }
}

void SlamNodelet::processLoop() {
  PendingFrame f;
  while (queue_->pop(&f)) processFrame(f);
}

bool SlamNodelet::prepareFrame(const PendingFrame& f, gf::MapperInput* in, std::string* why) {
  const ros::Time stamp = f.depth->header.stamp;
  cv::Mat rgb, depth;
  std::string err;
  auto fail = [why](const std::string& what) {
    *why = what;
    return false;
  };
  if (!imageToRgb(*f.rgb, &rgb, &err)) return fail("colour " + f.rgb->header.frame_id + ": " + err);
  if (!imageToDepth(*f.depth, &depth, &err)) return fail("depth: " + err);
  gf::LensDistortion distortion;
  if (!cameraInfoToPinhole(*f.info, &in->camera, &distortion, &err)) return fail(err);
  if (rgb.size() != depth.size() || depth.cols != in->camera.width || depth.rows != in->camera.height) {
    return fail("size mismatch: colour " + std::to_string(rgb.cols) + "x" + std::to_string(rgb.rows) +
                ", depth " + std::to_string(depth.cols) + "x" + std::to_string(depth.rows) + ", camera_info " +
                std::to_string(in->camera.width) + "x" + std::to_string(in->camera.height));
  }
  // A camera_info with lens distortion: both images rectified onto its K
  // (the tables built once per calibration; zero distortion touches nothing).
  undistorter_.setCalibration(in->camera, distortion);  // both checked above: does not throw
  rgb = undistorter_.rectifyColour(rgb);
  depth = undistorter_.rectifyDepth(depth);
  in->camera_frame = f.depth->header.frame_id;
  if (in->camera_frame.empty()) return fail("the depth image has an empty header.frame_id");
  in->frame = gf::makeFrame(stamp.toSec(), rgb, depth);
  const SlamRosConfig& c = config_.ros;
  if (!mapper_->running() && c.extrinsic_source == "tf") {
    gf::SE3 T_B_C;
    if (!lookupTransform(*tf_buffer_, c.base_frame, in->camera_frame, stamp, c.tf_wait_s, &T_B_C, &err)) {
      return fail("no camera extrinsic (" + err + ")");
    }
    mapper_->setExtrinsic(T_B_C);
  }
  // Odometry at the image stamp; the visual mode uses it (for map -> odom) only if it is there.
  const double wait = mapper_->config().system.fusion.mode == gf::FusionMode::kVisual ? 0.0 : c.tf_wait_s;
  gf::SE3 T_O_B;
  if (lookupTransform(*tf_buffer_, c.odom_frame, c.base_frame, stamp, wait, &T_O_B, &err)) {
    gf::OdometrySample s;
    s.t = stamp.toSec();
    s.x = T_O_B.translation().x();
    s.y = T_O_B.translation().y();
    s.yaw = gf::so3Log(T_O_B.rotation()).z();
    const gf::OdometryInsertResult ins = mapper_->addOdometry(s);
    if (ins.event != gf::OdometryEvent::kNone && ins.event != gf::OdometryEvent::kDuplicate) {
      NODELET_WARN_THROTTLE(2.0, "odometry: %s", ins.message.c_str());
    }
  } else {
    in->odometry_problem = err;
  }
  return true;
}

void SlamNodelet::processFrame(const PendingFrame& f) {
  const ros::Time stamp = f.depth->header.stamp;
  std::lock_guard<std::mutex> lock(mutex_);
  status_.arrival_delay_s = (f.arrived_ros - stamp).toSec();
  status_.queue_wait_s = (ros::WallTime::now() - f.arrived).toSec();
  gf::MapperInput in;
  // With use_sim_time the clock reads 0 until the first /clock message: unknown,
  // so no frame can be judged to come from the future yet.
  const ros::Time now = ros::Time::now();
  in.clock_s = now.isZero() ? std::numeric_limits<double>::quiet_NaN() : now.toSec();
  std::string why;
  in.update_map = mapper_->shouldUpdateMap(status_.queue_wait_s);
  if (!prepareFrame(f, &in, &why)) {
    mapper_->noteRejected();
    return reject(stamp, why);
  }
  const gf::MapperFrameResult p = mapper_->process(in);
  updateMapToOdom();
  for (const gf::MapperEvent& e : p.events) {
    if (e.level == gf::MapperEvent::Level::kInfo) {
      NODELET_INFO("%s", e.text.c_str());
    } else if (e.throttle) {
      NODELET_WARN_THROTTLE(1.0, "%s", e.text.c_str());
    } else if (e.level == gf::MapperEvent::Level::kWarning) {
      NODELET_WARN("%s", e.text.c_str());
    } else {
      NODELET_ERROR("%s", e.text.c_str());
    }
  }
  if (p.status == gf::MapperFrameStatus::kWaitingForOdometry) {
    status_.last_problem = p.problem;
    health_pub_.publish(healthMessage(*mapper_, status_, config_.ros.map_frame, stamp, p.problem));
    return;
  }
  if (!p.processed()) return reject(stamp, p.problem);
  publishResult(p, stamp);
}

void SlamNodelet::publishResult(const gf::MapperFrameResult& r, const ros::Time& stamp) {
  status_.last = r.slam;
  if (r.slam.fused) ++status_.frames_fused;
  status_.T_map_C = r.T_map_C;
  geometry_msgs::PoseStamped pose;
  pose.header.stamp = stamp;
  pose.header.frame_id = config_.ros.map_frame;
  pose.pose = toPose(r.T_map_C);
  pose_pub_.publish(pose);
  status_.latency_s = (ros::Time::now() - stamp).toSec();
  if (r.map_started) path_.poses.clear();
  const SlamRosConfig& c = config_.ros;  // ~path: bounded, at most once per period
  if (r.slam.loop_corrected) {
    // A loop closure moved the whole trajectory: the path is rebuilt from it.
    setPathFromTrajectory(&path_, mapper_->snapshot(false).trajectory_map, static_cast<size_t>(c.max_path_poses));
    path_pub_.publish(path_);
  } else if (appendToPath(&path_, pose, static_cast<size_t>(c.max_path_poses), c.path_publish_period_s)) {
    path_pub_.publish(path_);
  }
  if (r.odometry_at_frame && config_.ros.transform_publish_period <= 0.0) publishMapToOdom(stamp);
  const groundfusion_msgs::TrackingHealth h = healthMessage(*mapper_, status_, config_.ros.map_frame, stamp, "");
  health_pub_.publish(h);
  if (health_text_pub_.getNumSubscribers() > 0) health_text_pub_.publish(healthText(h, r.T_map_C));
  if (r.slam.front_end.times.total_ms > 100.0) {
    NODELET_WARN_THROTTLE(5.0, "slow frame: %.1f ms in the mapper (queue wait %.1f ms)", r.slam.front_end.times.total_ms,
                          status_.queue_wait_s * 1e3);
  }
}

void SlamNodelet::updateMapToOdom() {
  std::lock_guard<std::mutex> lock(tf_mutex_);
  map_to_odom_ = mapper_->T_map_odom();
}

void SlamNodelet::publishMapToOdom(const ros::Time& stamp) {
  geometry_msgs::TransformStamped tf;
  {
    std::lock_guard<std::mutex> lock(tf_mutex_);
    // No clock yet (simulated time before /clock), or a clock that stands
    // (a paused simulation): nothing new to say (listeners warn about a
    // repeated or older stamp). Time going back by more than a second (a
    // restarted simulator, a looping bag) starts over.
    if (stamp.isZero()) return;
    if (stamp <= last_tf_stamp_ && stamp + ros::Duration(1.0) > last_tf_stamp_) return;
    last_tf_stamp_ = stamp;
    last_tf_sent_ = ros::Time::now();
    tf.transform = toTransform(map_to_odom_);
  }
  tf.header.stamp = stamp;
  tf.header.frame_id = config_.ros.map_frame;
  tf.child_frame_id = config_.ros.odom_frame;
  tf_broadcaster_.sendTransform(tf);
}

void SlamNodelet::reject(const ros::Time& stamp, const std::string& why) {
  status_.last_problem = why;
  if (problems_.shouldLog(why)) NODELET_ERROR("frame at %.3f skipped: %s", stamp.toSec(), why.c_str());
  const groundfusion_msgs::TrackingHealth h = healthMessage(*mapper_, status_, config_.ros.map_frame, stamp, why);
  health_pub_.publish(h);
  if (health_text_pub_.getNumSubscribers() > 0) health_text_pub_.publish(healthText(h, status_.T_map_C));
}

void SlamNodelet::onReconfigure(SlamFusionConfig& c, uint32_t /*level*/) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    mapper_->setFusionConfig(fromReconfigure(c, mapper_->config().system.fusion));
  } catch (const std::exception& e) {
    NODELET_ERROR("dynamic_reconfigure: fusion parameters refused, keeping the previous ones: %s", e.what());
    c = toReconfigure(mapper_->config().system.fusion);  // report back what is in effect
    return;
  }
  const gf::FusionConfig& f = mapper_->config().system.fusion;
  NODELET_INFO("fusion: mode %s, balance_scale %g, fixed_weight %g, weight [%g, %g], planar_weight %g",
               gf::toString(f.mode), f.balance_scale, f.fixed_weight, f.weight_min, f.weight_max, f.planar_weight);
}

bool SlamNodelet::onSetFusionMode(groundfusion_msgs::SetFusionMode::Request& req,
                                  groundfusion_msgs::SetFusionMode::Response& res) {
  SlamFusionConfig current;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    gf::FusionConfig f = mapper_->config().system.fusion;
    try {
      f.mode = gf::fusionModeFromString(req.mode);
      mapper_->setFusionConfig(f);
      res.success = true;
      res.message = "fusion mode is now " + req.mode;
    } catch (const std::exception& e) {
      res.success = false;
      res.message = e.what();
    }
    current = toReconfigure(mapper_->config().system.fusion);
  }
  if (res.success) {
    reconfigure_server_->updateConfig(current);  // keep dynamic_reconfigure in step
    NODELET_INFO("set_fusion_mode: %s", res.message.c_str());
  } else {
    NODELET_ERROR("set_fusion_mode refused: %s", res.message.c_str());
  }
  return true;
}

bool SlamNodelet::onReset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  mapper_->reset();
  updateMapToOdom();
  path_.poses.clear();
  res.success = true;
  res.message = "map, keyframes and path cleared; the next frame starts a new map";
  NODELET_INFO("reset: %s", res.message.c_str());
  return true;
}

bool SlamNodelet::onSaveMap(groundfusion_msgs::SaveMap::Request& req, groundfusion_msgs::SaveMap::Response& res) {
  std::string why;
  const std::string dir = saveDirectory(config_.ros, req.name, &why);
  gf::MapSnapshot s;
  gf::JsonObject summary;
  if (!dir.empty()) {
    std::lock_guard<std::mutex> lock(mutex_);
    s = mapper_->snapshot(true);
    mapper_->addSummary(&summary);
  }
  const gf::SaveResult r = dir.empty() ? gf::SaveResult{false, why, {}}
                                       : gf::saveMap(dir, s, config_.mapper.exports, {{"summary.json", summary.str()}});
  res.success = r.success;
  res.message = r.success ? r.message : "save_map: " + r.message;
  res.files = r.files;
  if (r.success) NODELET_INFO("%s", res.message.c_str());
  if (!r.success) NODELET_ERROR("%s", res.message.c_str());
  return true;
}

void SlamNodelet::publishMapCloud(const ros::TimerEvent&) {
  if (cloud_pub_.getNumSubscribers() == 0) return;
  gf::MapSnapshot s;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    s = mapper_->snapshot(true, true, false);
  }
  if (s.surfels.size() == 0) return;
  cloud_pub_.publish(toPointCloud2(s, config_.ros.map_frame, ros::Time::now(), config_.ros.map_cloud_voxel_m));
}

void SlamNodelet::publishDiagnostics(const ros::TimerEvent&) {
  refreshHeapStats(30.0);  // outside the map's lock
  updater_->force_update();  // each task takes the locks it needs
}

}  // namespace groundfusion_ros

PLUGINLIB_EXPORT_CLASS(groundfusion_ros::SlamNodelet, nodelet::Nodelet)
