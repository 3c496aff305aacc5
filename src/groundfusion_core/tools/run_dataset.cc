// run_dataset: the mapping runtime (Mapper, the one behind the robot's SLAM
// nodelet) on a TUM-layout RGB-D sequence, real or simulated, offline.
//
//   run_dataset DATASET_DIR OUT_DIR [--config FILE] [--fusion-config FILE]
//               [--mode visual|odometry|fixed|adaptive|tight] [--extrinsic FILE[:BLOCK]]
//               [--start N] [--max-frames N] [--track-only N]
//               [--loop-closure | --no-loop-closure] [--loop-closure-inline]
//               [--no-ply] [--ply-all] [--no-octomap] [--no-grid] [--undistort] [--strict]
//               [--progress | --no-progress]
//
// The frames go through the Mapper with the dataset's odometry.txt (when it
// has one) fused as the mode says (default `visual`: vision alone). Writes
// into OUT_DIR the robot's map files (map.ply, map.bt, map.pgm + map.yaml,
// trajectory.txt, all in the map frame; see mapper/map_export.h), plus
// frames.csv (stage times and health per frame), summary.json and, with loop
// closure, loops.csv (every verified candidate) and keyframes.txt (the pose
// graph's nodes, TUM format, map frame), all or
// nothing; prints a summary with frames per second and, when the dataset has
// ground truth, ATE and RPE. A frame whose image cannot be read is skipped and
// named (frames.csv: invalid_colour, invalid_depth, size_mismatch) unless
// --strict; SIGINT / SIGTERM end the run early with what there is written
// (summary.json: "complete": false; exit status 128 + the signal). Exit
// status: 0 success, 1 bad data, 2 bad usage.
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <sys/stat.h>
#include <vector>

#include "groundfusion_core/camera/undistorter.h"
#include "groundfusion_core/eval/trajectory_eval.h"
#include "groundfusion_core/io/command_line.h"
#include "groundfusion_core/io/json_writer.h"
#include "groundfusion_core/io/trajectory_io.h"
#include "groundfusion_core/io/tum_dataset.h"
#include "groundfusion_core/mapper/mapper.h"
#include "groundfusion_core/pipeline/config_yaml.h"

namespace {

using namespace groundfusion;

constexpr char kUsage[] =
    "usage: run_dataset DATASET_DIR OUT_DIR [options]\n"
    "  DATASET_DIR          TUM layout: rgb.txt, depth.txt, intrinsics.txt [groundtruth.txt]\n"
    "                       [odometry.txt] [extrinsics.yaml]\n"
    "  OUT_DIR              created if missing; gets map.ply, map.bt, map.pgm, map.yaml,\n"
    "                       trajectory.txt (map frame), frames.csv, summary.json\n"
    "  --config FILE        tracker/map parameters (YAML, e.g. config/tracking.yaml);\n"
    "                       default: the built-in defaults (the same values)\n"
    "  --fusion-config FILE fusion / odometry / recovery parameters (config/fusion.yaml)\n"
    "  --mode MODE          visual (default), odometry, fixed, adaptive or tight: how\n"
    "                       odometry.txt is fused (all but visual need it)\n"
    "  --extrinsic FILE[:BLOCK]  camera-to-base T_B_C (calibration YAML); default: the\n"
    "                       dataset's extrinsics.yaml, block nominal_T_B_C (simulator);\n"
    "                       without either the map frame is the first camera's (no grid)\n"
    "  --start N            skip the first N frames (default 0)\n"
    "  --max-frames N       process at most N frames (default: all)\n"
    "  --track-only N       after each frame that updates the map, track the next N\n"
    "                       without updating it, as the live nodelet does when it falls\n"
    "                       behind (max_track_only_frames); default 0\n"
    "  --loop-closure       loop closure and relocalisation on (loop/loop_closer.h), whatever\n"
    "                       the fusion config says; --no-loop-closure: off\n"
    "  --loop-closure-inline  its worker runs between frames instead of on a thread:\n"
    "                       deterministic results, the solve's time counted in the frame's\n"
    "  --no-ply             do not write map.ply\n"
    "  --ply-all            map.ply with every surfel (default: the stable ones, as the robot;\n"
    "                       --ply-stable-only, the default, is accepted for older scripts)\n"
    "  --no-octomap         do not write map.bt\n"
    "  --no-grid            do not write map.pgm / map.yaml\n"
    "  --undistort          rectify colour and depth with intrinsics.txt's distortion\n"
    "                       (5 numbers: plumb_bob, 8: rational_polynomial) before tracking\n"
    "                       (camera/undistorter.h, as the SLAM nodelet does with a\n"
    "                       camera_info's D); default: the images as they are, with a note\n"
    "                       when the file lists a non-zero distortion\n"
    "  --strict             stop at the first unreadable image (exit 1); default: skip the\n"
    "                       frame, name it on stderr and in frames.csv, and go on\n"
    "  --progress           always draw the progress bar (default: when stderr is a tty)\n"
    "  --no-progress        never draw it\n";

struct Options {
  std::string dataset, out_dir, config;
  std::string mode = "visual", fusion_config, extrinsic;
  long start = 0, max_frames = -1, track_only = 0;
  bool ply = true, ply_all = false, octomap = true, grid = true, strict = false, undistort = false;
  int progress = -1;  // -1 auto
  int loop_closure = -1;  // -1: as the fusion config says
  bool loop_inline = false;
};

Options parseArgs(int argc, char** argv) {
  Options o;
  std::vector<std::string> pos;
  bool progress = false, no_progress = false, lc_on = false, lc_off = false;
  CommandLine cli("run_dataset", kUsage);
  cli.string("--config", &o.config)
      .count("--start", &o.start)
      .count("--max-frames", &o.max_frames)
      .flag("--no-ply", &o.ply, false)
      .flag("--ply-all", &o.ply_all)
      .flag("--ply-stable-only", &o.ply_all, false)
      .flag("--no-octomap", &o.octomap, false)
      .flag("--no-grid", &o.grid, false)
      .flag("--progress", &progress)
      .flag("--no-progress", &no_progress)
      .flag("--strict", &o.strict)
      .flag("--undistort", &o.undistort)
      .flag("--loop-closure-inline", &o.loop_inline)
      .flag("--loop-closure", &lc_on)
      .flag("--no-loop-closure", &lc_off)
      .option("--mode",
              [&](const std::string& v) {
                fusionModeFromString(v);  // validates early
                o.mode = v;
              })
      .string("--fusion-config", &o.fusion_config)
      .string("--extrinsic", &o.extrinsic)
      .count("--track-only", &o.track_only)
      .positionals(&pos, 2, 2, "DATASET_DIR and OUT_DIR");
  cli.parse(argc, argv);
  if (progress && no_progress) throw UsageError("--progress and --no-progress contradict each other");
  if (lc_on && lc_off) throw UsageError("--loop-closure and --no-loop-closure contradict each other");
  if (lc_on) o.loop_closure = 1;
  if (lc_off) o.loop_closure = 0;
  if (o.loop_inline && lc_off) throw UsageError("--loop-closure-inline with --no-loop-closure");
  if (progress) o.progress = 1;
  if (no_progress) o.progress = 0;
  o.dataset = pos[0];
  o.out_dir = pos[1];
  return o;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - i) * (v[j] - v[i]);
}

void drawProgress(size_t done, size_t total, double fps) {
  const int width = 40;
  const int filled = total ? static_cast<int>(width * done / total) : width;
  std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu frames  %.1f fps", filled,
               "########################################", width - filled, "", done, total, fps);
  std::fflush(stderr);
}

std::string csvHeader() {
  return "frame,timestamp,status,tracking_status,preprocess_ms,tracking_ms,fusion_ms,"
         "prediction_ms,total_ms,icp_inliers,icp_inlier_ratio,rgb_inliers,icp_rmse_m,rgb_rmse,"
         "final_error,min_eigenvalue,condition_number,weak_axes,iterations_l0,iterations_l1,"
         "iterations_l2,total_iterations,converged,fused,created,removed_outliers,"
         "removed_free_space,moved_inactive,surfels_active,surfels_inactive,surfels_stable,"
         "memory_mb,state,odometry_used,fusion_weight,fusion_distance,fusion_degenerate_iterations,"
         "planar,planar_correction_m,planar_correction_rad,floor_found,fusion_interval_periods,"
         "faults,odometry_distrusted,source_z,source_pixels,source_effect,rgb_weight,rgb_gain,rgb_bias,"
         "rgb_consistency_chi2,rgb_consistency_factor,active_blocks,tracking_l0_ms,tracking_l1_ms,"
         "tracking_l2_ms,keyframe,loop_corrected,relocalised,loop_ms,correction_ms\n";
}

std::string csvRow(size_t i, double t, const MapperFrameResult& m) {
  const SlamFrameResult& sr = m.slam;
  const VisualFrameResult& r = sr.front_end;
  const TrackingHealth& h = r.tracking.health;
  // Frames the Mapper skipped before the pipeline saw them carry its status.
  const bool pipeline_ran = m.processed() || r.rejected();
  char buf[1024];
  std::snprintf(
      buf, sizeof(buf),
      "%zu,%.6f,%s,%s,%.3f,%.3f,%.3f,%.3f,%.3f,%d,%.4f,%d,%.6f,%.5f,%.6g,%.6g,%.6g,%s,%d,%d,%d,"
      "%d,%d,%d,%d,%d,%d,%d,%zu,%zu,%zu,%.2f,%s,%d,%.5f,%.6f,%d,%d,%.6f,%.7f,%d,%.3f,%s,%d,%.2f,%d,%.4f,%.6g,%.4f,%.4f,%.4g,%.4f,%zu,%.3f,%.3f,%.3f,%d,%d,%d,%.3f,%.3f\n",
      i, t, pipeline_ran ? toString(r.status) : toString(m.status),
      r.tracked ? toString(r.tracking.status) : "first", r.times.preprocess_ms, r.times.tracking_ms,
      r.times.fusion_ms, r.times.prediction_ms, r.times.total_ms, h.icp_inliers, h.icp_inlier_ratio,
      h.rgb_inliers, h.icp_rmse_m, h.rgb_rmse, h.final_error, h.min_eigenvalue, h.condition_number,
      h.weakAxesString().empty() ? "-" : ("\"" + h.weakAxesString() + "\"").c_str(), h.iterations[0],
      h.iterations[1], h.iterations[2], h.total_iterations, h.converged ? 1 : 0, r.fusion.fused,
      r.fusion.created, r.fusion.removed_outliers, r.fusion.removed_free_space, r.fusion.moved_inactive,
      r.map.active, r.map.inactive, r.map.stable_active, r.map.memory_bytes / 1048576.0,
      m.processed() ? toString(sr.state) : "-", sr.odometry_used ? 1 : 0, sr.fusion.weight,
      sr.fusion.distance, sr.fusion.degenerate_iterations, sr.fusion.planar ? 1 : 0,
      sr.fusion.planar_correction_m, sr.fusion.planar_correction_rad, sr.floor_found ? 1 : 0,
      sr.fusion.interval_periods, sr.faults ? faultsToString(sr.faults).c_str() : "-",
      sr.odometry_distrusted ? 1 : 0, sr.source_evidence.z, sr.source_evidence.pixels,
      sr.source_evidence.mean_b - sr.source_evidence.mean_a, h.rgb_weight, h.rgb_gain, h.rgb_bias,
      h.rgb_consistency_chi2, h.rgb_consistency_factor, r.map.active_blocks, h.level_ms[0],
      h.level_ms[1], h.level_ms[2], sr.keyframe ? 1 : 0, sr.loop_corrected ? 1 : 0, sr.relocalised ? 1 : 0,
      sr.loop_ms, sr.correction_ms);
  return buf;
}

// The Mapper's configuration from the options and the dataset; sets the
// extrinsic (the dataset's nominal one by default).
std::unique_ptr<Mapper> makeMapper(const Options& o, const TumDataset& ds) {
  MapperConfig mc;
  if (!o.config.empty()) mc.system.front_end = loadVisualFrontEndConfig(o.config);
  mc.system.front_end.camera = ds.camera();
  mc.system.front_end.validate();  // with the dataset's camera
  if (!o.fusion_config.empty()) loadFusionConfig(o.fusion_config, &mc.system);
  mc.system.fusion.mode = fusionModeFromString(o.mode);
  if (o.loop_closure >= 0) mc.system.loop.enabled = o.loop_closure == 1;
  if (o.loop_inline) {
    mc.system.loop.enabled = true;
    mc.system.loop.background = false;
  }
  const bool fused = mc.system.fusion.mode != FusionMode::kVisual;
  if (!ds.hasOdometry() && fused) {
    throw std::runtime_error(o.dataset + ": --mode " + o.mode + " needs odometry.txt");
  }
  // Offline a frame without odometry is tracked visually (the SlamSystem says
  // so); there is no camera streaming ahead of the base to wait for.
  mc.require_odometry = false;
  mc.exports.write_ply = o.ply;
  mc.exports.write_octomap = o.octomap;
  mc.exports.write_grid = o.grid;
  auto mapper = std::make_unique<Mapper>(mc);
  std::string spec = o.extrinsic;
  if (spec.empty() && ::access((o.dataset + "/extrinsics.yaml").c_str(), F_OK) == 0) {
    spec = o.dataset + "/extrinsics.yaml:nominal_T_B_C";
  }
  if (!spec.empty()) {
    mapper->setExtrinsic(readExtrinsicSpec(spec).T_parent_child, true);
  } else if (fused) {
    throw std::runtime_error(o.dataset + ": --mode " + o.mode +
                             " needs the camera-to-base extrinsic (--extrinsic, or extrinsics.yaml)");
  } else {
    mapper->setExtrinsic(SE3(), false);
  }
  std::printf("run_dataset: fusion mode %s, extrinsic %s, loop closure %s\n", o.mode.c_str(),
              spec.empty() ? "unknown (map frame = first camera)" : spec.c_str(),
              !mc.system.loop.enabled ? "off" : mc.system.loop.background ? "on" : "on (inline)");
  return mapper;
}

void printEvents(const MapperFrameResult& r, size_t i, double t, bool progress) {
  const char* nl = progress ? "\n" : "";
  for (const MapperEvent& e : r.events) std::fprintf(stderr, "%sframe %zu (t=%.6f): %s\n", nl, i, t, e.text.c_str());
  if (!r.processed()) std::fprintf(stderr, "%sframe %zu (t=%.6f) skipped: %s\n", nl, i, t, r.problem.c_str());
}

// Trajectory accuracy against the dataset's ground truth: printed and added to the summary.
void evaluateTrajectory(const TumDataset& ds, const std::vector<StampedPose>& est, JsonObject* json) {
  const std::vector<StampedPose> gt = ds.groundTruthAtPairs();
  if (gt.empty() || est.size() < 3) {
    std::printf("no ground truth: ATE/RPE not computed\n");
    return;
  }
  const AssociatedTrajectories a = associateTrajectories(gt, est);
  if (a.size() < 3) return;
  const AteResult ate = computeAte(a);
  std::printf("ATE (SE3-aligned, %zu poses): rmse %.4f m, mean %.4f m, max %.4f m\n", a.size(),
              ate.translation_m.rmse, ate.translation_m.mean, ate.translation_m.max);
  json->add("ate_rmse_m", ate.translation_m.rmse).add("ate_max_m", ate.translation_m.max);
  const RpeResult rpe = computeRpe(a.reference, a.estimate, RpeConfig());
  std::printf("RPE (1 frame): rmse %.4f m, %.3f deg\n", rpe.translation_m.rmse, rpe.rotation_deg.rmse);
  json->add("rpe_frame_rmse_m", rpe.translation_m.rmse).add("rpe_frame_rmse_deg", rpe.rotation_deg.rmse);
  const double length = accumulatedDistances(a.reference).back();
  json->add("path_length_m", length);
  if (length >= 2.0) {
    RpeConfig c;
    c.delta = 1.0;
    c.delta_unit = RpeDeltaUnit::kMeters;
    const RpeResult d = computeRpe(a.reference, a.estimate, c);
    std::printf("RPE (1 m of path, %zu pairs): rmse %.4f m, drift mean %.3f %% rmse %.3f %%\n",
                d.pairs.size(), d.translation_m.rmse, d.drift_percent.mean, d.drift_percent.rmse);
    json->add("rpe_1m_rmse_m", d.translation_m.rmse)
        .add("drift_percent_mean", d.drift_percent.mean)
        .add("drift_percent_rmse", d.drift_percent.rmse);
  }
  // End-to-end drift: the translation error of the last pose relative to the
  // first, over the path length.
  const SE3 E = (a.reference.front().T.inverse() * a.reference.back().T).inverse() *
                (a.estimate.front().T.inverse() * a.estimate.back().T);
  if (length > 0.0) {
    std::printf("end-to-end drift: %.4f m over %.2f m of path (%.3f %%)\n", E.translation().norm(), length,
                100.0 * E.translation().norm() / length);
    json->add("end_drift_percent", 100.0 * E.translation().norm() / length);
  }
}

struct RunTimes {
  std::vector<double> total_ms, tracking_ms;
  double pipeline_s = 0.0;
};

// Prints the run's figures and adds them to the summary.
void summarise(const Options& o, const Mapper& mapper, size_t n, const RunTimes& times, JsonObject* json) {
  const MapperStats& st = mapper.stats();
  const double median = percentile(times.total_ms, 0.5), p90 = percentile(times.total_ms, 0.9);
  const double fps = times.total_ms.empty() ? 0.0 : times.total_ms.size() / std::max(1e-9, times.pipeline_s);
  json->add("dataset", o.dataset)
      .add("frames", static_cast<unsigned long>(n))
      .add("tracking_failures", st.failures)
      .add("rejected_frames", st.frames_rejected)
      .add("fps", fps)
      .add("median_ms", median)
      .add("p90_ms", p90)
      .add("median_tracking_ms", percentile(times.tracking_ms, 0.5))
      .add("threads", omp_get_max_threads())
      .add("undistorted", o.undistort);
  mapper.addSummary(json);
  std::printf("frames: %zu, %lu processed, %lu tracking failures, %lu rejected\n", n, st.frames_processed,
              st.failures, st.frames_rejected);
  if (const SlamSystem* sys = mapper.system()) {
    const SlamSystemStats& ss = sys->stats();
    std::printf("fusion %s: %d failures, %d recoveries, %d frames lost (%d fused at the odometry pose), "
                "%d frames without odometry, %d odometry events\n",
                o.mode.c_str(), ss.failures, ss.recoveries, ss.frames_lost, ss.frames_fused_at_odometry,
                ss.odometry_unavailable, ss.odometry_events);
    if (ss.source_faults > 0) {
      std::printf("source faults: %d (wheel slip, stuck, lifted), %d frames tracked without the odometry\n",
                  ss.source_faults, ss.frames_odometry_distrusted);
    }
    if (sys->fusionConfig().planar_weight > 0.0 && sys->fusionConfig().mode != FusionMode::kVisual) {
      const FloorNormalEstimator& fl = sys->floorNormal();
      const Eigen::Vector3d nf = fl.normal();
      std::printf("planar constraint (weight %.2f): floor found in %d frames (%d refused), normal "
                  "(%.5f, %.5f, %.5f), camera %.4f m above it\n",
                  sys->fusionConfig().planar_weight, ss.floor_fits, ss.floor_refused, nf.x(), nf.y(), nf.z(),
                  fl.heightM());
    }
    const SurfelMapStats ms = sys->map().stats();
    std::printf("map: %zu active (%zu stable) + %zu inactive surfels, %.1f MB, %zu keyframes\n", ms.active,
                ms.stable_active, ms.inactive, ms.memory_bytes / 1048576.0, mapper.keyframes().size());
  }
  std::printf("time per frame (pipeline, excl. image loading): median %.2f ms, p90 %.2f ms, %.1f fps on %d "
              "threads\n",
              median, p90, fps, omp_get_max_threads());
}

// Loop closure's figures (stdout; summary.json has them from the mapper) and
// files: loops.csv, every verified candidate and relocalisation; keyframes.txt,
// the graph's nodes.
void addLoopClosure(const LoopCloser& lc, const Mapper& mapper, std::vector<ExtraFile>* files) {
  const LoopClosureStats st = lc.stats();
  const SlamSystemStats& ss = mapper.system()->stats();
  std::printf("loop closure: %d keyframes, %d candidates verified, %d loops accepted, %d rejected by the "
              "graph, %d corrections applied (longest %.1f ms), %d relocalisations (%d attempts), "
              "keyframes %.1f MB\n",
              st.keyframes, st.candidates_verified, st.loops_accepted, st.loops_rejected_by_graph,
              ss.loop_corrections, ss.max_correction_ms, st.relocalisations, st.relocalisation_attempts,
              st.memory_bytes / 1048576.0);
  std::string csv =
      "query_node,match_node,query_frame,match_frame,query_time,match_time,accepted,rejected_by_graph,"
      "similarity,inliers,dense_only,dense_rmse_m,correction_m,tx,ty,tz,qx,qy,qz,qw,reason\n";
  for (const LoopDetection& d : lc.detections()) {
    const Eigen::Quaterniond q = d.T_match_query.quaternion();
    const Eigen::Vector3d& t = d.T_match_query.translation();
    std::string reason = d.reason;
    std::replace(reason.begin(), reason.end(), '"', '\'');
    char buf[512];
    std::snprintf(buf, sizeof(buf), "%d,%d,%d,%d,%.6f,%.6f,%d,%d,%.4f,%d,%d,%.5f,%.4f,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f,%.7f,\"%s\"\n",
                  d.query_node, d.match_node, d.query_frame, d.match_frame, d.query_time_s, d.match_time_s,
                  d.accepted ? 1 : 0, d.rejected_by_graph ? 1 : 0, d.similarity, d.inliers, d.dense_only ? 1 : 0, d.dense_rmse_m,
                  d.correction_m, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w(), reason.c_str());
    csv += buf;
  }
  files->push_back({"loops.csv", csv});
  std::vector<StampedPose> nodes;
  const std::vector<StampedPose>& traj = mapper.system()->trajectory();
  for (const auto& fp : lc.nodePoses()) {
    if (fp.first >= 0 && static_cast<size_t>(fp.first) < traj.size()) {
      nodes.push_back({traj[fp.first].t, mapper.T_map_W() * fp.second});
    }
  }
  files->push_back({"keyframes.txt", formatTrajectoryTum(nodes, "keyframes (pose-graph nodes), map frame")});
}

std::vector<ExtraFile> withSummary(std::vector<ExtraFile> files,
                                                             const JsonObject& json) {
  files.push_back({"summary.json", json.str()});
  return files;
}

volatile std::sig_atomic_t g_signal = 0;
void onSignal(int sig) { g_signal = sig; }

// The frame's images; a file that cannot be read, or is not an image of the
// intrinsics' size, is the status it gives the frame, with *problem naming it.
FrameStatus loadFrame(const TumDataset& ds, size_t i, RgbdFrame* frame, std::string* problem) {
  try {
    *frame = ds.loadFrame(i);
    return FrameStatus::kOk;
  } catch (const FrameLoadError& e) {
    *problem = e.what();
    switch (e.kind()) {
      case FrameLoadError::Kind::kColour: return FrameStatus::kInvalidColour;
      case FrameLoadError::Kind::kDepth: return FrameStatus::kInvalidDepth;
      case FrameLoadError::Kind::kSize: return FrameStatus::kSizeMismatch;
    }
    return FrameStatus::kInvalidColour;
  }
}

// intrinsics.txt's distortion coefficients as a model: 5 numbers are
// plumb_bob, 8 rational_polynomial (OpenCV's order); none: no distortion.
LensDistortion datasetDistortion(const TumDataset& ds) {
  const std::vector<double>& d = ds.intrinsics().distortion;
  if (d.empty()) return LensDistortion();
  if (d.size() == 5) return LensDistortion{"plumb_bob", d};
  if (d.size() == 8) return LensDistortion{"rational_polynomial", d};
  throw std::runtime_error(ds.directory() + "/intrinsics.txt: " + std::to_string(d.size()) +
                           " distortion coefficients; --undistort takes 5 (plumb_bob) or 8 (rational_polynomial)");
}

int run(const Options& o) {
  const TumDataset ds = TumDataset::load(o.dataset, TumDatasetConfig());
  std::unique_ptr<Mapper> mapper = makeMapper(o, ds);
  Undistorter undistorter;
  if (o.undistort) {
    undistorter.setCalibration(ds.camera(), datasetDistortion(ds));
    std::printf("run_dataset: images rectified (%s)\n", undistorter.distortion().toString().c_str());
  } else {
    undistorter.setCalibration(ds.camera(), LensDistortion());
    for (double c : ds.intrinsics().distortion) {
      if (c == 0.0) continue;
      std::printf("run_dataset: intrinsics.txt lists a lens distortion, not applied (--undistort applies it)\n");
      break;
    }
  }
  const size_t first = std::min<size_t>(o.start, ds.size());
  size_t last = ds.size();
  if (o.max_frames >= 0) last = std::min(last, first + static_cast<size_t>(o.max_frames));
  const size_t n = last - first;
  const bool progress = o.progress == 1 || (o.progress == -1 && ::isatty(2));
  // Only once every input and parameter has been read: a bad config leaves no
  // empty output folder behind.
  const bool created = ::mkdir(o.out_dir.c_str(), 0755) == 0;
  if (!created && errno != EEXIST) {
    throw std::runtime_error(o.out_dir + ": cannot create the output folder: " + std::strerror(errno));
  }
  std::printf("run_dataset: %s, %zu frames (of %zu), camera %s\n", o.dataset.c_str(), n, ds.size(),
              ds.camera().toString().c_str());
  const std::vector<OdometrySample>& odometry = ds.odometry();
  size_t next_odo = 0;
  constexpr double kOdometryLeadS = 0.03;  // odometry arrives before the image is processed
  std::string csv = csvHeader();
  RunTimes times;
  unsigned long unreadable = 0;
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  size_t i = first;
  for (; i < last && g_signal == 0; ++i) {
    MapperInput in;
    std::string problem;
    const FrameStatus load = loadFrame(ds, i, &in.frame, &problem);
    if (load != FrameStatus::kOk) {
      if (o.strict) {
        if (created) ::rmdir(o.out_dir.c_str());  // only if still empty
        throw std::runtime_error(problem + " (--strict)");
      }
      // Skipped and named; the run goes on.
      ++unreadable;
      mapper->noteRejected();
      MapperFrameResult bad;
      bad.slam.front_end.status = load;
      bad.problem = problem;
      std::fprintf(stderr, "%sframe %zu (t=%.6f) skipped: %s\n", progress ? "\n" : "", i, ds.pair(i).timestamp_s,
                   problem.c_str());
      csv += csvRow(i, ds.pair(i).timestamp_s, bad);
      continue;
    }
    if (undistorter.active()) {
      in.frame = makeFrame(in.frame.timestamp_s, undistorter.rectifyColour(in.frame.rgb),
                           undistorter.rectifyDepth(in.frame.depth));
    }
    in.camera = ds.camera();
    in.update_map = o.track_only == 0 || (i - first) % (o.track_only + 1) == 0;
    const double t = in.frame.timestamp_s;
    while (next_odo < odometry.size() && odometry[next_odo].t <= t + kOdometryLeadS) {
      const OdometryInsertResult ins = mapper->addOdometry(odometry[next_odo++]);
      if (ins.event != OdometryEvent::kNone) {
        std::fprintf(stderr, "%sodometry: %s\n", progress ? "\n" : "", ins.message.c_str());
      }
    }
    const MapperFrameResult r = mapper->process(in);
    printEvents(r, i, t, progress);
    csv += csvRow(i, t, r);
    if (r.processed()) {
      times.total_ms.push_back(r.slam.front_end.times.total_ms);
      times.pipeline_s += r.slam.front_end.times.total_ms / 1000.0;
      if (r.slam.front_end.tracked) times.tracking_ms.push_back(r.slam.front_end.times.tracking_ms);
    }
    if (progress) drawProgress(i - first + 1, n, times.total_ms.size() / std::max(1e-9, times.pipeline_s));
  }
  if (progress) std::fputc('\n', stderr);
  const bool interrupted = g_signal != 0;
  if (interrupted) {
    std::fprintf(stderr, "run_dataset: interrupted (signal %d) after %zu of %zu frames: writing what there is\n",
                 static_cast<int>(g_signal), i - first, n);
  }

  mapper->finishLoopClosure();
  MapSnapshot snapshot = mapper->snapshot(true, !o.ply_all);
  JsonObject json;
  summarise(o, *mapper, n, times, &json);
  std::vector<ExtraFile> extra_files = {{"frames.csv", csv}};
  if (const LoopCloser* lc = mapper->system() ? mapper->system()->loopCloser() : nullptr) {
    addLoopClosure(*lc, *mapper, &extra_files);
  }
  json.add("unreadable_frames", unreadable).add("complete", !interrupted);
  evaluateTrajectory(ds, snapshot.trajectory_map, &json);
  MapExportConfig exports = mapper->config().exports;
  if (snapshot.surfels.size() == 0) {
    std::fprintf(stderr, "run_dataset: the map is empty: no map.ply, map.bt or grid written\n");
    exports.write_ply = exports.write_octomap = exports.write_grid = false;
  }
  const SaveResult saved =
      saveMap(o.out_dir, snapshot, exports, withSummary(extra_files, json));
  if (!saved.success) throw std::runtime_error(saved.message);
  std::printf("wrote %s\n", saved.message.c_str());
  return interrupted ? 128 + static_cast<int>(g_signal) : 0;
}

}  // namespace

int main(int argc, char** argv) {
  return runTool("run_dataset", kUsage, [&] { return run(parseArgs(argc, argv)); });
}
