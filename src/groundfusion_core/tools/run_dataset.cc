// run_dataset: the offline runner of the dense SLAM front end (tracking +
// surfel map) on a TUM-layout RGB-D sequence, real or simulated.
//
//   run_dataset DATASET_DIR OUT_DIR [--config FILE] [--start N] [--max-frames N]
//               [--no-ply] [--ply-stable-only] [--progress | --no-progress]
//               [--mode visual|odometry|fixed|adaptive|tight] [--fusion-config FILE]
//               [--track-only N]
//               [--extrinsic FILE[:BLOCK]]
//
// With --mode, the frames go through the SlamSystem (odometry.txt of the
// dataset fused with the visual estimate, failure detection and recovery);
// without it, through the visual front end alone.
//
// Writes OUT_DIR/trajectory.txt (TUM format, T_W_C of each accepted frame),
// OUT_DIR/map.ply (surfels with normals and colours), OUT_DIR/frames.csv (stage
// times and health per frame) and OUT_DIR/summary.json; prints a summary with
// frames per second and, when the dataset has ground truth, ATE and RPE.
// See doc/run_dataset.md. Exit status: 0 success, 1 bad data, 2 bad usage.
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <vector>

#include "groundfusion_core/eval/trajectory_eval.h"
#include "groundfusion_core/io/atomic_file.h"
#include "groundfusion_core/io/trajectory_io.h"
#include "groundfusion_core/io/tum_dataset.h"
#include "groundfusion_core/pipeline/config_yaml.h"
#include "groundfusion_core/pipeline/dense_slam_pipeline.h"
#include "groundfusion_core/system/slam_system.h"

namespace {

using namespace groundfusion;

constexpr char kUsage[] =
    "usage: run_dataset DATASET_DIR OUT_DIR [options]\n"
    "  DATASET_DIR          TUM layout: rgb.txt, depth.txt, intrinsics.txt [groundtruth.txt]\n"
    "  OUT_DIR              created if missing; gets trajectory.txt, map.ply, frames.csv,\n"
    "                       summary.json\n"
    "  --config FILE        tracker/map parameters (YAML, e.g. config/tracking.yaml);\n"
    "                       default: the built-in defaults (the same values)\n"
    "  --start N            skip the first N frames (default 0)\n"
    "  --max-frames N       process at most N frames (default: all)\n"
    "  --no-ply             do not write map.ply\n"
    "  --ply-stable-only    write only stable surfels to map.ply\n"
    "  --progress           always draw the progress bar (default: when stderr is a tty)\n"
    "  --no-progress        never draw it\n"
    "  --mode MODE          run the SlamSystem with odometry fusion: visual, odometry,\n"
    "                       fixed, adaptive or tight (needs odometry.txt in the dataset)\n"
    "  --fusion-config FILE fusion / odometry / recovery parameters (config/fusion.yaml)\n"
    "  --extrinsic FILE[:BLOCK]  camera-to-base T_B_C (calibration YAML); default: the\n"
    "                       dataset's extrinsics.yaml, block nominal_T_B_C (simulator)\n"
    "  --track-only N       with --mode: after each frame that updates the map, track\n"
    "                       the next N without updating it, as the live nodelet does\n"
    "                       when it falls behind (max_track_only_frames); default 0\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Options {
  std::string dataset, out_dir, config;
  std::string mode, fusion_config, extrinsic;
  long start = 0, max_frames = -1, track_only = 0;
  bool ply = true, ply_stable_only = false;
  int progress = -1;  // -1 auto
};

long parseCount(const std::string& opt, const char* text) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || v < 0) {
    throw UsageError(opt + " expects a non-negative integer, got '" + text + "'");
  }
  return v;
}

Options parseArgs(int argc, char** argv) {
  Options o;
  std::vector<std::string> pos;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) throw UsageError(a + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else if (a == "--config") {
      o.config = value();
    } else if (a == "--start") {
      o.start = parseCount(a, value());
    } else if (a == "--max-frames") {
      o.max_frames = parseCount(a, value());
    } else if (a == "--no-ply") {
      o.ply = false;
    } else if (a == "--ply-stable-only") {
      o.ply_stable_only = true;
    } else if (a == "--progress") {
      o.progress = 1;
    } else if (a == "--mode") {
      o.mode = value();
      try {
        fusionModeFromString(o.mode);  // validates early
      } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--mode: ") + e.what());
      }
    } else if (a == "--fusion-config") {
      o.fusion_config = value();
    } else if (a == "--extrinsic") {
      o.extrinsic = value();
    } else if (a == "--track-only") {
      o.track_only = parseCount(a, value());
    } else if (a == "--no-progress") {
      o.progress = 0;
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("unknown option '" + a + "'");
    } else {
      pos.push_back(a);
    }
  }
  if (pos.size() != 2) throw UsageError("expected DATASET_DIR and OUT_DIR");
  if (o.track_only > 0 && o.mode.empty()) throw UsageError("--track-only needs --mode");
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
         "planar,planar_correction_m,planar_correction_rad,floor_found,fusion_interval_periods\n";
}

std::string csvRow(size_t i, const FrameResult& r, const SystemFrameResult* sr) {
  const TrackingHealth& h = r.tracking.health;
  char buf[1024];
  std::snprintf(
      buf, sizeof(buf),
      "%zu,%.6f,%s,%s,%.3f,%.3f,%.3f,%.3f,%.3f,%d,%.4f,%d,%.6f,%.5f,%.6g,%.6g,%.6g,%s,%d,%d,%d,"
      "%d,%d,%d,%d,%d,%d,%d,%zu,%zu,%zu,%.2f,%s,%d,%.5f,%.6f,%d,%d,%.6f,%.7f,%d,%.3f\n",
      i, r.timestamp_s, toString(r.status), r.tracked ? toString(r.tracking.status) : "first",
      r.times.preprocess_ms, r.times.tracking_ms, r.times.fusion_ms, r.times.prediction_ms,
      r.times.total_ms, h.icp_inliers, h.icp_inlier_ratio, h.rgb_inliers, h.icp_rmse_m,
      h.rgb_rmse, h.final_error, h.min_eigenvalue, h.condition_number,
      h.weakAxesString().empty() ? "-" : ("\"" + h.weakAxesString() + "\"").c_str(),
      h.iterations[0], h.iterations[1], h.iterations[2], h.total_iterations, h.converged ? 1 : 0,
      r.fusion.fused, r.fusion.created, r.fusion.removed_outliers, r.fusion.removed_free_space,
      r.fusion.moved_inactive, r.map.active, r.map.inactive, r.map.stable_active,
      r.map.memory_bytes / 1048576.0, sr ? toString(sr->state) : "-", sr && sr->odometry_used ? 1 : 0,
      sr ? sr->fusion.weight : 0.0, sr ? sr->fusion.distance : 0.0,
      sr ? sr->fusion.degenerate_iterations : 0, sr && sr->fusion.planar ? 1 : 0,
      sr ? sr->fusion.planar_correction_m : 0.0, sr ? sr->fusion.planar_correction_rad : 0.0,
      sr && sr->floor_found ? 1 : 0, sr ? sr->fusion.interval_periods : 1.0);
  return buf;
}

int run(const Options& o) {
  TumDatasetConfig dc;
  const TumDataset ds = TumDataset::load(o.dataset, dc);
  DenseSlamConfig cfg;
  if (!o.config.empty()) cfg = loadDenseSlamConfig(o.config);
  cfg.camera = ds.camera();
  const DenseSlamPipeline probe_check(cfg);  // validates with the dataset's camera
  (void)probe_check;
  const size_t first = std::min<size_t>(o.start, ds.size());
  size_t last = ds.size();
  if (o.max_frames >= 0) last = std::min(last, first + static_cast<size_t>(o.max_frames));
  const size_t n = last - first;
  const bool progress = o.progress == 1 || (o.progress == -1 && ::isatty(2));

  // With --mode: the SlamSystem (odometry fusion, failure and recovery).
  std::unique_ptr<SlamSystem> system;
  if (!o.mode.empty()) {
    if (!ds.hasOdometry() && o.mode != "visual") {
      throw std::runtime_error(o.dataset + ": --mode " + o.mode + " needs odometry.txt");
    }
    SlamSystemConfig sc;
    sc.slam = cfg;
    if (!o.fusion_config.empty()) loadFusionConfig(o.fusion_config, &sc);
    sc.fusion.mode = fusionModeFromString(o.mode);
    const std::string ex_spec =
        o.extrinsic.empty() ? o.dataset + "/extrinsics.yaml:nominal_T_B_C" : o.extrinsic;
    const Extrinsic ex = readExtrinsicSpec(ex_spec);
    system = std::make_unique<SlamSystem>(sc, ex.T_parent_child);
    std::printf("run_dataset: SlamSystem, fusion mode %s, extrinsic from %s\n", o.mode.c_str(),
                ex_spec.c_str());
  }
  // Only once every input and parameter has been read: a bad config leaves no
  // empty output folder behind.
  if (::mkdir(o.out_dir.c_str(), 0755) != 0 && errno != EEXIST) {
    throw std::runtime_error(o.out_dir + ": cannot create the output folder: " +
                             std::strerror(errno));
  }
  const std::vector<OdometrySample>& odometry = ds.odometry();
  size_t next_odo = 0;
  constexpr double kOdometryLeadS = 0.03;  // odometry arrives before the image is processed

  DenseSlamPipeline pipeline(cfg);
  std::string csv = csvHeader();
  std::vector<double> total_ms, tracking_ms;
  int failures = 0, rejected = 0;
  double pipeline_s = 0.0, io_s = 0.0;
  std::printf("run_dataset: %s, %zu frames (of %zu), camera %s\n", o.dataset.c_str(), n,
              ds.size(), cfg.camera.toString().c_str());
  for (size_t i = first; i < last; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const RgbdFrame frame = ds.loadFrame(i);
    const auto t1 = std::chrono::steady_clock::now();
    SystemFrameResult sr;
    if (system) {
      while (next_odo < odometry.size() && odometry[next_odo].t <= frame.timestamp_s + kOdometryLeadS) {
        const OdometryInsertResult ins = system->addOdometry(odometry[next_odo++]);
        if (ins.event != OdometryEvent::kNone) {
          std::fprintf(stderr, "%sodometry: %s\n", progress ? "\n" : "", ins.message.c_str());
        }
      }
      const bool update_map = o.track_only == 0 || (i - first) % (o.track_only + 1) == 0;
      sr = system->processFrame(frame, update_map);
      for (const std::string& e : sr.events) {
        std::fprintf(stderr, "%sframe %zu (t=%.6f): %s\n", progress ? "\n" : "", i,
                     frame.timestamp_s, e.c_str());
      }
    }
    const FrameResult r = system ? sr.frame : pipeline.process(frame);
    io_s += std::chrono::duration<double>(t1 - t0).count();
    pipeline_s += r.times.total_ms / 1000.0;
    csv += csvRow(i, r, system ? &sr : nullptr);
    if (r.rejected()) {
      ++rejected;
      std::fprintf(stderr, "%sframe %zu (t=%.6f) skipped: %s\n", progress ? "\n" : "", i,
                   r.timestamp_s, r.message.c_str());
    } else {
      total_ms.push_back(r.times.total_ms);
      if (r.tracked) tracking_ms.push_back(r.times.tracking_ms);
      if (r.status == FrameStatus::kTrackingFailed && !system) {
        ++failures;
        std::fprintf(stderr, "%sframe %zu (t=%.6f): %s\n", progress ? "\n" : "", i,
                     r.timestamp_s, r.message.c_str());
      }
    }
    if (progress) drawProgress(i - first + 1, n, (i - first + 1) / std::max(1e-9, pipeline_s));
  }
  if (progress) std::fputc('\n', stderr);

  std::vector<StampedPose> est;
  if (system) {
    est = system->trajectory();
    failures = system->stats().failures;
  } else {
    for (const auto& e : pipeline.trajectory()) est.push_back({e.timestamp_s, e.T_W_C});
  }
  const SurfelMap& map = system ? system->map() : pipeline.map();
  writeTrajectoryTum(o.out_dir + "/trajectory.txt", est,
                     "groundfusion run_dataset: T_W_C of each frame, world = first camera");
  writeFileAtomically(o.out_dir + "/frames.csv", csv);
  if (o.ply) map.exportPly(o.out_dir + "/map.ply", o.ply_stable_only);

  const SurfelMapStats ms = map.stats();
  const double median = percentile(total_ms, 0.5), p90 = percentile(total_ms, 0.9);
  const double fps = total_ms.empty() ? 0.0 : total_ms.size() / std::max(1e-9, pipeline_s);
  std::ostringstream json;
  json.precision(9);
  json << "{\n  \"dataset\": \"" << o.dataset << "\",\n  \"frames\": " << n
       << ",\n  \"tracking_failures\": " << failures << ",\n  \"rejected_frames\": " << rejected
       << ",\n  \"fps\": " << fps << ",\n  \"median_ms\": " << median
       << ",\n  \"p90_ms\": " << p90 << ",\n  \"median_tracking_ms\": "
       << percentile(tracking_ms, 0.5) << ",\n  \"threads\": " << omp_get_max_threads()
       << ",\n  \"surfels_active\": " << ms.active << ",\n  \"surfels_inactive\": " << ms.inactive
       << ",\n  \"memory_mb\": " << ms.memory_bytes / 1048576.0;
  std::printf("frames: %zu processed, %d tracking failures, %d rejected\n", n, failures, rejected);
  if (system) {
    const SlamSystemStats& st = system->stats();
    std::printf("fusion %s: %d failures, %d recoveries, %d frames lost (%d fused at the odometry "
                "pose), %d frames without odometry, %d odometry events\n",
                o.mode.c_str(), st.failures, st.recoveries, st.frames_lost,
                st.frames_fused_at_odometry, st.odometry_unavailable, st.odometry_events);
    if (system->fusionConfig().planar_weight > 0.0) {
      const FloorNormalEstimator& fl = system->floorNormal();
      const Eigen::Vector3d n = fl.normal();
      std::printf("planar constraint (weight %.2f): floor found in %d frames (%d refused), normal "
                  "(%.5f, %.5f, %.5f), camera %.4f m above it\n",
                  system->fusionConfig().planar_weight, st.floor_fits, st.floor_refused, n.x(),
                  n.y(), n.z(), fl.heightM());
    }
    json << ",\n  \"mode\": \"" << o.mode << "\",\n  \"recoveries\": " << st.recoveries
         << ",\n  \"frames_lost\": " << st.frames_lost << ",\n  \"frames_fused_at_odometry\": "
         << st.frames_fused_at_odometry << ",\n  \"floor_fits\": "
         << st.floor_fits;
  }
  std::printf("time per frame (pipeline, excl. image loading %.1f ms/frame): median %.2f ms, "
              "p90 %.2f ms, %.1f fps on %d threads\n",
              n ? 1000.0 * io_s / n : 0.0, median, p90, fps, omp_get_max_threads());
  std::printf("map: %zu active (%zu stable) + %zu inactive surfels, %.1f MB\n", ms.active,
              ms.stable_active, ms.inactive, ms.memory_bytes / 1048576.0);

  const std::vector<StampedPose> gt = ds.groundTruthAtPairs();
  if (!gt.empty() && est.size() >= 3) {
    const AssociatedTrajectories a = associateTrajectories(gt, est);
    if (a.size() >= 3) {
      const AteResult ate = computeAte(a);
      std::printf("ATE (SE3-aligned, %zu poses): rmse %.4f m, mean %.4f m, max %.4f m\n",
                  a.size(), ate.translation_m.rmse, ate.translation_m.mean, ate.translation_m.max);
      json << ",\n  \"ate_rmse_m\": " << ate.translation_m.rmse
           << ",\n  \"ate_max_m\": " << ate.translation_m.max;
      const RpeResult rpe = computeRpe(a.reference, a.estimate, RpeConfig());
      std::printf("RPE (1 frame): rmse %.4f m, %.3f deg\n", rpe.translation_m.rmse,
                  rpe.rotation_deg.rmse);
      json << ",\n  \"rpe_frame_rmse_m\": " << rpe.translation_m.rmse
           << ",\n  \"rpe_frame_rmse_deg\": " << rpe.rotation_deg.rmse;
      const std::vector<double> path = accumulatedDistances(a.reference);
      const double length = path.back();
      json << ",\n  \"path_length_m\": " << length;
      if (length >= 2.0) {
        RpeConfig c;
        c.delta = 1.0;
        c.delta_unit = RpeDeltaUnit::kMeters;
        const RpeResult d = computeRpe(a.reference, a.estimate, c);
        std::printf("RPE (1 m of path, %zu pairs): rmse %.4f m, drift mean %.3f %% rmse %.3f %%\n",
                    d.pairs.size(), d.translation_m.rmse, d.drift_percent.mean,
                    d.drift_percent.rmse);
        json << ",\n  \"rpe_1m_rmse_m\": " << d.translation_m.rmse
             << ",\n  \"drift_percent_mean\": " << d.drift_percent.mean
             << ",\n  \"drift_percent_rmse\": " << d.drift_percent.rmse;
      }
      // End-to-end drift over the whole path (translation error of the last
      // pose relative to the first, divided by the path length).
      const SE3 E = (a.reference.front().T.inverse() * a.reference.back().T).inverse() *
                    (a.estimate.front().T.inverse() * a.estimate.back().T);
      if (length > 0.0) {
        std::printf("end-to-end drift: %.4f m over %.2f m of path (%.3f %%)\n",
                    E.translation().norm(), length, 100.0 * E.translation().norm() / length);
        json << ",\n  \"end_drift_percent\": " << 100.0 * E.translation().norm() / length;
      }
    }
  } else {
    std::printf("no ground truth: ATE/RPE not computed\n");
  }
  json << "\n}\n";
  writeFileAtomically(o.out_dir + "/summary.json", json.str());
  std::printf("wrote %s/{trajectory.txt,frames.csv,summary.json%s}\n", o.out_dir.c_str(),
              o.ply ? ",map.ply" : "");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  try {
    o = parseArgs(argc, argv);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "run_dataset: %s\n%s", e.what(), kUsage);
    return 2;
  }
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "run_dataset: %s\n", e.what());
    return 1;
  }
}
