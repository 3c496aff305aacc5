#include "groundfusion_core/mapper/map_export.h"

#include <stdlib.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <system_error>

#include "groundfusion_core/io/atomic_file.h"
#include "groundfusion_core/io/ply_writer.h"

namespace groundfusion {

namespace fs = std::filesystem;

OctoMapConfig MapExportConfig::defaultOctoMap() {
  OctoMapConfig c;
  c.ray_step_px = 2;
  return c;
}

void MapExportConfig::validate() const {
  octomap.validate();
  grid.validate();
}

MapFloorFit fitFloor(const MapSnapshot& s, double floor_z_m) {
  return fitMapFloor(s.surfels.positions_W, s.surfels.normals_W, s.T_map_W, floor_z_m);
}

NavigationMaps buildNavigationMaps(const MapSnapshot& s, const MapExportConfig& config, bool with_tree) {
  NavigationMaps out;
  out.floor = fitFloor(s, config.grid.floor_z_m);
  out.T_out_W = out.floor.ok ? out.floor.T_level_map * s.T_map_W : s.T_map_W;
  const VoxelOccupancy voxels =
      classifyVoxels(s.surfels.positions_W, s.keyframes, out.T_out_W, config.octomap, &out.stats);
  out.grid = projectToGrid(voxels, config.grid);
  if (with_tree) out.tree = buildOctoMap(voxels, config.octomap);
  return out;
}

std::unique_ptr<octomap::OcTree> buildMapOctoMap(const MapSnapshot& s, const OctoMapConfig& config,
                                                 OctoMapStats* stats) {
  return buildOctoMap(s.surfels.positions_W, s.keyframes, s.T_map_W, config, stats);
}

std::string formatSurfelPly(const MapSnapshot& s) {
  PlyCloud c;
  c.comment = "groundfusion surfels in the map frame";
  const Eigen::Matrix3f R = s.T_map_W.rotation().cast<float>();
  const Eigen::Vector3f t = s.T_map_W.translation().cast<float>();
  c.positions.reserve(s.surfels.size());
  c.normals.reserve(s.surfels.size());
  for (size_t i = 0; i < s.surfels.size(); ++i) {
    c.positions.push_back(R * s.surfels.positions_W[i] + t);
    c.normals.push_back(R * s.surfels.normals_W[i]);
  }
  c.colours = s.surfels.colours;
  c.scalars = {{"radius", s.surfels.radii_m}, {"confidence", s.surfels.confidences}};
  if (s.surfels.first_seen_s.size() == s.surfels.size() && s.surfels.size() > 0) {
    // Seconds since the map's first frame (a float holds that to the
    // millisecond for days, not a stamp since 1970).
    const double t0 = s.trajectory_map.empty()
                          ? *std::min_element(s.surfels.first_seen_s.begin(), s.surfels.first_seen_s.end())
                          : s.trajectory_map.front().t;
    std::vector<float> since(s.surfels.size());
    for (size_t i = 0; i < since.size(); ++i) since[i] = static_cast<float>(s.surfels.first_seen_s[i] - t0);
    c.scalars.push_back({"first_seen_s", since});
  }
  return formatPly(c);
}

namespace {

// The files of one save, written into `tmp`; returns the description of what was written.
std::string writeMapFiles(const fs::path& tmp, const MapSnapshot& s, const MapExportConfig& config,
                          const std::vector<ExtraFile>& extra, std::vector<std::string>* names) {
  std::ostringstream msg;
  msg << s.surfels.size() << " surfels";
  if (config.write_ply) {
    writeFileAtomically((tmp / "map.ply").string(), formatSurfelPly(s));
    names->push_back("map.ply");
  }
  if (config.write_octomap) {
    OctoMapStats stats;
    const std::unique_ptr<octomap::OcTree> tree = buildMapOctoMap(s, config.octomap, &stats);
    writeOctoMapBinary(*tree, (tmp / "map.bt").string());
    names->push_back("map.bt");
    msg << ", " << stats.occupied_leaves << " occupied / " << stats.free_leaves << " free OctoMap leaves at "
        << config.octomap.resolution_m << " m";
  }
  if (config.write_grid && s.map_frame_is_level) {
    const NavigationMaps nav = buildNavigationMaps(s, config, false);
    writeMapServerFiles(nav.grid, (tmp / "map").string());
    names->push_back("map.pgm");
    names->push_back("map.yaml");
    msg << ", grid " << nav.grid.width << "x" << nav.grid.height << " levelled on the floor: "
        << (nav.floor.ok ? "tilt " + std::to_string(nav.floor.tilt_deg) + " deg from " +
                               std::to_string(nav.floor.points) + " floor surfels"
                         : std::string("no (too little floor)"));
  } else if (config.write_grid) {
    msg << ", no grid (the map frame has no known up direction: no camera-to-base extrinsic)";
  }
  if (config.write_trajectory) {
    writeTrajectoryTum((tmp / "trajectory.txt").string(), s.trajectory_map,
                       "groundfusion camera poses T_map_C (map frame)");
    names->push_back("trajectory.txt");
    msg << ", " << s.trajectory_map.size() << " poses";
  }
  for (const ExtraFile& f : extra) {
    if (f.name.empty() || f.name.find('/') != std::string::npos || f.name[0] == '.') {
      throw std::invalid_argument("extra file name '" + f.name + "' must be a plain file name");
    }
    writeFileAtomically((tmp / f.name).string(), f.contents);
    names->push_back(f.name);
  }
  return msg.str();
}

}  // namespace

namespace {

constexpr char kPreviousFolder[] = ".previous";

// A file of a save moved into place, and where the file it replaced was kept.
struct PlacedFile {
  fs::path path;
  fs::path previous;  // empty: there was none
};

// Moves tmp/name to dir/name, replacing a previous file atomically; a hard
// link to the previous one is kept in tmp/.previous until the save succeeds.
PlacedFile placeFile(const fs::path& tmp, const fs::path& dir, const std::string& name) {
  PlacedFile p{dir / name, {}};
  const fs::file_status st = fs::symlink_status(p.path);
  if (fs::exists(st)) {
    if (!fs::is_regular_file(st)) {
      throw std::runtime_error(p.path.string() + " exists and is not a regular file; nothing was replaced");
    }
    p.previous = tmp / kPreviousFolder / name;
    fs::create_hard_link(p.path, p.previous);
  }
  fs::rename(tmp / name, p.path);  // same file system: atomic per file
  return p;
}

// Undoes placeFile() for every file of `placed`, last first.
void restorePrevious(const std::vector<PlacedFile>& placed) {
  std::error_code ec;
  for (auto it = placed.rbegin(); it != placed.rend(); ++it) {
    if (it->previous.empty()) {
      fs::remove(it->path, ec);
    } else {
      fs::rename(it->previous, it->path, ec);
    }
  }
}

}  // namespace

SaveResult saveMap(const std::string& directory, const MapSnapshot& s, const MapExportConfig& config,
                   const std::vector<ExtraFile>& extra) {
  SaveResult result;
  if (directory.empty()) {
    result.message = "save: the directory is empty";
    return result;
  }
  if (s.surfels.size() == 0 && (config.write_ply || config.write_octomap || config.write_grid)) {
    result.message = "save: the map is empty (no surfels yet); nothing written";
    return result;
  }
  std::error_code ec;
  const fs::path dir = fs::absolute(fs::path(directory), ec);
  if (ec) {
    result.message = "save: bad directory '" + directory + "': " + ec.message();
    return result;
  }
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    result.message = "save: cannot create directory " + dir.string() + ": " +
                     (ec ? ec.message() : std::string("exists and is not a directory"));
    return result;
  }
  std::string tmpl = (dir / ".groundfusion_save.XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) {
    result.message = "save: cannot write to " + dir.string() + ": " + std::strerror(errno);
    return result;
  }
  const fs::path tmp(tmpl);
  std::vector<PlacedFile> placed;
  try {
    config.validate();
    std::vector<std::string> names;
    const std::string what = writeMapFiles(tmp, s, config, extra, &names);
    fs::create_directory(tmp / kPreviousFolder);
    for (const std::string& n : names) {
      placed.push_back(placeFile(tmp, dir, n));
      result.files.push_back((dir / n).string());
    }
    fs::remove_all(tmp, ec);
    result.success = true;
    result.message = "saved to " + dir.string() + ": " + what;
  } catch (const std::exception& e) {
    // All or nothing: the files already placed give way to the ones they replaced.
    restorePrevious(placed);
    result.files.clear();
    fs::remove_all(tmp, ec);
    result.success = false;
    result.message = "save to " + dir.string() + " failed: " + e.what();
  }
  return result;
}

}  // namespace groundfusion
