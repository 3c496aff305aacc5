// plan_pattern_scenario SCENARIO.yaml OUT.yaml --pattern 1|2 --area X0 Y0 X1 Y1
//                       [--start X Y YAW_DEG] [--seed N] [--camera-rate HZ]
//                       [--margin M] [--spot-spacing M] [--loop-length M]
//                       [--loop-width M] [--overlap F] [--linear-speed MPS]
//                       [--angular-speed RADPS] [--feedback odometry|ground_truth]
//                       [--plan-json FILE] [--grid-pgm FILE]
//
// The movement-pattern planner (groundfusion_core/motion/pattern_planner.h)
// over a world's free space, written as a scenario whose scripted drive is
// the plan: how the patterns study (bench/study/run_patterns.py) drives
// Pattern 1 and Pattern 2 over the same area of the same world.
//
// The free space: the area rectangle (world frame, axis-aligned, metres),
// rasterised at 5 cm; a cell is occupied when a static obstacle of the world
// (a solid whose height range meets the robot's, as the simulated base
// collides with) reaches into its square. Everything else of SCENARIO.yaml
// (odometry and sensor noise, pedestrians, faults) is kept; the drive is
// replaced by the plan (followed on the feedback of SCENARIO.yaml, or of
// --feedback), the start by --start
// (default: the scenario's), the seed by --seed and the camera rate by
// --camera-rate when given.
//
// --plan-json writes the plan's report, its waypoints and stops and the grid's
// geometry; --grid-pgm the planning grid (free 254, occupied 0; row 0 is the
// grid's last row, as map_server's images). Exit status 0 on a plan, 1 when
// the area cannot hold the pattern (the reason printed) or on a bad file,
// 2 on bad arguments.
#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "groundfusion_core/io/atomic_file.h"
#include "groundfusion_core/io/command_line.h"
#include "groundfusion_core/io/json_writer.h"
#include "groundfusion_core/motion/pattern_planner.h"
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/scene_mesh.h"

namespace {

namespace gf = groundfusion;
namespace gs = groundfusion::sim;

constexpr char kUsage[] =
    "usage: plan_pattern_scenario SCENARIO.yaml OUT.yaml --pattern 1|2 --area X0 Y0 X1 Y1\n"
    "                             [--start X Y YAW_DEG] [--seed N] [--camera-rate HZ]\n"
    "                             [--margin M] [--spot-spacing M] [--loop-length M]\n"
    "                             [--loop-width M] [--overlap F] [--linear-speed MPS]\n"
    "                             [--angular-speed RADPS] [--feedback odometry|ground_truth]\n"
    "                             [--plan-json FILE] [--grid-pgm FILE]\n";

constexpr double kResolution = 0.05;

/// The area's cells, occupied where an obstacle of `mesh` reaches into them.
gf::PlanningGrid worldGrid(const gs::SceneMesh& mesh, const Eigen::Vector4d& area, double robot_height_m) {
  gf::PlanningGrid g;
  g.resolution_m = kResolution;
  g.origin_x_m = area[0];
  g.origin_y_m = area[1];
  g.width = static_cast<int>(std::floor((area[2] - area[0]) / kResolution + 1e-9));
  g.height = static_cast<int>(std::floor((area[3] - area[1]) / kResolution + 1e-9));
  g.data.assign(static_cast<size_t>(g.width) * g.height, 0);
  // A solid reaches into a cell when it contains the cell's centre grown by
  // half the cell's diagonal (conservative: a thin wall between two centres
  // still marks them).
  const double grow = 0.5 * std::sqrt(2.0) * kResolution;
  for (const gs::Solid& s : mesh.solids) {
    if (!s.obstacle || s.zMax() <= 0.0 || s.zMin() >= robot_height_m) continue;
    const double z = 0.5 * (std::max(s.zMin(), 0.0) + std::min(s.zMax(), robot_height_m));
    for (int j = 0; j < g.height; ++j) {
      for (int i = 0; i < g.width; ++i) {
        const Eigen::Vector3d p(g.origin_x_m + (i + 0.5) * kResolution, g.origin_y_m + (j + 0.5) * kResolution, z);
        if (s.contains(p, -grow)) g.data[static_cast<size_t>(j) * g.width + i] = 100;
      }
    }
  }
  return g;
}

std::string pgmOf(const gf::PlanningGrid& g) {
  std::string out = "P5\n" + std::to_string(g.width) + " " + std::to_string(g.height) + "\n255\n";
  for (int j = g.height - 1; j >= 0; --j) {
    for (int i = 0; i < g.width; ++i) {
      out.push_back(static_cast<char>(g.data[static_cast<size_t>(j) * g.width + i] == 0 ? 254 : 0));
    }
  }
  return out;
}

std::string pointsJson(const std::vector<Eigen::Vector2d>& pts) {
  std::ostringstream o;
  o << "[";
  for (size_t k = 0; k < pts.size(); ++k) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%s[%.4f, %.4f]", k ? ", " : "", pts[k].x(), pts[k].y());
    o << buf;
  }
  o << "]";
  return o.str();
}

std::string planJson(const gf::PatternPlan& plan, int pattern, const Eigen::Vector4d& area,
                     const gf::PlanningGrid& grid, const gf::DrivePose2& start) {
  const gf::PatternPlanReport& r = plan.report;
  std::vector<Eigen::Vector2d> stops;
  for (const gf::PlannedStop& s : plan.stops) stops.push_back(s.position_m);
  gf::JsonObject j;
  j.add("pattern", pattern)
      .add("message", plan.message)
      .addRaw("area_m", "[" + std::to_string(area[0]) + ", " + std::to_string(area[1]) + ", " +
                            std::to_string(area[2]) + ", " + std::to_string(area[3]) + "]")
      .add("area_m2", (area[2] - area[0]) * (area[3] - area[1]))
      .addRaw("start", "[" + std::to_string(start.x) + ", " + std::to_string(start.y) + ", " +
                           std::to_string(start.yaw) + "]")
      .add("stops", r.stops)
      .add("unreachable", r.unreachable)
      .add("segments", static_cast<long long>(plan.segments.size()))
      .add("path_length_m", r.path_length_m)
      .add("turned_rad", r.turned_rad)
      .add("duration_s", r.duration_s)
      .add("min_clearance_m", r.min_clearance_m)
      .add("free_area_m2", r.free_area_m2)
      .add("eroded_area_m2", r.eroded_area_m2)
      .add("planned_coverage", r.coverage)
      .add("adjacent_pairs", r.adjacent_pairs)
      .add("overlap_min", r.overlap_min)
      .add("overlap_max", r.overlap_max)
      .add("grid_resolution_m", grid.resolution_m)
      .add("grid_width", grid.width)
      .add("grid_height", grid.height)
      .addRaw("grid_origin_m", "[" + std::to_string(grid.origin_x_m) + ", " + std::to_string(grid.origin_y_m) + "]")
      .addRaw("waypoints_m", pointsJson(plan.waypoints_m))
      .addRaw("stop_positions_m", pointsJson(stops));
  return j.str();
}

int run(int argc, char** argv) {
  std::vector<std::string> paths;
  int pattern = 0;
  Eigen::Vector4d area = Eigen::Vector4d::Constant(NAN);
  std::vector<double> start_xyyaw;
  std::uint64_t seed = 0;
  double camera_rate = 0.0;
  gf::PatternPlannerConfig pc;
  std::string plan_json, grid_pgm, feedback;
  gf::CommandLine cli("plan_pattern_scenario", kUsage);
  cli.integer("--pattern", &pattern, 1, 2)
      .option("--area", 4,
              [&](const std::vector<std::string>& v) {
                for (int k = 0; k < 4; ++k) area[k] = gf::CommandLine::parseNumber("--area", v[k]);
                if (!(area[2] > area[0] && area[3] > area[1])) {
                  throw std::invalid_argument("X1 > X0 and Y1 > Y0, got " + v[0] + " " + v[1] + " " + v[2] +
                                              " " + v[3]);
                }
              })
      .option("--start", 3,
              [&](const std::vector<std::string>& v) {
                start_xyyaw.clear();
                for (const std::string& s : v) start_xyyaw.push_back(gf::CommandLine::parseNumber("--start", s));
              })
      .count("--seed", &seed)
      .positive("--camera-rate", &camera_rate)
      .positive("--margin", &pc.safety_margin_m)
      .positive("--spot-spacing", &pc.spot_spacing_m)
      .positive("--loop-length", &pc.loop_length_m)
      .positive("--loop-width", &pc.loop_width_m)
      .nonNegative("--overlap", &pc.overlap)
      .positive("--linear-speed", &pc.linear_speed_mps)
      .positive("--angular-speed", &pc.angular_speed_radps)
      .option("--feedback",
              [&](const std::string& v) {
                if (v != "odometry" && v != "ground_truth") {
                  throw std::invalid_argument("odometry or ground_truth, got '" + v + "'");
                }
                feedback = v;
              })
      .string("--plan-json", &plan_json)
      .string("--grid-pgm", &grid_pgm)
      .positionals(&paths, 2, 2, "SCENARIO.yaml and OUT.yaml");
  cli.parse(argc, argv);
  if (pattern == 0) throw gf::UsageError("--pattern 1|2 is required");
  if (std::isnan(area[0])) throw gf::UsageError("--area X0 Y0 X1 Y1 is required");

  gs::Scenario sc = gs::loadScenario(paths[0]);
  gf::DrivePose2 start;
  start.x = start_xyyaw.empty() ? sc.robot.start_x_m : start_xyyaw[0];
  start.y = start_xyyaw.empty() ? sc.robot.start_y_m : start_xyyaw[1];
  start.yaw = start_xyyaw.empty() ? sc.robot.start_yaw_rad : start_xyyaw[2] * M_PI / 180.0;
  // The base's limits are the simulated base's.
  pc.base_max_v_mps = sc.robot.max_v_mps;
  pc.base_max_w_radps = sc.robot.max_w_radps;
  pc.base_max_accel_mps2 = sc.robot.max_accel_mps2;
  pc.base_max_alpha_radps2 = sc.robot.max_alpha_radps2;
  pc.base_radius_m = sc.robot.radius_m;
  pc.validate();

  const gs::SceneMesh mesh = gs::buildStaticScene(sc.world);
  const gf::PlanningGrid grid = worldGrid(mesh, area, sc.robot.height_m);
  const gf::PatternPlan plan =
      pattern == 1 ? gf::planPattern1(grid, start, pc) : gf::planPattern2(grid, start, pc);
  if (!grid_pgm.empty()) gf::writeFileAtomically(grid_pgm, pgmOf(grid));
  if (!plan_json.empty()) gf::writeFileAtomically(plan_json, planJson(plan, pattern, area, grid, start));
  if (!plan.ok) {
    std::fprintf(stderr, "plan_pattern_scenario: Pattern %d does not fit the area: %s\n", pattern,
                 plan.message.c_str());
    return 1;
  }

  sc.name += pattern == 1 ? "_pattern1" : "_pattern2";
  sc.description = "Pattern " + std::to_string(pattern) + " planned over [" + std::to_string(area[0]) + ", " +
                   std::to_string(area[1]) + "] - [" + std::to_string(area[2]) + ", " + std::to_string(area[3]) +
                   "] of " + sc.world.name + " (plan_pattern_scenario)";
  sc.robot.start_x_m = start.x;
  sc.robot.start_y_m = start.y;
  sc.robot.start_yaw_rad = start.yaw;
  sc.drive.segments = plan.segments;
  sc.drive.linear_speed_mps = pc.linear_speed_mps;
  sc.drive.angular_speed_radps = pc.angular_speed_radps;
  sc.drive.repeat = 1;
  if (!feedback.empty()) sc.drive.feedback = feedback;
  if (seed != 0 || cli.given("--seed")) sc.seed = seed;
  if (camera_rate > 0.0) sc.camera.rate_hz = camera_rate;
  sc.duration_s = 0.0;  // until the plan is driven
  gf::writeFileAtomically(paths[1], gs::scenarioToYaml(sc, sc.world_path));
  // Check that what was written reads back (the scenario's own validation).
  gs::loadScenario(paths[1]);
  std::printf("%s: Pattern %d, %s\n", paths[1].c_str(), pattern, plan.message.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return groundfusion::runTool("plan_pattern_scenario", kUsage, [&] { return run(argc, argv); });
}
