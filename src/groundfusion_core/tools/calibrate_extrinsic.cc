// calibrate_extrinsic: the camera-to-base extrinsic T_B_C from a recorded
// dataset (TUM RGB-D layout plus odometry.txt) of the robot in front of a
// checkerboard (calibration/extrinsic_calibration.h has the method).
//
// The views are taken where the base stands still (odometry: less than 1 mm
// and 0.05 deg of motion in the 0.3 s around the image), a few per stop; the
// board is detected in each, and the floor is fitted in its depth.
//
//   calibrate_extrinsic DATASET OUT.yaml [--method hand_eye|known_board]
//       [--board COLSxROWS] [--square M] [--board-pose FILE:NAME] [--initial FILE[:BLOCK]]
//       [--views-per-stop N] [--max-time S] [--no-floor] [--compare FILE:BLOCK]
//
// Exit status: 0 on success, 1 for unreadable inputs or a failed calibration,
// 2 for bad arguments. OUT.yaml is written atomically, and only on success.
#include <climits>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "groundfusion_core/calibration/extrinsic_calibration.h"
#include "groundfusion_core/io/command_line.h"
#include "groundfusion_core/io/dataset_error.h"
#include "groundfusion_core/io/tum_dataset.h"
#include "groundfusion_core/odometry/camera_odometry.h"
#include "groundfusion_core/odometry/odometry_buffer.h"

namespace {

namespace gf = groundfusion;
using gf::UsageError;

constexpr char kUsage[] =
    "usage: calibrate_extrinsic DATASET OUT.yaml [options]\n"
    "  DATASET             TUM RGB-D folder with odometry.txt (base poses in the odom frame)\n"
    "  OUT.yaml            the extrinsic T_B_C and the calibration's residuals (atomically)\n"
    "  --method M          hand_eye (default: board fixed anywhere, robot at several poses) or\n"
    "                      known_board (the paper's: the board's pose in the base frame given)\n"
    "  --board CxR         inner corners, columns x rows (default 8x6)\n"
    "  --square M          square size in metres (default 0.05)\n"
    "  --board-pose F:NAME known_board: the board in the base frame at the first view, the\n"
    "                      block NAME of F (translation_m, rotation_xyzw or quaternion_xyzw);\n"
    "                      the simulator writes DATASET/checkerboards.yaml\n"
    "  --initial F[:BLOCK] start value and weak prior (default: DATASET/extrinsics.yaml:nominal_T_B_C\n"
    "                      when present, else calibration/camera_to_base.yaml)\n"
    "  --views-per-stop N  views taken at each stop, 5 frames apart (default 5)\n"
    "  --max-time S        use the images of the first S seconds only (default: all)\n"
    "  --no-floor          do not use the floor in the depth images\n"
    "  --compare F:BLOCK   also print the difference to this extrinsic (e.g. the simulator's\n"
    "                      DATASET/extrinsics.yaml:true_T_B_C)\n";

struct Args {
  std::string dataset, out;
  gf::CalibrationMethod method = gf::CalibrationMethod::kHandEye;
  gf::CheckerboardSpec board;
  std::string board_pose, initial, compare;
  int views_per_stop = 5;
  double max_time_s = -1.0;
  bool floor = true;
};

Args parse(int argc, char** argv) {
  Args a;
  std::vector<std::string> pos;
  gf::CommandLine cli("calibrate_extrinsic", kUsage);
  cli.option("--method", [&](const std::string& v) { a.method = gf::calibrationMethodFromString(v); })
      .option("--board",
              [&](const std::string& v) {
                const size_t x = v.find('x');
                if (x == std::string::npos) {
                  throw UsageError("--board: expected COLSxROWS, got '" + v + "'");
                }
                auto side = [](const std::string& n) {
                  return static_cast<int>(gf::CommandLine::parseInteger("--board", n, 1, INT_MAX));
                };
                a.board.cols = side(v.substr(0, x));
                a.board.rows = side(v.substr(x + 1));
              })
      .number("--square", &a.board.square_size_m)
      .string("--board-pose", &a.board_pose)
      .string("--initial", &a.initial)
      .string("--compare", &a.compare)
      .integer("--views-per-stop", &a.views_per_stop, 1, INT_MAX)
      .number("--max-time", &a.max_time_s)
      .flag("--no-floor", &a.floor, false)
      .positionals(&pos, 2, 2, "DATASET and OUT.yaml");
  cli.parse(argc, argv);
  a.dataset = pos[0];
  a.out = pos[1];
  try {
    a.board.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (a.method == gf::CalibrationMethod::kKnownBoard && a.board_pose.empty()) {
    throw UsageError("--method known_board needs --board-pose FILE:NAME (the board in the base frame)");
  }
  if (a.method == gf::CalibrationMethod::kHandEye && !a.board_pose.empty()) {
    throw UsageError("--board-pose is for --method known_board (hand_eye solves the board's pose)");
  }
  return a;
}

bool fileExists(const std::string& p) {
  std::FILE* f = std::fopen(p.c_str(), "r");
  if (f) std::fclose(f);
  return f != nullptr;
}

int run(const Args& a) {
  gf::TumDatasetConfig dc;
  dc.load_groundtruth = false;
  const gf::TumDataset ds = gf::TumDataset::load(a.dataset, dc);
  if (!ds.hasOdometry()) {
    throw gf::DatasetError(a.dataset + "/odometry.txt", "missing (the base poses are needed)");
  }
  gf::ExtrinsicCalibrationConfig cfg;
  cfg.method = a.method;
  cfg.use_floor = a.floor;
  std::string initial = a.initial;
  if (initial.empty()) {
    initial = fileExists(a.dataset + "/extrinsics.yaml") ? a.dataset + "/extrinsics.yaml:nominal_T_B_C"
                                                         : "calibration/camera_to_base.yaml";
  }
  const gf::Extrinsic init = gf::readExtrinsicSpec(initial);
  cfg.T_B_C_initial = init.T_parent_child;
  if (!a.board_pose.empty()) cfg.T_B_board = gf::readExtrinsicSpec(a.board_pose).T_parent_child;

  gf::OdometryBufferConfig oc;
  oc.buffer_length_s = 1e9;
  gf::OdometryBuffer odo(oc);
  for (const gf::OdometrySample& s : ds.odometry()) odo.insert(s);

  gf::ViewSelectorConfig sc;
  sc.views_per_stop = a.views_per_stop;
  gf::CalibrationViewSelector selector(sc);
  std::vector<gf::BoardView> views;
  int not_detected = 0, no_floor = 0;
  std::string floor_message, board_message;
  for (size_t i = 0; i < ds.size(); ++i) {
    const double t = ds.pair(i).timestamp_s;
    if (a.max_time_s >= 0.0 && t > ds.pair(0).timestamp_s + a.max_time_s) break;
    gf::SE3 T_O_B;
    const int stop = selector.consider(static_cast<long>(i), t, odo, &T_O_B);
    if (stop < 0) continue;
    const gf::RgbdFrame f = ds.loadFrame(i);
    cv::Mat bgr;
    cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
    gf::BoardView v;
    std::string why, floor_why;
    if (!gf::makeBoardView(bgr, a.floor ? f.depth : cv::Mat(), t, T_O_B, stop, a.board, ds.camera(),
                           cfg.T_B_C_initial, &v, &why, &floor_why)) {
      if (not_detected++ == 0) board_message = why;
      continue;
    }
    if (a.floor && !v.has_floor && no_floor++ == 0) floor_message = floor_why;
    views.push_back(v);
    selector.accepted(static_cast<long>(i));
  }
  const int stops = selector.stops();
  std::printf("%s: %zu frames, %d stops, %zu board views (%d stationary frames without the board, "
              "%d views without a floor fit)\n",
              a.dataset.c_str(), ds.size(), stops, views.size(), not_detected, no_floor);
  if (not_detected > 0) std::printf("  board: %s\n", board_message.c_str());
  if (no_floor > 0) std::printf("  floor fit: %s\n", floor_message.c_str());
  const gf::ExtrinsicCalibrationResult res =
      gf::calibrateExtrinsic(views, a.board, ds.camera(), cfg);
  if (!res.ok) {
    std::fprintf(stderr, "calibrate_extrinsic: calibration failed: %s\n", res.message.c_str());
    return 1;
  }
  std::printf("%s\n", res.message.c_str());
  const double deg = 180.0 / M_PI;
  const Eigen::Vector3d tc = res.T_B_C.translation();
  std::printf("T_B_C: camera at (%.4f, %.4f, %.4f) m in the base frame; 1-sigma x/y/z %.2f / %.2f / "
              "%.2f mm, roll/pitch/yaw %.3f / %.3f / %.3f deg\n",
              tc.x(), tc.y(), tc.z(), res.sigma[0] * 1e3, res.sigma[1] * 1e3, res.sigma[2] * 1e3,
              res.sigma[3] * deg, res.sigma[4] * deg, res.sigma[5] * deg);
  double dt, da;
  gf::extrinsicDifference(cfg.T_B_C_initial, res.T_B_C, &dt, &da);
  std::printf("change from the initial extrinsic (%s): %.2f mm, %.3f deg\n", initial.c_str(), dt * 1e3,
              da * deg);
  if (!a.compare.empty()) {
    const gf::SE3 ref = gf::readExtrinsicSpec(a.compare).T_parent_child;
    gf::extrinsicDifference(ref, res.T_B_C, &dt, &da);
    const Eigen::Matrix<double, 6, 1> e = gf::extrinsicError(res.T_B_C, ref);
    std::printf("error against %s: %.2f mm (x/y/z %+.2f / %+.2f / %+.2f mm), %.3f deg (about base "
                "x/y/z %+.3f / %+.3f / %+.3f deg)\n",
                a.compare.c_str(), dt * 1e3, e[0] * 1e3, e[1] * 1e3, e[2] * 1e3, da * deg, e[3] * deg,
                e[4] * deg, e[5] * deg);
    gf::extrinsicDifference(ref, cfg.T_B_C_initial, &dt, &da);
    std::printf("(the initial extrinsic was %.2f mm, %.3f deg off)\n", dt * 1e3, da * deg);
  }
  const gf::Extrinsic out = gf::calibratedExtrinsic(res, cfg, init.parent_frame, init.child_frame,
                                                    "calibrate_extrinsic on " + a.dataset + ":");
  gf::writeExtrinsicYaml(a.out, out);
  std::printf("wrote %s\n", a.out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return gf::runTool("calibrate_extrinsic", kUsage, [&] { return run(parse(argc, argv)); });
}
