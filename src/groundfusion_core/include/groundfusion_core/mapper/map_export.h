// Every output of a map, from a MapSnapshot, for the robot and the desk alike:
// the surfels as PLY, the OctoMap (.bt), the 2D occupancy grid (map_server's
// PGM + YAML), the camera trajectory (TUM) and any files the caller adds (a
// summary). Everything is in the snapshot's map frame, except the grid,
// which is projected from the voxels levelled on the fitted floor (a map
// tilted by a camera-mount error would otherwise lift the far floor into the
// obstacle band; a degree is 7 cm at 4 m).
// Pure functions on their arguments; thread-safe; the heavy ones (voxels,
// trees) take seconds of CPU on a large map, so run them off the tracking thread.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "groundfusion_core/mapper/map_snapshot.h"
#include "groundfusion_core/navmap/octomap_export.h"

namespace groundfusion {

struct MapExportConfig {
  /// The OctoMap of the surfels and the keyframes' free space. Its
  /// ray_step_px counts the keyframes' own pixels (half the camera's resolution).
  OctoMapConfig octomap = defaultOctoMap();
  OccupancyGridConfig grid;   // height band of the 2D grid, map frame (z up)
  bool write_ply = true;        // map.ply
  bool write_octomap = true;    // map.bt
  bool write_grid = true;       // map.pgm + map.yaml (only for a level map frame)
  bool write_trajectory = true; // trajectory.txt

  /// Throws std::invalid_argument naming the field.
  void validate() const;
  /// The mapper's OctoMap defaults: every second keyframe pixel casts a ray
  /// (every fourth camera pixel).
  static OctoMapConfig defaultOctoMap();
};

/// The floor of the snapshot's stable surfels in its map frame (fitMapFloor).
MapFloorFit fitFloor(const MapSnapshot& snapshot, double floor_z_m);

/// The maps a navigation stack reads, built in the floor-levelled map frame.
struct NavigationMaps {
  MapFloorFit floor;                      // the levelling fit (not ok: the map frame as it is)
  SE3 T_out_W;                            // the frame the voxels and the grid are in
  OctoMapStats stats;
  OccupancyGrid2D grid;
  std::unique_ptr<octomap::OcTree> tree;  // only when asked for (a display)
};
/// Voxels and grid (and, with_tree, the OctoMap) of the snapshot's surfels
/// and keyframes. Throws std::invalid_argument on a bad config.
NavigationMaps buildNavigationMaps(const MapSnapshot& snapshot, const MapExportConfig& config,
                                   bool with_tree);

/// The OctoMap of the snapshot in its map frame (not levelled).
std::unique_ptr<octomap::OcTree> buildMapOctoMap(const MapSnapshot& snapshot, const OctoMapConfig& config,
                                                 OctoMapStats* stats = nullptr);

/// The snapshot's surfels as PLY in the map frame: x y z nx ny nz red green
/// blue radius confidence.
std::string formatSurfelPly(const MapSnapshot& snapshot);

/// A file that saveMap writes beside the maps (a name without a folder).
struct ExtraFile {
  std::string name;
  std::string contents;
};

struct SaveResult {
  bool success = false;
  std::string message;             // what was written, or what went wrong
  std::vector<std::string> files;  // absolute paths written
};

/// Writes map.ply, map.bt, map.pgm + map.yaml and trajectory.txt (those that
/// `config` asks for; the grid only when the map frame is level) and the
/// extra files into `directory` (created if missing). All or nothing: the
/// files go to a temporary folder inside `directory` and are renamed into
/// place (each replacing its predecessor atomically) only when every one was
/// written; a failure (unwritable folder, disk full, a bad name, a file that
/// cannot be replaced) leaves the previous save's files as they were, and the
/// message names the path and the system error. A snapshot without surfels
/// writes nothing when a map file is asked for. Never throws.
SaveResult saveMap(const std::string& directory, const MapSnapshot& snapshot, const MapExportConfig& config,
                   const std::vector<ExtraFile>& extra = {});

}  // namespace groundfusion
