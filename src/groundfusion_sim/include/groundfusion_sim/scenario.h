// A simulation scenario, parsed from a YAML file under config/scenarios/: the
// world, the robot and its start pose, the camera and its mount, the sensor
// noise models, the scripted drive, the difficult-case options and the seed.
//
// Units: SI in the structs (metres, radians, seconds); the YAML files write
// angles in degrees (`*_deg`). The format is documented in
// src/groundfusion_sim/README.md.
//
// Plain data, no threading concerns. loadScenario() validates everything and
// throws ConfigError naming the file, the key and what was expected.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/camera/undistorter.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/motion/drive_follower.h"
#include "groundfusion_sim/config_error.h"
#include "groundfusion_sim/world.h"

namespace groundfusion {
namespace sim {

/// The RGB-D camera and its mount on the base.
struct CameraConfig {
  PinholeCamera intrinsics;  // Kinect v1 defaults: 640x480, f = 525, c = (319.5, 239.5)
  double rate_hz = 30.0;
  // camera_link in base_footprint (REP-103: x forward, y left, z up; roll,
  // pitch, yaw about x, y, z; positive pitch tilts the camera down).
  Eigen::Vector3d mount_xyz_m{0.0, 0.0, 1.6};
  Eigen::Vector3d mount_rpy_rad{0.0, 25.0 * M_PI / 180.0, 0.0};
  // Mount error, applied in camera_link: T_B_link_true = T_B_link * T_err.
  Eigen::Vector3d mount_error_xyz_m{0.0, 0.0, 0.0};
  Eigen::Vector3d mount_error_rpy_rad{0.0, 0.0, 0.0};
  double exposure_s = 0.02;   // colour exposure (motion blur length)
  bool motion_blur = false;   // blur colour along the rotational image motion
  int motion_blur_samples = 9;
  // The lens: the raw colour and (registered) depth images are distorted by
  // this model (OpenCV's, as a ROS camera_info's D), published in camera_info
  // and intrinsics.txt; none by default (ideal pinhole images).
  LensDistortion distortion;
};

/// Kinect v1 depth model (see the simulator README, "Sensor models").
struct DepthNoiseConfig {
  bool enabled = true;        // false: exact depth (range limits still apply)
  double min_range_m = 0.5;
  double max_range_m = 4.5;
  // Axial noise sigma(z) = a + b (z - z0)^2 (Nguyen, Izadi & Lovell 2012).
  double sigma_a_m = 0.0012;
  double sigma_b_per_m = 0.0019;
  double sigma_z0_m = 0.4;
  bool angle_term = true;     // + 0.0001 / sqrt(z) * theta^2 / (pi/2 - theta)^2
  // Disparity quantisation: z = baseline * focal / d, d in steps of 1/subpixel px.
  bool quantization = true;
  double baseline_m = 0.075;
  double disparity_focal_px = 580.0;
  int disparity_subpixel = 8;
  // Missing depth.
  bool projector_shadow = true;      // IR projector `baseline_m` to the camera's +x
  double edge_jump_m = 0.06;         // depth discontinuity threshold ...
  double edge_jump_per_m = 0.03;     // ... + this * z
  double edge_dropout_prob = 0.6;    // chance to lose a pixel next to an edge
  double grazing_start_deg = 70.0;   // incidence angle where dropout begins
  double grazing_max_deg = 82.0;     // incidence angle beyond which depth is lost
  double random_dropout_prob = 0.002;
};

/// Colour sensor noise: Gaussian per channel, sigma = a + b * sqrt(value).
struct ColorNoiseConfig {
  bool enabled = true;
  double sigma_const = 0.008;   // in units of full scale (1.0 = 255)
  double sigma_shot = 0.012;    // shot-noise factor times sqrt(value in [0, 1])
  double gain = 1.0;            // exposure gain applied before noise
};

/// The Kinect v1 colour camera's faults relative to the depth camera (scenario
/// key `colour_sensor`, see the simulator README, "Sensor models"). All off /
/// zero is the "ideal" preset: colour perfectly registered to and in sync with
/// the depth, constant exposure (the renderer's output is then bit-identical
/// to that without this block). fromPreset("realistic") holds the Kinect v1
/// defaults; in a scenario, `preset: realistic` also turns on the camera's
/// motion blur (exposure 0.02 s) unless the camera block sets it.
struct ColourSensorConfig {
  std::string preset = "ideal";  // "ideal" or "realistic": the defaults the keys started from
  // True colour camera pose error relative to the nominal registration, in
  // the optical frame: C_colour = C_depth * T_mis (rpy about the optical x, y,
  // z axes, R = Rz(yaw) Ry(pitch) Rx(roll)).
  Eigen::Vector3d misregistration_xyz_m{0.0, 0.0, 0.0};
  Eigen::Vector3d misregistration_rpy_rad{0.0, 0.0, 0.0};
  double time_offset_s = 0.0;      // colour captured this much after the depth (may be < 0)
  double rolling_shutter_s = 0.0;  // readout time from the top row to the bottom row
  // Auto exposure: a per-frame gain in linear colour, moved towards the gain
  // that brings the mean encoded brightness of the last frame to ae_target,
  // with time constant ae_time_constant_s, within [ae_gain_min, ae_gain_max].
  bool auto_exposure = false;
  double ae_target = 0.45;
  double ae_time_constant_s = 0.5;
  double ae_gain_min = 0.25;
  double ae_gain_max = 4.0;
  // Auto white balance drift: the red and blue gains relative to green do a
  // random walk (per sqrt(s)), reflected at 1 +- white_balance_max_deviation.
  double white_balance_drift_per_sqrt_s = 0.0;
  double white_balance_max_deviation = 0.1;

  /// The presets: "ideal" (all off) and "realistic" (Kinect v1). Throws
  /// std::invalid_argument for another name.
  static ColourSensorConfig fromPreset(const std::string& name);
  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
  bool geometricErrors() const {
    return misregistration_xyz_m != Eigen::Vector3d::Zero() ||
           misregistration_rpy_rad != Eigen::Vector3d::Zero() || time_offset_s != 0.0 ||
           rolling_shutter_s != 0.0;
  }
  bool photometricErrors() const { return auto_exposure || white_balance_drift_per_sqrt_s > 0.0; }
};

/// TurtleBot2 / Kobuki base.
struct RobotConfig {
  double start_x_m = 0.0;       // start pose of base_footprint in the world
  double start_y_m = 0.0;
  double start_yaw_rad = 0.0;
  double max_v_mps = 0.7;
  double max_w_radps = 3.14;
  double max_accel_mps2 = 1.0;
  double max_alpha_radps2 = 3.0;
  double radius_m = 0.177;
  double height_m = 1.7;        // obstacles lower than this stop the robot
  double physics_rate_hz = 300.0;
};

/// Kobuki odometry: x/y from the wheel encoders, yaw from the gyro.
struct OdometryConfig {
  double rate_hz = 50.0;
  double wheel_separation_m = 0.230;
  double left_scale_error = 0.0;      // measured = true * (1 + error)
  double right_scale_error = 0.0;
  double slip_sigma_sqrt_m = 0.0;     // per-wheel distance noise, m per sqrt(m)
  std::string heading_source = "gyro";  // "gyro" or "encoders"
  double gyro_scale_error = 0.0;
  double gyro_bias_radps = 0.0;                    // initial bias
  double gyro_bias_walk_radps_sqrt_s = 0.0;        // bias random walk
  double gyro_noise_radps_sqrt_hz = 0.0;           // white rate noise density
};

/// One step of a scripted drive.
// DriveSegment: groundfusion_core/motion/drive_follower.h (shared with the
// movement-pattern executor).

/// The scripted drive: segments (or waypoints, which become kGoto segments)
/// followed closed-loop on the feedback pose.
struct DriveConfig {
  std::vector<DriveSegment> segments;  // empty: no script
  std::string feedback = "odometry";   // "odometry" or "ground_truth"
  double linear_speed_mps = 0.2;       // the paper's speeds
  double angular_speed_radps = 0.4;
  int repeat = 1;                      // run the segment list this many times
  double position_tolerance_m = 0.02;
  double angle_tolerance_rad = 0.5 * M_PI / 180.0;
};

/// Explicit run of dropped frames.
struct DropRun {
  double start_s = 0.0;
  int frames = 10;
};

/// Dropped camera frames (decided per frame index from the seed, stateless).
struct DropConfig {
  double probability = 0.0;            // each frame independently
  double run_start_probability = 0.0;  // each frame starts a run of run_length
  int run_length = 10;
  std::vector<DropRun> runs;
};

/// A fault of the base over a time window (scenario key `base_faults`):
///  kStuck     the base is held (a chair leg, a carpet edge): it neither moves
///             nor turns, while its wheels keep turning at the commanded speed;
///             the gyro sees no turn.
///  kSlip      the wheels turn `factor` times the distance and turn the base
///             actually makes (the gyro sees the true turn).
///  kLift      the base is lifted and carried: its true pose moves by
///             (dx_m, dy_m, dyaw) in its own start-of-lift frame, smoothly
///             over the window; the wheels stop (the Kobuki cuts its motors on
///             a wheel drop) and the commands are ignored; the gyro sees the
///             carry's turn; with cover_camera the images are covered (depth
///             0, colour dark) for the whole window.
///  kGyroBiasStep  from start_s on, the gyro's bias changes by bias_radps.
///  kBump      over the window the gyro reads rate_radps more (a knock).
struct BaseFault {
  enum class Type { kStuck, kSlip, kLift, kGyroBiasStep, kBump };
  Type type = Type::kStuck;
  double start_s = 0.0;
  double duration_s = 1.0;   // not read by kGyroBiasStep (it lasts)
  double factor = 1.5;       // kSlip: wheel distance / true distance
  double dx_m = 0.0, dy_m = 0.0, dyaw_rad = 0.0;  // kLift: the carry
  bool cover_camera = true;  // kLift
  double bias_radps = 0.0;   // kGyroBiasStep
  double rate_radps = 0.0;   // kBump
  bool activeAt(double t_s) const {
    return t_s >= start_s && (type == Type::kGyroBiasStep || t_s < start_s + duration_s);
  }
};
const char* toString(BaseFault::Type type);

struct Scenario {
  std::string name;
  std::string description;
  std::string file;        // the scenario YAML
  std::string world_path;  // resolved path of the world YAML
  World world;
  std::uint64_t seed = 1;
  double duration_s = 0.0;  // 0: until the script finishes (+ settle_s)
  double settle_s = 1.0;
  CameraConfig camera;
  DepthNoiseConfig depth_noise;
  ColorNoiseConfig color_noise;
  ColourSensorConfig colour_sensor;
  RobotConfig robot;
  OdometryConfig odometry;
  DriveConfig drive;
  DropConfig drops;
  bool world_pedestrians = true;        // false: the world's pedestrians are removed
  std::vector<Pedestrian> pedestrians;  // added to the world's
  std::vector<std::string> difficulties;  // tags, e.g. "frame_drops", "pedestrians"
  std::vector<BaseFault> base_faults;     // in time order
};

/// Parses and validates a scenario. The `world:` entry is resolved, in order,
/// as an absolute path, relative to ../worlds/ beside the scenario's folder
/// (config/worlds/ for config/scenarios/), relative to the scenario's folder
/// (never the scenario file itself), and finally in the compiled-in
/// config/worlds/ (defaultConfigDir()). Throws ConfigError(file, key, expected).
Scenario loadScenario(const std::string& path);

/// The effective scenario as YAML (every field, defaults filled in); `world`
/// is written as given in `world_file`. loadScenario() reads it back.
std::string scenarioToYaml(const Scenario& scenario, const std::string& world_file);

/// The folder with the shipped worlds and scenarios (compiled-in default,
/// overridden by the environment variable GROUNDFUSION_CONFIG_DIR).
std::string defaultConfigDir();

}  // namespace sim
}  // namespace groundfusion
