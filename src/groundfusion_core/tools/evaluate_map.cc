// evaluate_map: quality of a map against ground-truth surfaces (the fusion
// study's map error). The map (PLY, in the estimate's world frame) is brought into the
// truth's frame through the trajectories: by default the first estimated pose
// is put on its ground-truth pose (the map a robot starting at a known pose
// gets, drift included; well defined even for a straight path, where a
// least-squares alignment leaves the roll about the path free), or with
// --align se3 by the SE(3) Umeyama alignment of the estimated trajectory onto
// the ground truth (the ATE's). Then every map point's distance to the true
// surface is measured (along the normal of its nearest true sample, which
// needs TRUTH.ply's normals and sampling spacing; --truth-spacing 0: to the
// nearest sample itself); table tops given with --table
// also get their mapped thickness (the paper's Fig. 2).
//
//   evaluate_map MAP.ply TRUTH.ply --gt GT.txt --est EST.txt
//                [--align first|se3] [--max-distance M] [--table NAME,CX,CY,SX,SY,YAW_DEG,H]...
//                [--json OUT.json]
//   evaluate_map MAP.ply TRUTH.ply --identity ...   (map already in the truth's frame)
//
// Exit status: 0 on success, 1 for unreadable inputs, 2 for bad arguments.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "groundfusion_core/eval/map_accuracy.h"
#include "groundfusion_core/eval/trajectory_eval.h"
#include "groundfusion_core/io/atomic_file.h"
#include "groundfusion_core/io/command_line.h"
#include "groundfusion_core/io/dataset_error.h"
#include "groundfusion_core/io/trajectory_io.h"

namespace {

namespace gf = groundfusion;
using gf::UsageError;

constexpr char kUsage[] =
    "usage: evaluate_map MAP.ply TRUTH.ply (--gt GT.txt --est EST.txt | --identity) [options]\n"
    "  MAP.ply           map points (x, y, z of each vertex) in the estimate's world frame\n"
    "  TRUTH.ply         true surface points (e.g. the simulator's world_points.ply)\n"
    "  --gt, --est       TUM trajectories that place the map in the truth's frame\n"
    "  --align A         first: EST's first pose onto its GT pose (default); se3: the\n"
    "                    SE(3) least-squares alignment of EST onto GT (the ATE's)\n"
    "  --identity        the map is already in the truth's frame\n"
    "  --max-distance M  points farther than M from every true point are counted as\n"
    "                    'beyond' and left out of the statistics (default 0.10 m)\n"
    "  --truth-spacing M the truth's sampling spacing (default 0.01 m, the simulator's):\n"
    "                    distances are to the true surface, along the nearest sample's\n"
    "                    normal (TRUTH.ply needs nx ny nz); 0: to the nearest sample\n"
    "  --table NAME,CX,CY,SX,SY,YAW_DEG,H  a horizontal table top (centre, size, yaw, top\n"
    "                    height, metres / degrees, z up): report its mapped thickness\n"
    "  --table-margin M  shrink each top by M on every side (default 0.05 m)\n"
    "  --table-band M    points within M of the top's height (default 0.10 m)\n"
    "  --json FILE       also write the results as JSON (atomically)\n";

gf::TableTop parseTable(const std::string& text) {
  std::vector<std::string> f;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) f.push_back(item);
  if (f.size() != 7) {
    throw UsageError("--table expects NAME,CX,CY,SX,SY,YAW_DEG,H (7 fields), got '" + text + "'");
  }
  gf::TableTop t;
  t.name = f[0];
  auto number = gf::CommandLine::parseNumber;
  t.center_m = {number("--table CX", f[1]), number("--table CY", f[2])};
  t.size_m = {number("--table SX", f[3]), number("--table SY", f[4])};
  t.yaw_rad = number("--table YAW_DEG", f[5]) * M_PI / 180.0;
  t.height_m = number("--table H", f[6]);
  if (!(t.size_m.x() > 0.0 && t.size_m.y() > 0.0)) throw UsageError("--table size must be > 0");
  return t;
}

struct Options {
  std::string map_path, truth_path, gt_path, est_path, json_path;
  bool identity = false;
  bool align_se3 = false;
  double max_distance_m = 0.10;
  double truth_spacing_m = 0.01;  // 0: point-to-point distances
  double table_margin_m = 0.05, table_band_m = 0.10;
  std::vector<gf::TableTop> tables;
};

Options parseArgs(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  gf::CommandLine cli("evaluate_map", kUsage);
  cli.string("--gt", &o.gt_path)
      .string("--est", &o.est_path)
      .option("--align",
              [&](const std::string& v) {
                if (v != "first" && v != "se3") {
                  throw UsageError("--align expects first or se3, got " + v);
                }
                o.align_se3 = v == "se3";
              })
      .flag("--identity", &o.identity)
      .positive("--max-distance", &o.max_distance_m)
      .nonNegative("--truth-spacing", &o.truth_spacing_m)
      .option("--table", [&](const std::string& v) { o.tables.push_back(parseTable(v)); })
      .number("--table-margin", &o.table_margin_m)
      .positive("--table-band", &o.table_band_m)
      .string("--json", &o.json_path)
      .positionals(&positional, 2, 2, "MAP.ply and TRUTH.ply");
  cli.parse(argc, argv);
  o.map_path = positional[0];
  o.truth_path = positional[1];
  if (o.identity && (!o.gt_path.empty() || !o.est_path.empty())) {
    throw UsageError("--identity excludes --gt / --est");
  }
  if (!o.identity && (o.gt_path.empty() || o.est_path.empty())) {
    throw UsageError("need --gt and --est (or --identity)");
  }
  return o;
}

int run(const Options& o) {
  std::vector<Eigen::Vector3f> map = gf::readPlyPoints(o.map_path);
  std::vector<Eigen::Vector3f> truth_normals;
  const bool to_surface = o.truth_spacing_m > 0.0;
  const std::vector<Eigen::Vector3f> truth =
      gf::readPlyPoints(o.truth_path, to_surface ? &truth_normals : nullptr);
  if (map.empty()) throw gf::DatasetError(o.map_path, "no vertices");
  if (truth.empty()) throw gf::DatasetError(o.truth_path, "no vertices");
  gf::Sim3Transform A;
  if (!o.identity) {
    const auto gt = gf::readTrajectoryTum(o.gt_path);
    const auto est = gf::readTrajectoryTum(o.est_path);
    const gf::AssociatedTrajectories assoc = gf::associateTrajectories(gt, est);
    if (assoc.size() < 3) {
      throw gf::DatasetError(o.est_path, "fewer than 3 poses associate with " + o.gt_path);
    }
    if (o.align_se3) {
      A = gf::computeAte(assoc).alignment;
    } else {
      const gf::SE3 T = assoc.reference.front().T * assoc.estimate.front().T.inverse();
      A.R = T.rotation();
      A.t = T.translation();
    }
    const Eigen::Matrix3f R = A.R.cast<float>();
    const Eigen::Vector3f t = A.t.cast<float>();
    for (Eigen::Vector3f& p : map) p = R * p + t;
  }
  const gf::NearestPointIndex index(truth, static_cast<float>(o.max_distance_m));
  const gf::MapAccuracy acc =
      gf::evaluateMapAccuracy(map, index, o.max_distance_m, to_surface ? &truth_normals : nullptr,
                              o.truth_spacing_m);
  std::printf("map          %s: %zu points (%s)\n", o.map_path.c_str(), map.size(),
              o.identity    ? "as given"
              : o.align_se3 ? "moved by the SE(3) alignment of EST onto GT"
                            : "moved by EST's first pose onto GT's");
  std::printf("truth        %s: %zu points\n", o.truth_path.c_str(), truth.size());
  std::printf("distance     mean %.2f mm, median %.2f mm, p90 %.2f mm, rms %.2f mm "
              "(%zu points within %.0f mm; %s)\n",
              acc.mean_m * 1e3, acc.median_m * 1e3, acc.p90_m * 1e3, acc.rms_m * 1e3,
              acc.points - acc.beyond, o.max_distance_m * 1e3,
              to_surface ? "to the true surface" : "to the nearest true sample");
  std::printf("beyond       %zu points (%.2f %%) farther than %.0f mm from every true point\n",
              acc.beyond, 100.0 * acc.beyondFraction(), o.max_distance_m * 1e3);
  std::ostringstream js;
  js.precision(9);
  js << "{\n  \"map\": \"" << o.map_path << "\",\n  \"map_points\": " << acc.points
     << ",\n  \"truth_points\": " << truth.size() << ",\n  \"max_distance_m\": "
     << o.max_distance_m << ",\n  \"truth_spacing_m\": " << o.truth_spacing_m
     << ",\n  \"beyond\": " << acc.beyond
     << ",\n  \"mean_m\": " << acc.mean_m << ",\n  \"median_m\": " << acc.median_m
     << ",\n  \"p90_m\": " << acc.p90_m << ",\n  \"rms_m\": " << acc.rms_m
     << ",\n  \"tables\": [";
  for (size_t i = 0; i < o.tables.size(); ++i) {
    const gf::TableThickness th =
        gf::tableTopThickness(map, o.tables[i], o.table_margin_m, o.table_band_m);
    if (th.points < 20) {
      std::printf("table        %s: %zu points on the top (too few to measure)\n",
                  o.tables[i].name.c_str(), th.points);
    } else {
      std::printf("table        %s: %zu points, thickness (p95 - p5) %.2f mm, std %.2f mm, "
                  "mean height %.4f m (true %.4f m)\n",
                  o.tables[i].name.c_str(), th.points, th.spread_m * 1e3, th.std_m * 1e3,
                  th.mean_z_m, o.tables[i].height_m);
    }
    js << (i ? ", " : "") << "{\"name\": \"" << o.tables[i].name << "\", \"points\": "
       << th.points << ", \"thickness_m\": " << th.spread_m << ", \"std_m\": " << th.std_m
       << ", \"mean_z_m\": " << th.mean_z_m << ", \"true_z_m\": " << o.tables[i].height_m << "}";
  }
  js << "]\n}\n";
  if (!o.json_path.empty()) gf::writeFileAtomically(o.json_path, js.str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return gf::runTool("evaluate_map", kUsage, [&] { return run(parseArgs(argc, argv)); });
}
