#include "groundfusion_sim/scenario.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/config/config_reader.h"

#ifndef GF_SIM_CONFIG_DIR
#define GF_SIM_CONFIG_DIR "config"
#endif

namespace groundfusion {
namespace sim {
namespace {

bool isFile(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

bool sameFile(const std::string& a, const std::string& b) {
  struct stat sa, sb;
  return stat(a.c_str(), &sa) == 0 && stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev &&
         sa.st_ino == sb.st_ino;
}

std::string dirName(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

// A quantity written as a number (in the default unit) or "<number> <unit>".
double quantity(ConfigReader& r, const std::string& key, const std::string& what,
                const std::vector<std::pair<std::string, double>>& units) {
  std::string expected = what + " as a number or '<number> <unit>' with unit";
  for (size_t i = 0; i < units.size(); ++i) expected += (i ? ", " : " ") + units[i].first;
  const std::string s = r.scalar(key, expected);
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || !std::isfinite(v)) r.fail(key, expected, r.describe(key));
  std::string unit(end);
  unit.erase(0, unit.find_first_not_of(' '));
  unit.erase(unit.find_last_not_of(' ') + 1);
  if (unit.empty()) return v * units.front().second;
  for (const auto& u : units) {
    if (u.first == unit) return v * u.second;
  }
  r.fail(key, expected, "unit '" + unit + "'");
}

// Limits of colour_sensor.misregistration_* (the warp assumes a small error).
constexpr double kMaxMisregistrationM = 0.05;
constexpr double kMaxMisregistrationDeg = 5.0;

std::string num(double v) {
  std::ostringstream o;
  o << std::setprecision(12) << v;
  return o.str();
}

const std::vector<std::pair<std::string, double>> kLength = {{"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}};
const std::vector<std::pair<std::string, double>> kAngle = {{"deg", M_PI / 180.0}, {"rad", 1.0}};
const std::vector<std::pair<std::string, double>> kTime = {{"s", 1.0}, {"min", 60.0}};

// base_faults: a list of {type, start_s, duration_s, ...} (BaseFault).
void parseBaseFaults(ConfigReader& r, Scenario* sc) {
  using T = BaseFault::Type;
  for (ConfigReader e : r.sections("base_faults")) {
    BaseFault f;
    e.getChoice("type", &f.type, {{"stuck", T::kStuck}, {"slip", T::kSlip}, {"lift", T::kLift},
                                   {"gyro_bias_step", T::kGyroBiasStep}, {"bump", T::kBump}});
    if (!e.has("type")) e.fail("type", "one of stuck, slip, lift, gyro_bias_step, bump", "nothing");
    f.start_s = e.nonNegative("start_s", f.start_s);
    if (f.type != T::kGyroBiasStep) f.duration_s = e.positive("duration_s", f.duration_s);
    if (f.type == T::kSlip) f.factor = e.inRange("factor", f.factor, 0.0, 100.0);
    if (f.type == T::kLift) {
      ConfigReader c = e.section("carry");
      f.dx_m = c.number("dx_m", 0.0);
      f.dy_m = c.number("dy_m", 0.0);
      f.dyaw_rad = c.degrees("dyaw_deg", 0.0);
      c.finish();
      f.cover_camera = e.boolean("cover_camera", f.cover_camera);
    }
    if (f.type == T::kGyroBiasStep) f.bias_radps = e.number("bias_radps", f.bias_radps);
    if (f.type == T::kBump) f.rate_radps = e.number("rate_radps", f.rate_radps);
    e.finish();
    for (const BaseFault& o : sc->base_faults) {
      const bool exclusive = [](T t) { return t == T::kStuck || t == T::kSlip || t == T::kLift; }(f.type);
      const bool other_exclusive = o.type == T::kStuck || o.type == T::kSlip || o.type == T::kLift;
      if (exclusive && other_exclusive && f.start_s < o.start_s + o.duration_s &&
          o.start_s < f.start_s + f.duration_s) {
        e.fail("start_s", "a window that does not overlap another stuck / slip / lift fault",
               "an overlap with the " + std::string(toString(o.type)) + " fault at " + std::to_string(o.start_s) + " s");
      }
    }
    sc->base_faults.push_back(f);
  }
  std::stable_sort(sc->base_faults.begin(), sc->base_faults.end(),
                   [](const BaseFault& a, const BaseFault& b) { return a.start_s < b.start_s; });
}

const char kSegmentExpected[] =
    "a segment map such as {forward: 1.0 m}, {turn: 90 deg}, "
    "{arc: {radius_m: 1, angle_deg: 90}}, {wait: 2 s} or {goto: [x, y]}";

DriveSegment parseSegment(ConfigReader& r) {
  DriveSegment s;
  int kinds = 0;
  if (r.has("forward")) {
    ++kinds;
    s.type = DriveSegment::Type::kForward;
    s.distance_m = quantity(r, "forward", "a distance", kLength);
  }
  if (r.has("turn")) {
    ++kinds;
    s.type = DriveSegment::Type::kTurn;
    s.angle_rad = quantity(r, "turn", "an angle", kAngle);
    if (r.has("speed_radps")) s.speed = r.positive("speed_radps");
  }
  if (r.has("arc")) {
    ++kinds;
    s.type = DriveSegment::Type::kArc;
    ConfigReader a = r.section("arc");
    s.radius_m = a.positive("radius_m");
    s.angle_rad = a.degrees("angle_deg", 0.0);
    if (s.angle_rad == 0.0) a.fail("angle_deg", "a non-zero angle in degrees");
    a.finish();
  }
  if (r.has("wait")) {
    ++kinds;
    s.type = DriveSegment::Type::kWait;
    s.duration_s = quantity(r, "wait", "a duration", kTime);
    if (s.duration_s < 0) r.fail("wait", "a duration >= 0");
  }
  if (r.has("goto")) {
    ++kinds;
    s.type = DriveSegment::Type::kGoto;
    s.goal_m = r.vec2("goto");
  }
  if (kinds != 1) {
    r.fail("", "exactly one of forward, turn, arc, wait, goto", r.describe(""));
  }
  if (s.type != DriveSegment::Type::kTurn && s.type != DriveSegment::Type::kWait) {
    if (r.has("speed_mps")) s.speed = r.positive("speed_mps");
  }
  r.finish();
  return s;
}

}  // namespace

ColourSensorConfig ColourSensorConfig::fromPreset(const std::string& name) {
  ColourSensorConfig c;
  if (name == "ideal") return c;
  if (name != "realistic") {
    throw std::invalid_argument("colour_sensor.preset: expected one of ideal, realistic, got '" + name + "'");
  }
  // Kinect v1 (see the README, "Sensor models"): the factory registration off
  // by a few mm and a few tenths of a degree (1-3 px), the colour stream not
  // synchronised with the depth (up to half a frame), a rolling-shutter CMOS
  // read out over most of the frame, auto exposure and auto white balance on.
  c.preset = name;
  c.misregistration_xyz_m = Eigen::Vector3d(0.004, -0.002, 0.0);
  c.misregistration_rpy_rad = Eigen::Vector3d(0.15, -0.1, 0.2) * (M_PI / 180.0);
  c.time_offset_s = 0.012;
  c.rolling_shutter_s = 0.02;
  c.auto_exposure = true;
  c.ae_target = 0.45;
  c.ae_time_constant_s = 0.5;
  c.ae_gain_min = 0.25;
  c.ae_gain_max = 4.0;
  c.white_balance_drift_per_sqrt_s = 0.01;
  c.white_balance_max_deviation = 0.1;
  return c;
}

void ColourSensorConfig::validate() const {
  auto bad = [](const std::string& what) { throw std::invalid_argument("colour_sensor." + what); };
  if (preset != "ideal" && preset != "realistic") bad("preset: expected one of ideal, realistic");
  for (int i = 0; i < 3; ++i) {
    if (!(std::abs(misregistration_xyz_m[i]) <= kMaxMisregistrationM)) {
      bad("misregistration_xyz_m: expected offsets within +-0.05 m");
    }
    if (!(std::abs(misregistration_rpy_rad[i]) <= kMaxMisregistrationDeg * M_PI / 180.0 + 1e-12)) {
      bad("misregistration_rpy_deg: expected angles within +-5 deg");
    }
  }
  if (!(std::abs(time_offset_s) <= 0.1)) bad("time_offset_s: expected a number in [-0.1, 0.1]");
  if (!(rolling_shutter_s >= 0.0 && rolling_shutter_s <= 0.1)) {
    bad("rolling_shutter_s: expected a number in [0, 0.1]");
  }
  if (!(ae_target >= 0.05 && ae_target <= 0.95)) bad("ae_target: expected a number in [0.05, 0.95]");
  if (!(ae_time_constant_s > 0.0)) bad("ae_time_constant_s: expected a positive number");
  if (!(ae_gain_min > 0.0)) bad("ae_gain_min: expected a positive number");
  if (!(ae_gain_max >= ae_gain_min)) bad("ae_gain_max: expected ae_gain_min <= ae_gain_max");
  if (!(white_balance_drift_per_sqrt_s >= 0.0)) bad("white_balance_drift_per_sqrt_s: expected a number >= 0");
  if (!(white_balance_max_deviation >= 0.0 && white_balance_max_deviation <= 0.5)) {
    bad("white_balance_max_deviation: expected a number in [0, 0.5]");
  }
}

std::string defaultConfigDir() {
  const char* env = std::getenv("GROUNDFUSION_CONFIG_DIR");
  if (env && *env) return env;
  return GF_SIM_CONFIG_DIR;
}

Scenario loadScenario(const std::string& path) {
  ConfigReader r = ConfigReader::fromFile(path);
  Scenario sc;
  sc.file = path;
  sc.name = r.string("name");
  sc.description = r.string("description", "");

  // World: absolute, beside the scenario, ../worlds/, the shipped config/worlds/.
  const std::string world = r.string("world");
  const std::string dir = dirName(path);
  std::vector<std::string> candidates;
  if (!world.empty() && world[0] == '/') {
    candidates = {world};
  } else {
    candidates = {dir + "/../worlds/" + world, dir + "/" + world,
                  defaultConfigDir() + "/worlds/" + world};
  }
  // A world may be named without its extension (`world: small_office`).
  const bool has_ext = world.size() > 5 && world.compare(world.size() - 5, 5, ".yaml") == 0;
  if (!world.empty() && !has_ext) {
    const size_t n = candidates.size();
    for (size_t i = 0; i < n; ++i) candidates.push_back(candidates[i] + ".yaml");
  }
  for (const auto& c : candidates) {
    if (isFile(c) && !sameFile(c, path)) {
      sc.world_path = c;
      break;
    }
  }
  if (sc.world_path.empty()) {
    std::string tried;
    for (const auto& c : candidates) tried += (tried.empty() ? "" : ", ") + c;
    r.fail("world", "an existing world file (tried " + tried + ")", "'" + world + "'");
  }
  sc.world = loadWorld(sc.world_path);

  if (r.has("seed")) {
    const std::string s = r.scalar("seed", "a non-negative integer");
    char* end = nullptr;
    const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
    if (s.empty() || s[0] == '-' || *end != '\0') {
      r.fail("seed", "a non-negative integer", r.describe("seed"));
    }
    sc.seed = v;
  } else {
    r.skip("seed");
  }
  sc.duration_s = r.nonNegative("duration_s", 0.0);
  sc.settle_s = r.nonNegative("settle_s", sc.settle_s);
  sc.difficulties = r.strings("difficulties");

  {  // colour sensor (first: its preset sets the camera's motion blur default)
    ConfigReader s = r.section("colour_sensor");
    const std::string preset = s.oneOf("preset", "ideal", {"ideal", "realistic"});
    ColourSensorConfig& cs = sc.colour_sensor;
    cs = ColourSensorConfig::fromPreset(preset);
    if (preset == "realistic") {
      sc.camera.motion_blur = true;
      sc.camera.exposure_s = 0.02;
    }
    cs.misregistration_xyz_m = s.vec3("misregistration_xyz_m", cs.misregistration_xyz_m);
    for (int i = 0; i < 3; ++i) {
      if (std::abs(cs.misregistration_xyz_m[i]) > kMaxMisregistrationM) {
        s.fail("misregistration_xyz_m",
               "offsets within +-0.05 m (a registration error, not another camera)",
               s.describe("misregistration_xyz_m"));
      }
    }
    if (s.has("misregistration_rpy_deg")) {  // (the preset's value unchanged when absent)
      cs.misregistration_rpy_rad = s.vec3("misregistration_rpy_deg") * M_PI / 180.0;
    }
    for (int i = 0; i < 3; ++i) {
      if (std::abs(cs.misregistration_rpy_rad[i]) > kMaxMisregistrationDeg * M_PI / 180.0 + 1e-12) {
        s.fail("misregistration_rpy_deg", "angles within +-5 deg (a registration error)",
               s.describe("misregistration_rpy_deg"));
      }
    }
    cs.time_offset_s = s.inRange("time_offset_s", cs.time_offset_s, -0.1, 0.1);
    cs.rolling_shutter_s = s.inRange("rolling_shutter_s", cs.rolling_shutter_s, 0.0, 0.1);
    cs.auto_exposure = s.boolean("auto_exposure", cs.auto_exposure);
    cs.ae_target = s.inRange("ae_target", cs.ae_target, 0.05, 0.95);
    cs.ae_time_constant_s = s.positive("ae_time_constant_s", cs.ae_time_constant_s);
    cs.ae_gain_min = s.positive("ae_gain_min", cs.ae_gain_min);
    cs.ae_gain_max = s.positive("ae_gain_max", cs.ae_gain_max);
    if (cs.ae_gain_min > cs.ae_gain_max) {
      s.fail(s.has("ae_gain_max") ? "ae_gain_max" : "ae_gain_min", "ae_gain_min <= ae_gain_max",
             "ae_gain_min " + num(cs.ae_gain_min) + " > ae_gain_max " + num(cs.ae_gain_max));
    }
    cs.white_balance_drift_per_sqrt_s =
        s.nonNegative("white_balance_drift_per_sqrt_s", cs.white_balance_drift_per_sqrt_s);
    cs.white_balance_max_deviation =
        s.inRange("white_balance_max_deviation", cs.white_balance_max_deviation, 0.0, 0.5);
    s.finish();
  }

  {  // camera
    ConfigReader c = r.section("camera");
    CameraConfig& cam = sc.camera;
    cam.rate_hz = c.positive("rate_hz", cam.rate_hz);
    cam.intrinsics.width = c.integer("width", cam.intrinsics.width, 16, 4096);
    cam.intrinsics.height = c.integer("height", cam.intrinsics.height, 16, 4096);
    cam.intrinsics.fx = c.positive("fx", cam.intrinsics.fx);
    cam.intrinsics.fy = c.positive("fy", cam.intrinsics.fy);
    cam.intrinsics.cx = c.number("cx", (cam.intrinsics.width - 1) / 2.0);
    cam.intrinsics.cy = c.number("cy", (cam.intrinsics.height - 1) / 2.0);
    {
      ConfigReader m = c.section("mount");
      cam.mount_xyz_m = m.vec3("xyz_m", cam.mount_xyz_m);
      cam.mount_rpy_rad = m.vec3("rpy_deg", cam.mount_rpy_rad * 180.0 / M_PI) * M_PI / 180.0;
      m.finish();
      if (cam.mount_xyz_m.z() <= 0.0) {
        m.fail("xyz_m", "a camera above the floor (z > 0)");
      }
    }
    {
      ConfigReader m = c.section("mount_error");
      cam.mount_error_xyz_m = m.vec3("xyz_m", cam.mount_error_xyz_m);
      cam.mount_error_rpy_rad = m.vec3("rpy_deg", cam.mount_error_rpy_rad) * M_PI / 180.0;
      m.finish();
    }
    cam.exposure_s = c.inRange("exposure_s", cam.exposure_s, 0.0, 0.2);
    cam.motion_blur = c.boolean("motion_blur", cam.motion_blur);
    cam.motion_blur_samples = c.integer("motion_blur_samples", cam.motion_blur_samples, 2, 64);
    if (c.has("distortion")) {
      ConfigReader d = c.section("distortion");
      cam.distortion.model = d.oneOf("model", "plumb_bob", {"plumb_bob", "rational_polynomial"});
      cam.distortion.coefficients = d.numbers("coefficients", cam.distortion.model == "plumb_bob" ? 5 : 8);
      d.finish();
      try {
        cam.distortion.validate();
      } catch (const std::exception& e) {
        d.fail("coefficients", "a valid lens distortion", e.what());
      }
    }
    c.finish();
    try {
      cam.intrinsics.validate();
    } catch (const std::exception& e) {
      c.fail("", "valid intrinsics", e.what());
    }
  }

  {  // depth noise
    ConfigReader d = r.section("depth_noise");
    DepthNoiseConfig& n = sc.depth_noise;
    n.enabled = d.boolean("enabled", n.enabled);
    n.min_range_m = d.nonNegative("min_range_m", n.min_range_m);
    n.max_range_m = d.positive("max_range_m", n.max_range_m);
    if (n.max_range_m <= n.min_range_m) {
      d.fail("max_range_m", "max_range_m > min_range_m");
    }
    n.sigma_a_m = d.nonNegative("sigma_a_m", n.sigma_a_m);
    n.sigma_b_per_m = d.nonNegative("sigma_b_per_m", n.sigma_b_per_m);
    n.sigma_z0_m = d.nonNegative("sigma_z0_m", n.sigma_z0_m);
    n.angle_term = d.boolean("angle_term", n.angle_term);
    n.quantization = d.boolean("quantization", n.quantization);
    n.baseline_m = d.positive("baseline_m", n.baseline_m);
    n.disparity_focal_px = d.positive("disparity_focal_px", n.disparity_focal_px);
    n.disparity_subpixel = d.integer("disparity_subpixel", n.disparity_subpixel, 1, 1024);
    n.projector_shadow = d.boolean("projector_shadow", n.projector_shadow);
    n.edge_jump_m = d.nonNegative("edge_jump_m", n.edge_jump_m);
    n.edge_jump_per_m = d.nonNegative("edge_jump_per_m", n.edge_jump_per_m);
    n.edge_dropout_prob = d.inRange("edge_dropout_prob", n.edge_dropout_prob, 0.0, 1.0);
    n.grazing_start_deg = d.inRange("grazing_start_deg", n.grazing_start_deg, 0.0, 90.0);
    n.grazing_max_deg = d.inRange("grazing_max_deg", n.grazing_max_deg, 0.0, 90.0);
    if (n.grazing_max_deg < n.grazing_start_deg) {
      d.fail("grazing_max_deg", "grazing_max_deg >= grazing_start_deg");
    }
    n.random_dropout_prob = d.inRange("random_dropout_prob", n.random_dropout_prob, 0.0, 1.0);
    d.finish();
  }

  {  // colour noise
    ConfigReader c = r.section("color_noise");
    ColorNoiseConfig& n = sc.color_noise;
    n.enabled = c.boolean("enabled", n.enabled);
    n.sigma_const = c.inRange("sigma_const", n.sigma_const, 0.0, 0.5);
    n.sigma_shot = c.inRange("sigma_shot", n.sigma_shot, 0.0, 0.5);
    n.gain = c.positive("gain", n.gain);
    c.finish();
  }

  {  // robot
    ConfigReader b = r.section("robot");
    RobotConfig& rb = sc.robot;
    {
      ConfigReader s = b.section("start");
      rb.start_x_m = s.number("x_m", rb.start_x_m);
      rb.start_y_m = s.number("y_m", rb.start_y_m);
      rb.start_yaw_rad = s.degrees("yaw_deg", rb.start_yaw_rad);
      s.finish();
    }
    rb.max_v_mps = b.positive("max_v_mps", rb.max_v_mps);
    rb.max_w_radps = b.positive("max_w_radps", rb.max_w_radps);
    rb.max_accel_mps2 = b.positive("max_accel_mps2", rb.max_accel_mps2);
    rb.max_alpha_radps2 = b.positive("max_alpha_radps2", rb.max_alpha_radps2);
    rb.radius_m = b.positive("radius_m", rb.radius_m);
    rb.height_m = b.positive("height_m", rb.height_m);
    rb.physics_rate_hz = b.inRange("physics_rate_hz", rb.physics_rate_hz, 10.0, 10000.0);
    b.finish();
  }

  {  // odometry
    ConfigReader o = r.section("odometry");
    OdometryConfig& od = sc.odometry;
    od.rate_hz = o.positive("rate_hz", od.rate_hz);
    if (od.rate_hz > sc.robot.physics_rate_hz) {
      o.fail("rate_hz", "a rate <= robot.physics_rate_hz");
    }
    od.wheel_separation_m = o.positive("wheel_separation_m", od.wheel_separation_m);
    od.left_scale_error = o.inRange("left_scale_error", od.left_scale_error, -0.5, 0.5);
    od.right_scale_error = o.inRange("right_scale_error", od.right_scale_error, -0.5, 0.5);
    od.slip_sigma_sqrt_m = o.nonNegative("slip_sigma_sqrt_m", od.slip_sigma_sqrt_m);
    od.heading_source = o.oneOf("heading_source", od.heading_source, {"gyro", "encoders"});
    od.gyro_scale_error = o.inRange("gyro_scale_error", od.gyro_scale_error, -0.5, 0.5);
    od.gyro_bias_radps = o.number("gyro_bias_radps", od.gyro_bias_radps);
    od.gyro_bias_walk_radps_sqrt_s = o.nonNegative("gyro_bias_walk_radps_sqrt_s",
                                                   od.gyro_bias_walk_radps_sqrt_s);
    od.gyro_noise_radps_sqrt_hz = o.nonNegative("gyro_noise_radps_sqrt_hz",
                                                od.gyro_noise_radps_sqrt_hz);
    o.finish();
  }
  if (sc.camera.rate_hz > sc.robot.physics_rate_hz) {
    r.section("camera").fail("rate_hz", "a rate <= robot.physics_rate_hz");
  }

  {  // drive
    ConfigReader d = r.section("drive");
    DriveConfig& dr = sc.drive;
    dr.feedback = d.oneOf("feedback", dr.feedback, {"odometry", "ground_truth"});
    dr.linear_speed_mps = d.positive("linear_speed_mps", dr.linear_speed_mps);
    dr.angular_speed_radps = d.positive("angular_speed_radps", dr.angular_speed_radps);
    dr.repeat = d.integer("repeat", dr.repeat, 1, 1000);
    dr.position_tolerance_m = d.positive("position_tolerance_m", dr.position_tolerance_m);
    dr.angle_tolerance_rad = d.positive("angle_tolerance_deg", dr.angle_tolerance_rad * 180 / M_PI) *
                             M_PI / 180.0;
    std::vector<ConfigReader> segs = d.sections("segments", kSegmentExpected);
    for (ConfigReader& seg : segs) dr.segments.push_back(parseSegment(seg));
    for (const Eigen::Vector2d& p : d.points2("waypoints")) {
      DriveSegment s;
      s.type = DriveSegment::Type::kGoto;
      s.goal_m = p;
      dr.segments.push_back(s);
    }
    // Only the listed segments carry a speed (the waypoints' is 0).
    for (size_t i = 0; i < segs.size(); ++i) {
      const DriveSegment& s = dr.segments[i];
      const bool turn = s.type == DriveSegment::Type::kTurn;
      const double limit = turn ? sc.robot.max_w_radps : sc.robot.max_v_mps;
      if (s.speed > limit) {
        segs[i].fail(turn ? "speed_radps" : "speed_mps",
                     "a speed within the robot's limit (" + std::to_string(limit) + ")",
                     std::to_string(s.speed));
      }
    }
    if (dr.linear_speed_mps > sc.robot.max_v_mps) {
      d.fail("linear_speed_mps", "a speed <= robot.max_v_mps");
    }
    if (dr.angular_speed_radps > sc.robot.max_w_radps) {
      d.fail("angular_speed_radps", "a rate <= robot.max_w_radps");
    }
    d.finish();
  }

  {  // frame drops
    ConfigReader d = r.section("frame_drops");
    DropConfig& dc = sc.drops;
    dc.probability = d.inRange("probability", dc.probability, 0.0, 1.0);
    dc.run_start_probability = d.inRange("run_start_probability", dc.run_start_probability, 0.0, 1.0);
    dc.run_length = d.integer("run_length", dc.run_length, 1, 100000);
    for (ConfigReader rr : d.sections("runs")) {
      DropRun run;
      run.start_s = rr.nonNegative("start_s", 0.0);
      run.frames = rr.integer("frames", run.frames, 1, 1000000);
      rr.finish();
      dc.runs.push_back(run);
    }
    d.finish();
  }

  {  // pedestrians
    ConfigReader p = r.section("pedestrians");
    sc.world_pedestrians = p.boolean("use_world", true);
    for (ConfigReader e : p.sections("extra")) {
      Pedestrian ped = parsePedestrian(e);
      if (!ped.material.empty() && !sc.world.materials.count(ped.material)) {
        e.fail("material", "a material of the world", "unknown material '" + ped.material + "'");
      }
      sc.pedestrians.push_back(ped);
    }
    p.finish();
  }
  parseBaseFaults(r, &sc);
  r.finish();
  if (sc.duration_s <= 0.0 && sc.drive.segments.empty()) {
    r.fail("duration_s", "a positive duration when there is no drive script");
  }
  return sc;
}

namespace {

std::string vec(const Eigen::Vector3d& v, double scale = 1.0) {
  return "[" + num(v.x() * scale) + ", " + num(v.y() * scale) + ", " + num(v.z() * scale) + "]";
}
std::string b(bool v) { return v ? "true" : "false"; }
std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

}  // namespace

const char* toString(BaseFault::Type type) {
  switch (type) {
    case BaseFault::Type::kStuck:
      return "stuck";
    case BaseFault::Type::kSlip:
      return "slip";
    case BaseFault::Type::kLift:
      return "lift";
    case BaseFault::Type::kGyroBiasStep:
      return "gyro_bias_step";
    case BaseFault::Type::kBump:
      return "bump";
  }
  return "unknown";
}

std::string scenarioToYaml(const Scenario& sc, const std::string& world_file) {
  const double d = 180.0 / M_PI;
  std::ostringstream o;
  o << "# Effective scenario (all defaults filled in), written by groundfusion_sim.\n";
  o << "name: " << quoted(sc.name) << "\n";
  o << "description: " << quoted(sc.description) << "\n";
  o << "world: " << quoted(world_file) << "\n";
  o << "seed: " << sc.seed << "\n";
  o << "duration_s: " << num(sc.duration_s) << "\n";
  o << "settle_s: " << num(sc.settle_s) << "\n";
  o << "difficulties: [";
  for (size_t i = 0; i < sc.difficulties.size(); ++i) o << (i ? ", " : "") << quoted(sc.difficulties[i]);
  o << "]\n";
  const CameraConfig& c = sc.camera;
  o << "camera:\n  rate_hz: " << num(c.rate_hz) << "\n  width: " << c.intrinsics.width
    << "\n  height: " << c.intrinsics.height << "\n  fx: " << num(c.intrinsics.fx)
    << "\n  fy: " << num(c.intrinsics.fy) << "\n  cx: " << num(c.intrinsics.cx)
    << "\n  cy: " << num(c.intrinsics.cy) << "\n  mount: {xyz_m: " << vec(c.mount_xyz_m)
    << ", rpy_deg: " << vec(c.mount_rpy_rad, d) << "}\n  mount_error: {xyz_m: "
    << vec(c.mount_error_xyz_m) << ", rpy_deg: " << vec(c.mount_error_rpy_rad, d) << "}\n"
    << "  exposure_s: " << num(c.exposure_s) << "\n  motion_blur: " << b(c.motion_blur)
    << "\n  motion_blur_samples: " << c.motion_blur_samples << "\n";
  if (!c.distortion.isZero()) {
    o << "  distortion: {model: " << c.distortion.model << ", coefficients: [";
    for (size_t i = 0; i < c.distortion.coefficients.size(); ++i) {
      o << (i ? ", " : "") << num(c.distortion.coefficients[i]);
    }
    o << "]}\n";
  }
  const DepthNoiseConfig& n = sc.depth_noise;
  o << "depth_noise:\n  enabled: " << b(n.enabled) << "\n  min_range_m: " << num(n.min_range_m)
    << "\n  max_range_m: " << num(n.max_range_m) << "\n  sigma_a_m: " << num(n.sigma_a_m)
    << "\n  sigma_b_per_m: " << num(n.sigma_b_per_m) << "\n  sigma_z0_m: " << num(n.sigma_z0_m)
    << "\n  angle_term: " << b(n.angle_term) << "\n  quantization: " << b(n.quantization)
    << "\n  baseline_m: " << num(n.baseline_m) << "\n  disparity_focal_px: "
    << num(n.disparity_focal_px) << "\n  disparity_subpixel: " << n.disparity_subpixel
    << "\n  projector_shadow: " << b(n.projector_shadow) << "\n  edge_jump_m: "
    << num(n.edge_jump_m) << "\n  edge_jump_per_m: " << num(n.edge_jump_per_m)
    << "\n  edge_dropout_prob: " << num(n.edge_dropout_prob) << "\n  grazing_start_deg: "
    << num(n.grazing_start_deg) << "\n  grazing_max_deg: " << num(n.grazing_max_deg)
    << "\n  random_dropout_prob: " << num(n.random_dropout_prob) << "\n";
  const ColorNoiseConfig& cn = sc.color_noise;
  o << "color_noise:\n  enabled: " << b(cn.enabled) << "\n  sigma_const: " << num(cn.sigma_const)
    << "\n  sigma_shot: " << num(cn.sigma_shot) << "\n  gain: " << num(cn.gain) << "\n";
  const ColourSensorConfig& cs = sc.colour_sensor;
  o << "colour_sensor:\n  preset: " << cs.preset << "\n  misregistration_xyz_m: "
    << vec(cs.misregistration_xyz_m) << "\n  misregistration_rpy_deg: "
    << vec(cs.misregistration_rpy_rad, d) << "\n  time_offset_s: " << num(cs.time_offset_s)
    << "\n  rolling_shutter_s: " << num(cs.rolling_shutter_s) << "\n  auto_exposure: "
    << b(cs.auto_exposure) << "\n  ae_target: " << num(cs.ae_target)
    << "\n  ae_time_constant_s: " << num(cs.ae_time_constant_s) << "\n  ae_gain_min: "
    << num(cs.ae_gain_min) << "\n  ae_gain_max: " << num(cs.ae_gain_max)
    << "\n  white_balance_drift_per_sqrt_s: " << num(cs.white_balance_drift_per_sqrt_s)
    << "\n  white_balance_max_deviation: " << num(cs.white_balance_max_deviation) << "\n";
  const RobotConfig& r = sc.robot;
  o << "robot:\n  start: {x_m: " << num(r.start_x_m) << ", y_m: " << num(r.start_y_m)
    << ", yaw_deg: " << num(r.start_yaw_rad * d) << "}\n  max_v_mps: " << num(r.max_v_mps)
    << "\n  max_w_radps: " << num(r.max_w_radps) << "\n  max_accel_mps2: "
    << num(r.max_accel_mps2) << "\n  max_alpha_radps2: " << num(r.max_alpha_radps2)
    << "\n  radius_m: " << num(r.radius_m) << "\n  height_m: " << num(r.height_m)
    << "\n  physics_rate_hz: " << num(r.physics_rate_hz) << "\n";
  const OdometryConfig& od = sc.odometry;
  o << "odometry:\n  rate_hz: " << num(od.rate_hz) << "\n  wheel_separation_m: "
    << num(od.wheel_separation_m) << "\n  left_scale_error: " << num(od.left_scale_error)
    << "\n  right_scale_error: " << num(od.right_scale_error) << "\n  slip_sigma_sqrt_m: "
    << num(od.slip_sigma_sqrt_m) << "\n  heading_source: " << od.heading_source
    << "\n  gyro_scale_error: " << num(od.gyro_scale_error) << "\n  gyro_bias_radps: "
    << num(od.gyro_bias_radps) << "\n  gyro_bias_walk_radps_sqrt_s: "
    << num(od.gyro_bias_walk_radps_sqrt_s) << "\n  gyro_noise_radps_sqrt_hz: "
    << num(od.gyro_noise_radps_sqrt_hz) << "\n";
  const DriveConfig& dr = sc.drive;
  o << "drive:\n  feedback: " << dr.feedback << "\n  linear_speed_mps: "
    << num(dr.linear_speed_mps) << "\n  angular_speed_radps: " << num(dr.angular_speed_radps)
    << "\n  repeat: " << dr.repeat << "\n  position_tolerance_m: "
    << num(dr.position_tolerance_m) << "\n  angle_tolerance_deg: "
    << num(dr.angle_tolerance_rad * d) << "\n  segments:";
  if (dr.segments.empty()) o << " []";
  o << "\n";
  for (const DriveSegment& s : dr.segments) {
    switch (s.type) {
      case DriveSegment::Type::kForward:
        o << "    - {forward: " << num(s.distance_m);
        if (s.speed > 0) o << ", speed_mps: " << num(s.speed);
        break;
      case DriveSegment::Type::kTurn:
        o << "    - {turn: " << num(s.angle_rad) << " rad";
        if (s.speed > 0) o << ", speed_radps: " << num(s.speed);
        break;
      case DriveSegment::Type::kArc:
        o << "    - {arc: {radius_m: " << num(s.radius_m) << ", angle_deg: " << num(s.angle_rad * d)
          << "}";
        if (s.speed > 0) o << ", speed_mps: " << num(s.speed);
        break;
      case DriveSegment::Type::kWait:
        o << "    - {wait: " << num(s.duration_s);
        break;
      case DriveSegment::Type::kGoto:
        o << "    - {goto: [" << num(s.goal_m.x()) << ", " << num(s.goal_m.y()) << "]";
        if (s.speed > 0) o << ", speed_mps: " << num(s.speed);
        break;
    }
    o << "}\n";
  }
  const DropConfig& dc = sc.drops;
  o << "frame_drops:\n  probability: " << num(dc.probability) << "\n  run_start_probability: "
    << num(dc.run_start_probability) << "\n  run_length: " << dc.run_length << "\n  runs:";
  if (dc.runs.empty()) o << " []";
  o << "\n";
  for (const DropRun& run : dc.runs) {
    o << "    - {start_s: " << num(run.start_s) << ", frames: " << run.frames << "}\n";
  }
  o << "pedestrians:\n  use_world: " << b(sc.world_pedestrians) << "\n  extra:";
  if (sc.pedestrians.empty()) o << " []";
  o << "\n";
  for (const Pedestrian& p : sc.pedestrians) {
    o << "    - name: " << quoted(p.name) << "\n      path_m: [";
    for (size_t i = 0; i < p.path_m.size(); ++i) {
      o << (i ? ", " : "") << "[" << num(p.path_m[i].x()) << ", " << num(p.path_m[i].y()) << "]";
    }
    o << "]\n      speed_mps: " << num(p.speed_mps) << "\n      loop: " << b(p.loop) << "\n      once: " << b(p.once)
      << "\n      start_time_s: " << num(p.start_time_s) << "\n      height_m: "
      << num(p.height_m) << "\n      seed: " << p.seed << "\n";
    if (!p.material.empty()) o << "      material: " << quoted(p.material) << "\n";
  }
  o << "base_faults:";
  if (sc.base_faults.empty()) o << " []";
  o << "\n";
  for (const BaseFault& f : sc.base_faults) {
    using T = BaseFault::Type;
    o << "  - {type: " << toString(f.type) << ", start_s: " << num(f.start_s);
    if (f.type != T::kGyroBiasStep) o << ", duration_s: " << num(f.duration_s);
    if (f.type == T::kSlip) o << ", factor: " << num(f.factor);
    if (f.type == T::kLift) {
      o << ", carry: {dx_m: " << num(f.dx_m) << ", dy_m: " << num(f.dy_m) << ", dyaw_deg: " << num(f.dyaw_rad * d)
        << "}, cover_camera: " << b(f.cover_camera);
    }
    if (f.type == T::kGyroBiasStep) o << ", bias_radps: " << num(f.bias_radps);
    if (f.type == T::kBump) o << ", rate_radps: " << num(f.rate_radps);
    o << "}\n";
  }
  return o.str();
}

}  // namespace sim
}  // namespace groundfusion
