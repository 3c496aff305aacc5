// Writes a simulated run as a TUM RGB-D style dataset folder:
//
//   rgb/<t>.png, depth/<t>.png     colour (8-bit RGB) and depth (16-bit, metres * 5000)
//   rgb.txt, depth.txt             "timestamp filename" (non-dropped frames only)
//   groundtruth.txt                T_W_C of the camera optical frame at every camera
//                                  instant (incl. dropped frames), TUM "t tx ty tz qx qy qz qw"
//   groundtruth_base.txt           T_W_B of base_footprint at the odometry rate, TUM format
//   odometry.txt                   "t x y yaw" noisy odometry (odom frame) at 50 Hz
//   intrinsics.txt                 "width height fx fy cx cy depth_scale"
//   extrinsics.yaml                true T_B_C (incl. mount error) and nominal T_B_C
//   frames.txt                     dropped frames "index timestamp"
//   scenario.yaml, world.yaml      the effective scenario (loadable) and its world
//   world_points.ply               visible static surfaces, sampled (world_truth.h)
//   world_occupancy.bt             OctoMap of the occupied voxels of those surfaces
//
// The world frame W is the world file's frame (z up, floor at z = 0). Time
// starts at 0. Everything is written into OUT_DIR.tmp, which is renamed to
// OUT_DIR at the end, so an interrupted run leaves no partial dataset.
//
// The drive: when the scenario has a script, scriptedCommand() is applied at
// every odometry sample (50 Hz). The run lasts duration (option, else the
// scenario's duration_s, else until the script finishes plus settle_s).
#pragma once

#include <cstdint>
#include <string>

#include "groundfusion_sim/scenario.h"

namespace groundfusion {
namespace sim {

struct DatasetOptions {
  std::string out_dir;
  bool override_seed = false;
  std::uint64_t seed = 0;
  double duration_s = 0.0;            // > 0 overrides the scenario
  long max_frames = 0;                // > 0: stop after this many camera instants
  double occupancy_resolution_m = 0.05;
  double point_spacing_m = 0.01;
  bool world_truth = true;            // write world_points.ply / world_occupancy.bt
  bool progress = true;               // progress bar on stderr (only if a TTY)
  bool overwrite = false;             // replace an existing OUT_DIR
  double max_duration_s = 3600.0;     // safety cap when waiting for the script
};

struct DatasetSummary {
  long frames = 0;          // camera instants
  long dropped = 0;
  long odometry_samples = 0;
  double duration_s = 0.0;
  bool script_finished = true;
  size_t world_points = 0;
  size_t occupied_voxels = 0;
  double render_s = 0.0;    // wall time in renderFrame()
  double total_s = 0.0;
};

/// Runs the scenario and writes the dataset. Throws std::runtime_error naming
/// the path on I/O errors, or if OUT_DIR exists and overwrite is false.
DatasetSummary writeDataset(const Scenario& scenario, const std::string& scenario_path,
                            const DatasetOptions& options);

/// Writes `text` to `path` atomically (temp file in the same folder + rename).
void writeFileAtomic(const std::string& path, const std::string& text);

}  // namespace sim
}  // namespace groundfusion
