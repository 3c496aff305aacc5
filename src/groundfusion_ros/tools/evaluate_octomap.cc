// evaluate_octomap: occupied-cell precision and recall of a SLAM OctoMap against
// the simulator's ground-truth occupancy (world_occupancy.bt), over the
// observed volume.
//
//   evaluate_octomap --estimate map.bt --truth world_occupancy.bt
//       --trajectory trajectory.txt --groundtruth groundtruth.txt
//       --camera W H FX FY CX CY [--tolerance-voxels 1] [--frame-step 5]
//       [--pixel-step 8] [--min-range 0.5] [--max-range 4.0] [--max-dt 0.02]
//       [--json OUT.json]
//
// Frames: the estimate is in the ROS map frame (trajectory.txt: T_map_C), the
// truth in the simulator's world (groundtruth.txt: T_world_C). The two are
// related by the rigid Umeyama alignment of the camera positions (the same
// alignment as the ATE), applied to the estimated voxel centres.
//
// Observed volume: the ground-truth occupied voxels that a ray from a true
// camera pose hits first, for every `frame-step`-th processed frame (the
// trajectory's stamps) and every `pixel-step`-th pixel of the camera, between
// min-range and max-range (the fusion's depth range). What the robot could not
// see is neither a miss nor a hit.
//  precision = estimated occupied voxels with a true occupied voxel within
//              `tolerance-voxels` (Chebyshev distance, in voxels) / all
//              estimated occupied voxels;
//  recall    = observed true voxels with an estimated occupied voxel within the
//              tolerance / all observed true voxels.
// Exit status 0 on success, 1 on unreadable or unusable files, 2 on bad arguments.
#include <octomap/OcTree.h>

#include <climits>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <unordered_set>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/eval/alignment.h"
#include "groundfusion_core/io/atomic_file.h"
#include "groundfusion_core/io/command_line.h"
#include "groundfusion_core/io/trajectory_io.h"
#include "groundfusion_core/navmap/octomap_export.h"

namespace gf = groundfusion;

namespace {

constexpr char kUsage[] =
    "usage: evaluate_octomap --estimate map.bt --truth world_occupancy.bt --trajectory "
    "trajectory.txt\n         --groundtruth groundtruth.txt --camera W H FX FY CX CY "
    "[--tolerance-voxels 1]\n         [--frame-step 5] [--pixel-step 8] [--min-range 0.5] "
    "[--max-range 4.0] [--max-dt 0.02] [--json OUT]\n";

// Occupied voxels at the finest resolution (pruned leaves expanded).
std::vector<octomap::OcTreeKey> occupiedKeys(const octomap::OcTree& tree) {
  std::vector<octomap::OcTreeKey> keys;
  const unsigned max_depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const unsigned d = it.getDepth();
    if (d == max_depth) {
      keys.push_back(it.getKey());
      continue;
    }
    const int n = 1 << (max_depth - d);
    const double res = tree.getResolution();
    const double half = it.getSize() / 2.0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k) {
          const octomap::point3d p(it.getX() - half + (i + 0.5) * res, it.getY() - half + (j + 0.5) * res,
                                   it.getZ() - half + (k + 0.5) * res);
          keys.push_back(tree.coordToKey(p));
        }
  }
  return keys;
}

bool occupiedNear(const octomap::OcTree& tree, const octomap::point3d& p, int tol) {
  const double r = tree.getResolution();
  for (int dx = -tol; dx <= tol; ++dx)
    for (int dy = -tol; dy <= tol; ++dy)
      for (int dz = -tol; dz <= tol; ++dz) {
        const octomap::OcTreeNode* n = tree.search(p.x() + dx * r, p.y() + dy * r, p.z() + dz * r);
        if (n != nullptr && tree.isNodeOccupied(n)) return true;
      }
  return false;
}

octomap::point3d toPoint(const Eigen::Vector3d& v) { return octomap::point3d(v.x(), v.y(), v.z()); }
Eigen::Vector3d toEigen(const octomap::point3d& p) { return Eigen::Vector3d(p.x(), p.y(), p.z()); }

int run(int argc, char** argv) {
  std::string est_path, truth_path, traj_path, gt_path, json_path;
  gf::PinholeCamera cam;
  int tol = 1, frame_step = 5, pixel_step = 8;
  double min_range = 0.5, max_range = 4.0, max_dt = 0.02;
  gf::CommandLine cli("evaluate_octomap", kUsage);
  cli.string("--estimate", &est_path)
      .string("--truth", &truth_path)
      .string("--trajectory", &traj_path)
      .string("--groundtruth", &gt_path)
      .string("--json", &json_path)
      .integer("--tolerance-voxels", &tol, 0, INT_MAX)
      .integer("--frame-step", &frame_step, 1, INT_MAX)
      .integer("--pixel-step", &pixel_step, 1, INT_MAX)
      .nonNegative("--min-range", &min_range)
      .positive("--max-range", &max_range)
      .nonNegative("--max-dt", &max_dt)
      .option("--camera", 6, [&](const std::vector<std::string>& v) {
        cam.width = static_cast<int>(gf::CommandLine::parseInteger("--camera W", v[0], 1, INT_MAX));
        cam.height = static_cast<int>(gf::CommandLine::parseInteger("--camera H", v[1], 1, INT_MAX));
        cam.fx = gf::CommandLine::parseNumber("--camera FX", v[2]);
        cam.fy = gf::CommandLine::parseNumber("--camera FY", v[3]);
        cam.cx = gf::CommandLine::parseNumber("--camera CX", v[4]);
        cam.cy = gf::CommandLine::parseNumber("--camera CY", v[5]);
        cam.validate();
      });
  cli.parse(argc, argv);
  if (est_path.empty() || truth_path.empty() || traj_path.empty() || gt_path.empty() ||
      !cli.given("--camera")) {
    throw gf::UsageError("--estimate, --truth, --trajectory, --groundtruth and --camera are required");
  }
  if (!(max_range > min_range)) throw gf::UsageError("need --min-range < --max-range");
  const std::unique_ptr<octomap::OcTree> est = gf::readOctoMapBinary(est_path);
  const std::unique_ptr<octomap::OcTree> truth = gf::readOctoMapBinary(truth_path);
  if (std::abs(est->getResolution() - truth->getResolution()) > 1e-6) {
    std::cerr << "evaluate_octomap: resolutions differ: " << est_path << " " << est->getResolution() << " m, "
              << truth_path << " " << truth->getResolution() << " m\n";
    return 1;
  }
  const std::vector<gf::StampedPose> traj = gf::readTrajectoryTum(traj_path);
  const std::vector<gf::StampedPose> gt = gf::readTrajectoryTum(gt_path);
  // Associate by stamp, align map -> world on the camera positions.
  std::vector<Eigen::Vector3d> src, dst;
  std::vector<gf::SE3> gt_at_frames;
  for (const gf::StampedPose& p : traj) {
    const std::optional<gf::SE3> g = gf::interpolatePose(gt, p.t, max_dt);
    if (!g) continue;
    src.push_back(p.T.translation());
    dst.push_back(g->translation());
    gt_at_frames.push_back(*g);
  }
  if (src.size() < 3) {
    std::cerr << "evaluate_octomap: only " << src.size() << " poses of " << traj_path
              << " have ground truth within " << max_dt << " s in " << gt_path << "\n";
    return 1;
  }
  const gf::SE3 T_world_map = gf::umeyamaAlignment(src, dst, false).rigid();
  const gf::SE3 T_map_world = T_world_map.inverse();

  // Observed true voxels: first hits of rays from the true camera poses.
  std::unordered_set<octomap::OcTreeKey, octomap::OcTreeKey::KeyHash> observed;
  size_t rays = 0;
  for (size_t f = 0; f < gt_at_frames.size(); f += frame_step) {
    const gf::SE3& T = gt_at_frames[f];
    const octomap::point3d origin = toPoint(T.translation());
    for (int v = pixel_step / 2; v < cam.height; v += pixel_step) {
      for (int u = pixel_step / 2; u < cam.width; u += pixel_step) {
        const Eigen::Vector3d d_c((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
        const Eigen::Vector3d d_w = T.rotation() * d_c.normalized();
        octomap::point3d hit;
        ++rays;
        if (!truth->castRay(origin, toPoint(d_w), hit, true, max_range / std::max(1e-6, d_c.normalized().z())))
          continue;
        // Range along the optical axis, as the depth sensor measures it.
        const double z = (T.rotation().transpose() * (toEigen(hit) - T.translation())).z();
        if (z < min_range || z > max_range) continue;
        observed.insert(truth->coordToKey(hit));
      }
    }
  }
  // Precision over the estimate.
  const std::vector<octomap::OcTreeKey> est_keys = occupiedKeys(*est);
  size_t est_hits = 0;
  for (const octomap::OcTreeKey& k : est_keys) {
    const Eigen::Vector3d p_map = toEigen(est->keyToCoord(k));
    if (occupiedNear(*truth, toPoint(T_world_map * p_map), tol)) ++est_hits;
  }
  // Recall over the observed truth.
  size_t obs_hits = 0;
  for (const octomap::OcTreeKey& k : observed) {
    const Eigen::Vector3d p_world = toEigen(truth->keyToCoord(k));
    if (occupiedNear(*est, toPoint(T_map_world * p_world), tol)) ++obs_hits;
  }
  const double precision = est_keys.empty() ? 0.0 : static_cast<double>(est_hits) / est_keys.size();
  const double recall = observed.empty() ? 0.0 : static_cast<double>(obs_hits) / observed.size();
  std::ostringstream js;
  js << "{\n  \"resolution_m\": " << est->getResolution() << ",\n  \"tolerance_voxels\": " << tol
     << ",\n  \"estimated_occupied\": " << est_keys.size() << ",\n  \"estimated_matched\": " << est_hits
     << ",\n  \"observed_truth\": " << observed.size() << ",\n  \"observed_matched\": " << obs_hits
     << ",\n  \"truth_occupied_total\": " << occupiedKeys(*truth).size() << ",\n  \"rays\": " << rays
     << ",\n  \"frames_used\": " << (gt_at_frames.size() + frame_step - 1) / frame_step
     << ",\n  \"precision\": " << precision << ",\n  \"recall\": " << recall << "\n}\n";
  std::printf("OctoMap at %.3f m (tolerance %d voxel): precision %.3f (%zu of %zu estimated occupied cells), "
              "recall %.3f (%zu of %zu observed true cells)\n",
              est->getResolution(), tol, precision, est_hits, est_keys.size(), recall, obs_hits,
              observed.size());
  if (!json_path.empty()) gf::writeFileAtomically(json_path, js.str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return gf::runTool("evaluate_octomap", kUsage, [&] { return run(argc, argv); });
}
