#include "groundfusion_sim/dataset_writer.h"

#include <octomap/OcTree.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/io/trajectory_io.h"
#include "groundfusion_sim/simulator.h"
#include "groundfusion_sim/world_truth.h"

namespace groundfusion {
namespace sim {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof(b), f, v);
  return b;
}

void writeBytes(const std::string& path, const std::vector<uchar>& bytes) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot write " + path);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("failed writing " + path);
}

void writeText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << text;
  if (!f) throw std::runtime_error("failed writing " + path);
}

std::string poseYaml(const SE3& T) {
  const Eigen::Quaterniond q = T.quaternion();
  const Eigen::Vector3d& p = T.translation();
  const Eigen::Matrix4d M = T.matrix();
  std::ostringstream o;
  o << std::setprecision(12);
  o << "  translation_m: [" << p.x() << ", " << p.y() << ", " << p.z() << "]\n";
  o << "  quaternion_xyzw: [" << q.x() << ", " << q.y() << ", " << q.z() << ", " << q.w() << "]\n";
  o << "  matrix_row_major: [";
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) o << (r || c ? ", " : "") << M(r, c);
  }
  o << "]\n";
  return o.str();
}

void progressBar(double fraction, long frames, double fps) {
  const int width = 40;
  const int filled = static_cast<int>(std::min(1.0, fraction) * width);
  std::fprintf(stderr, "\r[%s%s] %3d%%  frame %ld  %.1f fps ", std::string(filled, '#').c_str(),
               std::string(width - filled, '.').c_str(), static_cast<int>(fraction * 100.0), frames,
               fps);
  std::fflush(stderr);
}

}  // namespace

void writeFileAtomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  writeText(tmp, text);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename " + tmp + " to " + path);
  }
}

DatasetSummary writeDataset(const Scenario& scenario_in, const std::string& scenario_path,
                            const DatasetOptions& opt) {
  const auto t_start = Clock::now();
  if (opt.out_dir.empty()) throw std::runtime_error("writeDataset: empty output folder");
  std::string out = opt.out_dir;
  while (out.size() > 1 && out.back() == '/') out.pop_back();
  if (fs::exists(out) && !opt.overwrite) {
    throw std::runtime_error(out + " exists (remove it or pass --overwrite)");
  }
  const std::string tmp = out + ".tmp";
  std::error_code ec;
  fs::remove_all(tmp, ec);
  if (!fs::create_directories(tmp + "/rgb", ec) || !fs::create_directories(tmp + "/depth", ec)) {
    throw std::runtime_error("cannot create " + tmp + "/{rgb,depth}: " + ec.message());
  }

  Scenario sc = scenario_in;
  if (opt.override_seed) sc.seed = opt.seed;
  Simulator sim(sc);
  const PinholeCamera cam = sim.camera();
  const double depth_scale = 5000.0;
  const double frame_period = 1.0 / sc.camera.rate_hz;
  const double tick = 1.0 / sc.robot.physics_rate_hz;
  const bool has_script = !sc.drive.segments.empty();
  double end_s = opt.duration_s > 0.0 ? opt.duration_s : sc.duration_s;
  const bool end_fixed = end_s > 0.0;
  if (!end_fixed) end_s = opt.max_duration_s;
  const bool tty = opt.progress && isatty(STDERR_FILENO);

  DatasetSummary sum;
  std::string rgb_txt = "# color images\n# file: '" + sc.name + "' (groundfusion_sim)\n# timestamp filename\n";
  std::string depth_txt = "# depth maps\n# file: '" + sc.name + "' (groundfusion_sim)\n# timestamp filename\n";
  // Written by the core's TUM / odometry writers (the formats run_dataset reads).
  std::vector<StampedPose> gt, gt_base;
  std::vector<OdometrySample> odo_samples;
  std::string frames_txt;
  double last_odom_t = -1.0;
  double finish_t = -1.0;
  long frame = 0;
  std::vector<uchar> rgb_png, depth_png;
  const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 1};
  double last_progress = -1.0;

  while (true) {
    const double t = sim.timeS();
    const OdometryReading odo = sim.odometry();
    if (odo.t_s != last_odom_t) {
      last_odom_t = odo.t_s;
      odo_samples.push_back({odo.t_s, odo.x_m, odo.y_m, odo.yaw_rad});
      gt_base.push_back({t, sim.groundTruthBasePose()});
      ++sum.odometry_samples;
      if (has_script) {
        const auto cmd = sim.scriptedCommand();
        sim.setVelocityCommand(cmd.first, cmd.second);
        if (sim.scriptFinished() && finish_t < 0.0) {
          finish_t = t;
          if (!end_fixed) end_s = std::min(end_s, t + sc.settle_s);
        }
      }
    }
    if (t >= frame * frame_period - 0.5 * tick) {
      if (t > end_s + 0.5 * tick) break;
      const auto r0 = Clock::now();
      RenderedFrame f = sim.renderFrame();
      sum.render_s += std::chrono::duration<double>(Clock::now() - r0).count();
      const std::string stamp = fmt("%.6f", f.t_s);
      gt.push_back({f.t_s, sim.groundTruthCameraPose()});
      if (f.dropped) {
        frames_txt += std::to_string(f.index) + " " + stamp + "\n";
        ++sum.dropped;
      } else {
        cv::Mat bgr;
        cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
        cv::Mat d16(f.depth_m.size(), CV_16UC1);
        for (int v = 0; v < d16.rows; ++v) {
          const float* z = f.depth_m.ptr<float>(v);
          std::uint16_t* o = d16.ptr<std::uint16_t>(v);
          for (int u = 0; u < d16.cols; ++u) {
            o[u] = static_cast<std::uint16_t>(std::min(65535.0, std::round(z[u] * depth_scale)));
          }
        }
        bool ok_rgb = true, ok_depth = true;
#pragma omp parallel sections num_threads(2)
        {
#pragma omp section
          ok_rgb = cv::imencode(".png", bgr, rgb_png, png_params);
#pragma omp section
          ok_depth = cv::imencode(".png", d16, depth_png, png_params);
        }
        if (!ok_rgb || !ok_depth) throw std::runtime_error("PNG encoding failed at frame " + stamp);
        writeBytes(tmp + "/rgb/" + stamp + ".png", rgb_png);
        writeBytes(tmp + "/depth/" + stamp + ".png", depth_png);
        rgb_txt += stamp + " rgb/" + stamp + ".png\n";
        depth_txt += stamp + " depth/" + stamp + ".png\n";
      }
      ++frame;
      ++sum.frames;
      if (tty && (t - last_progress >= 0.5)) {
        last_progress = t;
        const double elapsed = std::chrono::duration<double>(Clock::now() - t_start).count();
        progressBar(end_fixed || finish_t >= 0 ? t / end_s : 0.0, frame, frame / std::max(elapsed, 1e-9));
      }
      if (opt.max_frames > 0 && frame >= opt.max_frames) break;
    }
    if (t >= opt.max_duration_s) break;
    sim.step(tick);
  }
  if (tty) std::fprintf(stderr, "\n");
  sum.duration_s = sim.timeS();
  sum.script_finished = sim.scriptFinished();

  std::ostringstream intr;
  const LensDistortion& lens = sim.distortion();
  intr << "# groundfusion_sim camera intrinsics (registered colour and depth, "
       << (lens.isZero() ? std::string("no distortion") : "lens distortion " + lens.toString()) << ")\n"
       << "# width height fx fy cx cy depth_scale" << (lens.isZero() ? "" : " distortion...") << "\n"
       << std::setprecision(12) << cam.width << " " << cam.height << " " << cam.fx << " " << cam.fy
       << " " << cam.cx << " " << cam.cy << " " << depth_scale;
  if (!lens.isZero()) {
    for (double k : lens.coefficients) intr << " " << k;
  }
  intr << "\n";
  std::ostringstream ext;
  const double d = 180.0 / M_PI;
  ext << "# Camera optical frame (z forward, x right, y down) in base_footprint: p_B = T_B_C * p_C.\n"
      << "# true: the mount used for rendering (nominal mount * mount error); nominal: as configured.\n"
      << std::setprecision(12) << "true_T_B_C:\n"
      << poseYaml(sim.cameraToBase()) << "nominal_T_B_C:\n"
      << poseYaml(sim.nominalCameraToBase()) << "camera_link_in_base_footprint:\n"
      << "  xyz_m: [" << sc.camera.mount_xyz_m.x() << ", " << sc.camera.mount_xyz_m.y() << ", "
      << sc.camera.mount_xyz_m.z() << "]\n  rpy_deg: [" << sc.camera.mount_rpy_rad.x() * d << ", "
      << sc.camera.mount_rpy_rad.y() * d << ", " << sc.camera.mount_rpy_rad.z() * d << "]\n"
      << "mount_error_in_camera_link:\n  xyz_m: [" << sc.camera.mount_error_xyz_m.x() << ", "
      << sc.camera.mount_error_xyz_m.y() << ", " << sc.camera.mount_error_xyz_m.z() << "]\n"
      << "  rpy_deg: [" << sc.camera.mount_error_rpy_rad.x() * d << ", "
      << sc.camera.mount_error_rpy_rad.y() * d << ", " << sc.camera.mount_error_rpy_rad.z() * d << "]\n";
  std::string frames_hdr = "# dropped camera frames (" + std::to_string(sum.dropped) + " of " +
                           std::to_string(sum.frames) + "): index timestamp\n";

  writeText(tmp + "/rgb.txt", rgb_txt);
  writeText(tmp + "/depth.txt", depth_txt);
  writeTrajectoryTum(tmp + "/groundtruth.txt", gt,
                     "ground truth trajectory of the camera optical frame, T_W_C in the world frame");
  writeTrajectoryTum(tmp + "/groundtruth_base.txt", gt_base,
                     "ground truth trajectory of base_footprint, T_W_B in the world frame");
  writeOdometry(tmp + "/odometry.txt", odo_samples,
                "Kobuki odometry of base_footprint in the odom frame (start pose = origin)");
  writeText(tmp + "/intrinsics.txt", intr.str());
  writeText(tmp + "/extrinsics.yaml", ext.str());
  writeText(tmp + "/frames.txt", frames_hdr + frames_txt);
  if (!sim.world().checkerboards.empty() && !gt_base.empty()) {
    // The boards' poses, also in the base frame at the start pose: what a user
    // measures for the known-board calibration (readExtrinsicYaml(file, name)
    // reads that pose).
    std::ostringstream cb;
    cb << "# Checkerboards of the world. Board frame (OpenCV object frame): origin at the\n"
       << "# first inner corner, x along a row (cols), y along a column (rows), z into the board.\n"
       << "# translation_m / quaternion_xyzw: the board in base_footprint at the robot's start\n"
       << "# pose (T_B0_board); world_translation_m / world_quaternion_xyzw: T_W_board.\n"
       << std::setprecision(12);
    const SE3 T_B0_W = gt_base.front().T.inverse();
    for (const Checkerboard& b : sim.world().checkerboards) {
      const SE3 T_B0_board = T_B0_W * b.T_W_board;
      const Eigen::Vector3d& pw = b.T_W_board.translation();
      const Eigen::Quaterniond qw = b.T_W_board.quaternion();
      cb << b.name << ":\n  cols: " << b.cols << "\n  rows: " << b.rows
         << "\n  square_size_m: " << b.square_size_m << "\n"
         << poseYaml(T_B0_board) << "  world_translation_m: [" << pw.x() << ", " << pw.y() << ", "
         << pw.z() << "]\n  world_quaternion_xyzw: [" << qw.x() << ", " << qw.y() << ", " << qw.z()
         << ", " << qw.w() << "]\n";
    }
    writeText(tmp + "/checkerboards.yaml", cb.str());
  }
  writeText(tmp + "/scenario.yaml", scenarioToYaml(sc, "world.yaml"));
  {
    std::ifstream w(sc.world_path, std::ios::binary);
    if (!w) throw std::runtime_error("cannot read " + sc.world_path);
    std::ostringstream ws;
    ws << w.rdbuf();
    writeText(tmp + "/world.yaml", ws.str());
  }
  (void)scenario_path;
  if (opt.world_truth) {
    const SceneMesh mesh = buildStaticScene(sim.world());
    const auto points = sampleWorldSurface(mesh, opt.point_spacing_m);
    writePly(tmp + "/world_points.ply", points);
    sum.world_points = points.size();
    std::unique_ptr<octomap::OcTree> tree(buildOccupancy(mesh, opt.occupancy_resolution_m, &sum.occupied_voxels));
    if (!tree->writeBinary(tmp + "/world_occupancy.bt")) {
      throw std::runtime_error("cannot write " + tmp + "/world_occupancy.bt");
    }
  }

  // Publish: rename the finished folder into place.
  if (fs::exists(out)) {
    const std::string old = out + ".old";
    fs::remove_all(old, ec);
    fs::rename(out, old);
    fs::rename(tmp, out);
    fs::remove_all(old, ec);
  } else {
    fs::rename(tmp, out);
  }
  sum.total_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  return sum;
}

}  // namespace sim
}  // namespace groundfusion
