// octomap_benchmark [--scenario FILE] [--repeat N] [--max-keyframes N] [--output FILE.md|FILE.json]
//
// Times groundfusion::buildOctoMap (the SLAM nodelet's periodic OctoMap /
// occupancy-grid rebuild) on the keyframes of a scenario's scripted drive
// (default: office_loop): the simulator renders depth at the true camera pose
// whenever the camera has moved 0.2 m or turned 15 degrees since the last
// keyframe (the nodelet's keyframe rule), stored at half resolution as the
// nodelet stores it; the occupied input is every 4th pixel of those depth
// images back-projected (standing in for the stable surfels). The OctoMap
// configuration is the nodelet's default (5 cm, 4 m rays, every 4th full-
// resolution pixel). Prints the median / min wall time and CPU time of N
// builds and the leaf counts; with --output also writes them (atomically).
#include <sys/utsname.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <sstream>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/navmap/octomap_export.h"
#include "groundfusion_core/io/command_line.h"
#include "groundfusion_sim/dataset_writer.h"
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/simulator.h"

namespace {

double threadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

constexpr char kUsage[] =
    "usage: octomap_benchmark [--scenario FILE] [--repeat N] [--max-keyframes N] "
    "[--output FILE.md|.json]\n";

int run(int argc, char** argv) {
  using namespace groundfusion::sim;
  namespace gf = groundfusion;
  std::string scenario_path = defaultConfigDir() + "/scenarios/office_loop.yaml";
  std::vector<std::string> outputs;
  int repeat = 5, max_keyframes = 400;
  groundfusion::CommandLine cli("octomap_benchmark", kUsage);
  cli.string("--scenario", &scenario_path)
      .integer("--repeat", &repeat, 1, INT_MAX)
      .integer("--max-keyframes", &max_keyframes, 1, INT_MAX)
      .strings("--output", &outputs);
  cli.parse(argc, argv);
  Scenario sc = loadScenario(scenario_path);
  sc.drops = DropConfig();
  Simulator sim(sc);
  const gf::PinholeCamera cam = sim.camera();
  const double frame_dt = 1.0 / sc.camera.rate_hz;
  std::vector<gf::KeyframeDepth> keyframes;
  std::vector<Eigen::Vector3f> points_W;
  while (!sim.scriptFinished() && static_cast<int>(keyframes.size()) < max_keyframes &&
         sim.timeS() < 600.0) {
    const auto cmd = sim.scriptedCommand();
    sim.setVelocityCommand(cmd.first, cmd.second);
    sim.step(frame_dt);
    const gf::SE3 T_W_C = sim.groundTruthCameraPose();
    if (!keyframes.empty()) {
      const gf::SE3& last = keyframes.back().T_W_C;
      if (gf::translationDistance(last, T_W_C) < 0.2 && gf::rotationDistance(last, T_W_C) < 15.0 * M_PI / 180.0) {
        continue;
      }
    }
    const RenderedFrame f = sim.renderFrame();
    gf::KeyframeDepth kf;
    kf.T_W_C = T_W_C;
    kf.camera = cam.level(1);
    kf.depth_m = gf::downsampleDepth(f.depth_m);
    keyframes.push_back(kf);
    for (int v = 0; v < f.depth_m.rows; v += 4) {
      for (int u = 0; u < f.depth_m.cols; u += 4) {
        const float z = f.depth_m.at<float>(v, u);
        if (z > 0.f) points_W.push_back((T_W_C * cam.backProject(u, v, z)).cast<float>());
      }
    }
  }
  gf::OctoMapConfig config;
  config.ray_step_px = 2;  // the nodelet: octomap_ray_step_px 4 on half-resolution keyframes
  std::vector<double> wall, cpu;
  gf::OctoMapStats stats;
  for (int r = 0; r < repeat; ++r) {
    const double c0 = threadCpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    const auto tree = gf::buildOctoMap(points_W, keyframes, gf::SE3(), config, &stats);
    wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    cpu.push_back(threadCpuMs() - c0);
  }
  // The nodelet's periodic /map: the voxels and the grid, without the tree.
  std::vector<double> grid_wall;
  gf::OccupancyGrid2D grid;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    grid = gf::projectToGrid(gf::classifyVoxels(points_W, keyframes, gf::SE3(), config), gf::OccupancyGridConfig());
    grid_wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  const double grid_med = median(grid_wall);
  const double wall_med = median(wall), cpu_med = median(cpu);
  const double wall_min = *std::min_element(wall.begin(), wall.end());
  std::printf("octomap_benchmark: %s, %zu keyframes (%dx%d), %zu occupied points, %d builds\n", sc.name.c_str(),
              keyframes.size(), cam.level(1).width, cam.level(1).height, points_W.size(), repeat);
  std::printf("  build median %.1f ms (min %.1f), CPU %.1f ms; %zu rays, %zu occupied / %zu free leaves\n", wall_med,
              wall_min, cpu_med, stats.rays_cast, stats.occupied_leaves, stats.free_leaves);
  std::printf("  voxels + 2D grid without the tree (the periodic /map): median %.1f ms, grid %dx%d\n", grid_med,
              grid.width, grid.height);
  for (const std::string& output : outputs) {
    char date[64];
    const std::time_t now = std::time(nullptr);
    std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
    std::ostringstream o;
    const bool json = output.size() > 5 && output.substr(output.size() - 5) == ".json";
    if (json) {
      o << "{\n  \"benchmark\": \"octomap_build\",\n  \"scenario\": \"" << sc.name << "\",\n  \"keyframes\": "
        << keyframes.size() << ",\n  \"occupied_points\": " << points_W.size() << ",\n  \"builds\": " << repeat
        << ",\n  \"wall_ms_median\": " << wall_med << ",\n  \"wall_ms_min\": " << wall_min
        << ",\n  \"cpu_ms_median\": " << cpu_med << ",\n  \"grid_without_tree_ms_median\": " << grid_med
        << ",\n  \"rays_cast\": " << stats.rays_cast
        << ",\n  \"occupied_leaves\": " << stats.occupied_leaves << ",\n  \"free_leaves\": " << stats.free_leaves
        << ",\n  \"date\": \"" << date << "\"\n}\n";
    } else {
      o << "# OctoMap build benchmark\n\n"
        << "`octomap_benchmark` (groundfusion_sim): `buildOctoMap` as the SLAM nodelet runs it every "
        << "octomap_period_s (5 cm, 4 m rays, half-resolution keyframes every 0.2 m / 15 deg), on the "
        << "keyframes of " << sc.name << "'s scripted drive rendered at the true poses; single thread.\n\n"
        << "| scenario | keyframes | occupied points | builds | wall ms median (min) | CPU ms median | rays | "
           "occupied / free leaves |\n|---|---|---|---|---|---|---|---|\n"
        << "| " << sc.name << " | " << keyframes.size() << " | " << points_W.size() << " | " << repeat << " | "
        << std::fixed;
      o.precision(1);
      o << wall_med << " (" << wall_min << ") | " << cpu_med << " | " << stats.rays_cast << " | "
        << stats.occupied_leaves << " / " << stats.free_leaves << " |\n\n"
        << "The nodelet's periodic `/map` (classifyVoxels + projectToGrid, no tree): median " << grid_med
        << " ms. " << date << ".\n";
    }
    writeFileAtomic(output, o.str());
    std::printf("  wrote %s\n", output.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return groundfusion::runTool("octomap_benchmark", kUsage, [&] { return run(argc, argv); });
}
