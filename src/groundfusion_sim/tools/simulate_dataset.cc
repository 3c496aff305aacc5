// simulate_dataset SCENARIO.yaml OUT_DIR [--seed N] [--duration S] [--frames N]
//                  [--occupancy-resolution M] [--point-spacing M] [--no-world-truth]
//                  [--overwrite] [--no-progress]
//
// Runs a groundfusion_sim scenario and writes a TUM-layout dataset to OUT_DIR
// (see groundfusion_sim/dataset_writer.h for the files). Exit status 0 on
// success, 1 on a bad scenario or I/O error, 2 on bad arguments.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "groundfusion_core/io/command_line.h"
#include "groundfusion_sim/dataset_writer.h"
#include "groundfusion_sim/scenario.h"

namespace {

constexpr char kUsage[] =
    "usage: simulate_dataset SCENARIO.yaml OUT_DIR [--seed N] [--duration S] [--frames N]\n"
    "                        [--occupancy-resolution M] [--point-spacing M]\n"
    "                        [--no-world-truth] [--overwrite] [--no-progress]\n";

int run(int argc, char** argv) {
  using namespace groundfusion::sim;
  DatasetOptions opt;
  std::vector<std::string> paths;
  groundfusion::CommandLine cli("simulate_dataset", kUsage);
  cli.count("--seed", &opt.seed)
      .positive("--duration", &opt.duration_s)
      .count("--frames", &opt.max_frames, 1)
      .positive("--occupancy-resolution", &opt.occupancy_resolution_m)
      .positive("--point-spacing", &opt.point_spacing_m)
      .flag("--no-world-truth", &opt.world_truth, false)
      .flag("--overwrite", &opt.overwrite)
      .flag("--no-progress", &opt.progress, false)
      .positionals(&paths, 2, 2, "SCENARIO.yaml and OUT_DIR");
  cli.parse(argc, argv);
  opt.override_seed = cli.given("--seed");
  const std::string& scenario_path = paths[0];
  opt.out_dir = paths[1];
  const Scenario sc = loadScenario(scenario_path);
  const DatasetSummary s = writeDataset(sc, scenario_path, opt);
  std::printf(
      "%s: %ld frames (%ld dropped), %ld odometry samples, %.2f s simulated%s\n"
      "world truth: %zu points, %zu occupied voxels\n"
      "wall time %.1f s (rendering %.1f s, %.1f ms/frame)\n",
      opt.out_dir.c_str(), s.frames, s.dropped, s.odometry_samples, s.duration_s,
      s.script_finished ? "" : " (drive script NOT finished)", s.world_points, s.occupied_voxels,
      s.total_s, s.render_s, 1000.0 * s.render_s / std::max(1L, s.frames - s.dropped));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return groundfusion::runTool("simulate_dataset", kUsage, [&] { return run(argc, argv); });
}
