// The simulated TurtleBot2 + Kinect in a world: robot physics, Kobuki-style
// odometry, the bumper, the scripted drive and the RGB-D renderer, ROS-free.
//
// Frames (REP-105 / OpenNI2):
//  - world W: the world file's frame (z up, floor at z = 0), see world.h.
//  - odom O: the base's start pose; odometry() is T_O_B, planar.
//  - base_footprint B: x forward, y left, z up, on the floor.
//  - camera_link: x forward, y left, z up; the optical frame C: z forward,
//    x right, y down. cameraToBase() is T_B_C of the OPTICAL frame.
//
// Time: the simulator advances in fixed physics ticks of 1 / robot.physics_rate_hz
// (default 300 Hz). step(dt_s) runs as many ticks as fit into the accumulated
// requested time, so timeS() is always a whole number of ticks. The odometry
// is latched every 1 / odometry.rate_hz (50 Hz) of simulated time.
//
// Determinism: everything random is derived from the scenario's seed. Robot and
// odometry noise come from seeded generators consumed once per tick; image noise
// from a counter-based hash of (seed, frame index, pixel), so a run is
// byte-identical for any number of OpenMP threads.
//
// Threading: not thread-safe; call all methods from one thread. renderFrame()
// uses OpenMP internally (omp_set_num_threads / OMP_NUM_THREADS).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_sim/robot.h"  // OdometryReading
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/scene_mesh.h"
#include "groundfusion_sim/world.h"

namespace groundfusion {
namespace sim {

/// One camera frame. A dropped frame has dropped == true and EMPTY images
/// (nothing is rendered for it); the frame index still advances.
struct RenderedFrame {
  double t_s = 0.0;
  long index = 0;       // 0, 1, 2, ... one per renderFrame() call
  cv::Mat rgb;          // CV_8UC3, RGB order
  cv::Mat depth_m;      // CV_32FC1, metres, 0 = invalid
  bool dropped = false;
};

class Renderer;
class DriveScript;

class Simulator {
 public:
  /// Builds the scene and the robot at the scenario's start pose; seeds all
  /// noise from scenario.seed. Throws std::invalid_argument on an invalid
  /// scenario (e.g. a start pose inside an obstacle).
  explicit Simulator(const Scenario& scenario);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// Velocity command (the Twist), held until changed. Clamped to the speed
  /// limits; the acceleration limits shape the actual velocity.
  void setVelocityCommand(double v_mps, double w_radps);
  /// Advances physics and odometry by dt_s (>= 0) in whole physics ticks.
  void step(double dt_s);
  double timeS() const;

  /// T_W_B, the true base_footprint pose in the world.
  SE3 groundTruthBasePose() const;
  /// T_W_C, the true camera OPTICAL frame pose in the world (incl. mount error).
  SE3 groundTruthCameraPose() const;
  /// True base velocity (after acceleration limits and collisions).
  std::pair<double, double> groundTruthVelocity() const;
  /// The latest 50 Hz odometry sample (noisy, odom frame).
  OdometryReading odometry() const;
  /// True while the robot touches an obstacle (it is stopped there).
  bool bumperPressed() const;

  /// True T_B_C (optical frame in base_footprint), including the mount error.
  SE3 cameraToBase() const;
  /// Nominal T_B_C from the configured mount, without the error.
  SE3 nominalCameraToBase() const;
  /// T_link_C: the fixed rotation from camera_link to the optical frame.
  static SE3 linkToOptical();
  PinholeCamera camera() const;
  /// The lens distortion of the raw images (scenario camera.distortion; zero:
  /// ideal pinhole images).
  const LensDistortion& distortion() const { return scenario_.camera.distortion; }

  /// Renders colour and depth at timeS() from the true camera pose, with the
  /// scenario's noise, and applies the drop schedule. The depth is at timeS();
  /// with the scenario's colour_sensor faults the colour is what the real
  /// colour camera sees (misregistered, time_offset_s later, rolling shutter),
  /// from the base's current velocity (constant over the offset). With a lens
  /// distortion both images are the raw ones: raw pixel (u, v) shows the
  /// pinhole rendering at the ideal pixel the lens maps onto it (colour
  /// bilinear, depth nearest; nothing beyond the rendered field).
  RenderedFrame renderFrame();

  /// (v, w) of the scenario's scripted drive for the current time and the
  /// feedback pose (odometry or ground truth, drive.feedback); (0, 0) once the
  /// script is finished or if there is none. Advances the script's segment
  /// index when a segment is reached; call it at a steady rate (e.g. 50 Hz).
  std::pair<double, double> scriptedCommand();
  bool scriptFinished() const;
  /// Index of the segment being driven (segments.size() * repeat when done).
  int scriptSegmentIndex() const;

  /// Pedestrian (name, position, heading) at timeS(), for visualisation.
  struct PedestrianState {
    std::string name;
    Eigen::Vector2d position_m;
    double heading_rad;
  };
  std::vector<PedestrianState> pedestrians() const;

  /// The renderer (e.g. for Renderer::lastTiming() in benchmarks).
  const Renderer& renderer() const { return *renderer_; }

  const Scenario& scenario() const { return scenario_; }
  const World& world() const { return scenario_.world; }

 private:
  /// True if frame `index` at time t_s is dropped by the scenario's schedule.
  bool frameDropped(long index, double t_s) const;

  Scenario scenario_;  // its world includes the scenario's extra pedestrians
  SceneMesh static_mesh_;
  SE3 T_B_C_, T_B_C_nominal_;
  std::unique_ptr<Robot> robot_;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<DriveScript> script_;
  double requested_time_s_ = 0.0;
  long frame_index_ = 0;
  cv::Mat lens_map_x_, lens_map_y_;  // raw pixel -> ideal pixel (CV_32FC1), empty without distortion
};

}  // namespace sim
}  // namespace groundfusion
