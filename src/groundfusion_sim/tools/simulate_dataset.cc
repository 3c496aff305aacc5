// simulate_dataset SCENARIO.yaml OUT_DIR [--seed N] [--duration S] [--frames N]
//                  [--occupancy-resolution M] [--point-spacing M] [--no-world-truth]
//                  [--overwrite] [--no-progress]
//
// Runs a groundfusion_sim scenario and writes a TUM-layout dataset to OUT_DIR
// (see groundfusion_sim/dataset_writer.h for the files). Exit status 0 on
// success, 1 on a bad scenario or I/O error, 2 on bad arguments.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "groundfusion_sim/config_error.h"
#include "groundfusion_sim/dataset_writer.h"
#include "groundfusion_sim/scenario.h"

namespace {

void usage(const char* msg) {
  if (msg) std::fprintf(stderr, "simulate_dataset: %s\n", msg);
  std::fprintf(stderr,
               "usage: simulate_dataset SCENARIO.yaml OUT_DIR [--seed N] [--duration S] [--frames N]\n"
               "                        [--occupancy-resolution M] [--point-spacing M]\n"
               "                        [--no-world-truth] [--overwrite] [--no-progress]\n");
}

bool parseNumber(const char* s, double* v) {
  char* end = nullptr;
  *v = std::strtod(s, &end);
  return end != s && *end == '\0';
}

}  // namespace

int main(int argc, char** argv) {
  using namespace groundfusion::sim;
  std::string scenario_path, out_dir;
  DatasetOptions opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](double* v) {
      if (i + 1 >= argc || !parseNumber(argv[i + 1], v)) {
        usage((a + " needs a number").c_str());
        std::exit(2);
      }
      ++i;
    };
    double v = 0.0;
    if (a == "--seed") {
      if (i + 1 >= argc) {
        usage("--seed needs a non-negative integer");
        return 2;
      }
      char* end = nullptr;
      const std::string s = argv[++i];
      opt.seed = std::strtoull(s.c_str(), &end, 10);
      if (s.empty() || s[0] == '-' || *end != '\0') {
        usage("--seed needs a non-negative integer");
        return 2;
      }
      opt.override_seed = true;
    } else if (a == "--duration") {
      value(&v);
      if (v <= 0) return usage("--duration must be > 0"), 2;
      opt.duration_s = v;
    } else if (a == "--frames") {
      value(&v);
      if (v < 1 || v != static_cast<long>(v)) return usage("--frames must be a positive integer"), 2;
      opt.max_frames = static_cast<long>(v);
    } else if (a == "--occupancy-resolution") {
      value(&v);
      if (v <= 0) return usage("--occupancy-resolution must be > 0 (metres)"), 2;
      opt.occupancy_resolution_m = v;
    } else if (a == "--point-spacing") {
      value(&v);
      if (v <= 0) return usage("--point-spacing must be > 0 (metres)"), 2;
      opt.point_spacing_m = v;
    } else if (a == "--no-world-truth") {
      opt.world_truth = false;
    } else if (a == "--overwrite") {
      opt.overwrite = true;
    } else if (a == "--no-progress") {
      opt.progress = false;
    } else if (a == "-h" || a == "--help") {
      usage(nullptr);
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      usage(("unknown option " + a).c_str());
      return 2;
    } else if (scenario_path.empty()) {
      scenario_path = a;
    } else if (out_dir.empty()) {
      out_dir = a;
    } else {
      usage(("unexpected argument " + a).c_str());
      return 2;
    }
  }
  if (scenario_path.empty() || out_dir.empty()) {
    usage("SCENARIO.yaml and OUT_DIR are required");
    return 2;
  }
  opt.out_dir = out_dir;
  try {
    const Scenario sc = loadScenario(scenario_path);
    const DatasetSummary s = writeDataset(sc, scenario_path, opt);
    std::printf(
        "%s: %ld frames (%ld dropped), %ld odometry samples, %.2f s simulated%s\n"
        "world truth: %zu points, %zu occupied voxels\n"
        "wall time %.1f s (rendering %.1f s, %.1f ms/frame)\n",
        out_dir.c_str(), s.frames, s.dropped, s.odometry_samples, s.duration_s,
        s.script_finished ? "" : " (drive script NOT finished)", s.world_points,
        s.occupied_voxels, s.total_s, s.render_s,
        1000.0 * s.render_s / std::max(1L, s.frames - s.dropped));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "simulate_dataset: %s\n", e.what());
    return 1;
  }
  return 0;
}
