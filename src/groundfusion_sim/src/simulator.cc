#include "groundfusion_sim/simulator.h"

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "groundfusion_sim/drive_script.h"
#include "groundfusion_sim/noise_hash.h"
#include "groundfusion_sim/renderer.h"

namespace groundfusion {
namespace sim {
namespace {

Eigen::Matrix3d rpyMatrix(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

}  // namespace

SE3 Simulator::linkToOptical() {
  Eigen::Matrix3d R;
  // Columns: the optical x (right), y (down), z (forward) axes in camera_link.
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return SE3(R, Eigen::Vector3d::Zero());
}

Simulator::Simulator(const Scenario& scenario) : scenario_(scenario) {
  World& world = scenario_.world;
  if (!scenario_.world_pedestrians) world.pedestrians.clear();
  for (const auto& p : scenario_.pedestrians) world.pedestrians.push_back(p);
  static_mesh_ = buildStaticScene(world);

  const CameraConfig& cam = scenario_.camera;
  const SE3 T_B_link(rpyMatrix(cam.mount_rpy_rad), cam.mount_xyz_m);
  const SE3 T_err(rpyMatrix(cam.mount_error_rpy_rad), cam.mount_error_xyz_m);
  T_B_C_nominal_ = T_B_link * linkToOptical();
  T_B_C_ = T_B_link * T_err * linkToOptical();

  Robot::Config rc;
  rc.robot = scenario_.robot;
  rc.odometry = scenario_.odometry;
  rc.faults = scenario_.base_faults;
  rc.seed = hashKey(scenario_.seed, kStreamRobot);
  try {
    robot_ = std::make_unique<Robot>(rc, static_mesh_.solids, &world.pedestrians);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(scenario_.file + ": robot.start: " + e.what());
  }

  Renderer::Config cfg;
  cfg.camera = cam.intrinsics;
  cfg.depth_noise = scenario_.depth_noise;
  cfg.color_noise = scenario_.color_noise;
  cfg.lighting = world.lighting;
  cfg.seed = scenario_.seed;
  cfg.motion_blur = cam.motion_blur;
  cfg.motion_blur_samples = cam.motion_blur_samples;
  cfg.exposure_s = cam.exposure_s;
  cfg.colour_sensor = scenario_.colour_sensor;
  cfg.frame_period_s = 1.0 / cam.rate_hz;
  renderer_ = std::make_unique<Renderer>(cfg);

  if (!cam.distortion.isZero()) {
    // For every raw pixel, the ideal pixel the lens images there: the inverse
    // of the forward model, solved per pixel to 1e-9 of a normalised unit.
    const PinholeCamera& K = cam.intrinsics;
    const cv::Matx33d Km(K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0);
    std::vector<cv::Point2f> raw;
    raw.reserve(static_cast<size_t>(K.width) * K.height);
    for (int v = 0; v < K.height; ++v) {
      for (int u = 0; u < K.width; ++u) raw.emplace_back(static_cast<float>(u), static_cast<float>(v));
    }
    std::vector<cv::Point2f> ideal;
    cv::undistortPoints(raw, ideal, Km, cam.distortion.coefficients, cv::noArray(), Km,
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-9));
    lens_map_x_.create(K.height, K.width, CV_32FC1);
    lens_map_y_.create(K.height, K.width, CV_32FC1);
    for (int v = 0, i = 0; v < K.height; ++v) {
      for (int u = 0; u < K.width; ++u, ++i) {
        lens_map_x_.at<float>(v, u) = ideal[i].x;
        lens_map_y_.at<float>(v, u) = ideal[i].y;
      }
    }
  }

  if (!scenario_.drive.segments.empty()) {
    DriveScript::Pose2 start;
    start.x = scenario_.robot.start_x_m;
    start.y = scenario_.robot.start_y_m;
    start.yaw = scenario_.robot.start_yaw_rad;
    script_ = std::make_unique<DriveScript>(scenario_.drive, scenario_.robot, start);
  }
}

Simulator::~Simulator() = default;

void Simulator::setVelocityCommand(double v_mps, double w_radps) {
  robot_->setCommand(v_mps, w_radps);
}

void Simulator::step(double dt_s) {
  if (!(dt_s >= 0.0) || !std::isfinite(dt_s)) {
    throw std::invalid_argument("Simulator::step: dt_s must be finite and >= 0");
  }
  requested_time_s_ += dt_s;
  const double tick = robot_->dt();
  while ((robot_->ticks() + 1) * tick <= requested_time_s_ + 0.5 * tick) robot_->tick();
}

double Simulator::timeS() const { return robot_->timeS(); }

SE3 Simulator::groundTruthBasePose() const { return robot_->pose(); }

SE3 Simulator::groundTruthCameraPose() const { return robot_->pose() * T_B_C_; }

std::pair<double, double> Simulator::groundTruthVelocity() const {
  return {robot_->v(), robot_->w()};
}

OdometryReading Simulator::odometry() const { return robot_->odometry(); }

bool Simulator::bumperPressed() const { return robot_->bumper(); }

SE3 Simulator::cameraToBase() const { return T_B_C_; }

SE3 Simulator::nominalCameraToBase() const { return T_B_C_nominal_; }

PinholeCamera Simulator::camera() const { return scenario_.camera.intrinsics; }

bool Simulator::frameDropped(long index, double t_s) const {
  const DropConfig& d = scenario_.drops;
  const std::uint64_t seed = scenario_.seed;
  if (d.probability > 0.0 &&
      uniform01(hashKey(seed, kStreamFrameDrop, static_cast<std::uint64_t>(index))) < d.probability) {
    return true;
  }
  if (d.run_start_probability > 0.0) {
    for (long j = std::max(0L, index - d.run_length + 1); j <= index; ++j) {
      if (uniform01(hashKey(seed, kStreamFrameDropRun, static_cast<std::uint64_t>(j))) <
          d.run_start_probability) {
        return true;
      }
    }
  }
  const double period = 1.0 / scenario_.camera.rate_hz;
  for (const DropRun& r : d.runs) {
    if (t_s >= r.start_s - 1e-9 && t_s < r.start_s + r.frames * period - 0.5 * period) return true;
  }
  return false;
}

RenderedFrame Simulator::renderFrame() {
  RenderedFrame f;
  f.t_s = timeS();
  f.index = frame_index_++;
  f.dropped = frameDropped(f.index, f.t_s);
  if (f.dropped) return f;
  const World& world = scenario_.world;
  const SceneMesh* mesh = &static_mesh_;
  SceneMesh with_people;
  if (!world.pedestrians.empty()) {
    with_people = static_mesh_;
    addPedestrians(world, f.t_s, &with_people);
    mesh = &with_people;
  }
  // The camera's body twist in the optical frame from the base's (v, 0, 0)
  // and (0, 0, w): omega_C = R_C_B w_B, v_C = R_C_B (v_B + w_B x p_B_C) (the
  // base's constant-velocity arc is then exactly the camera's exp(tau xi)).
  const Eigen::Matrix3d R_C_B = T_B_C_.rotation().transpose();
  const Eigen::Vector3d w_B(0.0, 0.0, robot_->w());
  const Eigen::Vector3d v_B(robot_->v(), 0.0, 0.0);
  Renderer::Motion motion;
  motion.omega_C_radps = R_C_B * w_B;
  motion.v_C_mps = R_C_B * (v_B + w_B.cross(T_B_C_.translation()));
  Renderer::Output out;
  renderer_->render(*mesh, groundTruthCameraPose(), f.index, motion, &out);
  f.rgb = out.rgb;
  f.depth_m = out.depth_m;
  if (!lens_map_x_.empty()) {
    cv::remap(out.rgb, f.rgb, lens_map_x_, lens_map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::remap(out.depth_m, f.depth_m, lens_map_x_, lens_map_y_, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
  }
  if (robot_->cameraCovered()) {
    // A hand or a body over the lens: nothing in the depth range, colour dark.
    f.depth_m.setTo(0.0f);
    f.rgb = cv::Mat(f.rgb.size(), f.rgb.type(), cv::Scalar(12, 10, 9));
  }
  return f;
}

std::pair<double, double> Simulator::scriptedCommand() {
  if (!script_) return {0.0, 0.0};
  DriveScript::Pose2 pose;
  if (script_->feedbackIsOdometry()) {
    const OdometryReading o = robot_->odometry();
    pose.x = o.x_m;
    pose.y = o.y_m;
    pose.yaw = o.yaw_rad;
  } else {
    pose.x = robot_->x();
    pose.y = robot_->y();
    pose.yaw = robot_->yaw();
  }
  return script_->command(timeS(), pose);
}

bool Simulator::scriptFinished() const { return !script_ || script_->finished(); }

int Simulator::scriptSegmentIndex() const { return script_ ? script_->segmentIndex() : 0; }

std::vector<Simulator::PedestrianState> Simulator::pedestrians() const {
  std::vector<PedestrianState> out;
  for (const auto& p : scenario_.world.pedestrians) {
    PedestrianState s;
    s.name = p.name;
    pedestrianState(p, timeS(), &s.position_m, &s.heading_rad, nullptr);
    out.push_back(s);
  }
  return out;
}

}  // namespace sim
}  // namespace groundfusion
