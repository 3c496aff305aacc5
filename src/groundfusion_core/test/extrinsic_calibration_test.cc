// Camera-to-base calibration: synthetic views with a known mount, the two
// methods, what planar motion cannot determine, board detection on a rendered
// image, and bad input.
#include "groundfusion_core/calibration/extrinsic_calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

namespace groundfusion {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Matrix3d rpy(double r, double p, double y) {
  return (Eigen::AngleAxisd(y, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(p, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// The simulator's nominal mount: camera_link 1.6 m up, pitched 25 deg down;
// optical frame z forward, x right, y down.
SE3 nominalMount() {
  Eigen::Matrix3d R_link_opt;
  R_link_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return SE3(rpy(0, 25 * kDeg, 0) * R_link_opt, Eigen::Vector3d(0, 0, 1.6));
}

// office_loop's mount error, applied in camera_link.
SE3 trueMount() {
  const SE3 n = nominalMount();
  Eigen::Matrix3d R_link_opt;
  R_link_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const SE3 link(rpy(0, 25 * kDeg, 0), Eigen::Vector3d(0, 0, 1.6));
  const SE3 err(rpy(0.4 * kDeg, -0.6 * kDeg, 0.3 * kDeg), Eigen::Vector3d(0.008, -0.005, 0.004));
  (void)n;
  return link * err * SE3(R_link_opt, Eigen::Vector3d::Zero());
}

PinholeCamera kinect() { return PinholeCamera(); }

// A board on a wall 2.2 m ahead of the start pose (x forward), its centre
// 1.0 m up, facing the robot: board x = -base y (right in the image), board
// y = -z (down), board z = +x (into the wall).
SE3 boardInOdom(const CheckerboardSpec& b) {
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d centre(2.2, 0.0, 1.0);
  const Eigen::Vector3d half(0.5 * (b.cols - 1) * b.square_size_m, 0.5 * (b.rows - 1) * b.square_size_m, 0);
  return SE3(R, centre - R * half);
}

// A view from the base pose T_O_B; the odometry reports `odometry` (default:
// the true pose).
BoardView makeView(const SE3& T_O_B, const SE3& X, const SE3& Y, const CheckerboardSpec& b,
                   double noise_px, std::mt19937* rng, bool floor = true,
                   const SE3* odometry = nullptr) {
  std::normal_distribution<double> n(0.0, noise_px);
  const PinholeCamera cam = kinect();
  BoardView v;
  v.T_O_B = odometry ? *odometry : T_O_B;
  const SE3 T_C_board = X.inverse() * T_O_B.inverse() * Y;
  for (const Eigen::Vector3d& p : b.objectPoints()) {
    const Eigen::Vector3d c = T_C_board * p;
    v.corners_px.emplace_back(cam.fx * c.x() / c.z() + cam.cx + n(*rng),
                              cam.fy * c.y() / c.z() + cam.cy + n(*rng));
  }
  if (floor) {
    v.has_floor = true;
    v.floor_normal_C = X.rotation().transpose() * Eigen::Vector3d::UnitZ();
    v.floor_height_m = X.translation().z();
  }
  return v;
}

// Seven stops as in config/scenarios/calibration.yaml: three headings,
// 0.5 m forward, three headings.
std::vector<SE3> calibrationDrive(bool translate) {
  std::vector<SE3> poses;
  for (double x : {0.0, translate ? 0.5 : 0.0}) {
    for (double yaw : {0.0, 20.0, -20.0}) poses.push_back(SE3::fromXYYaw(x, 0.0, yaw * kDeg));
  }
  poses.push_back(SE3::fromXYYaw(translate ? 0.5 : 0.0, 0.0, 10 * kDeg));
  return poses;
}

void expectNear(const SE3& a, const SE3& b, double mm, double deg) {
  double dt, da;
  extrinsicDifference(a, b, &dt, &da);
  EXPECT_LT(dt * 1e3, mm);
  EXPECT_LT(da / kDeg, deg);
}

// Each degree of freedom of the estimate within k posterior sigmas of the truth.
void expectWithinSigmas(const ExtrinsicCalibrationResult& r, const SE3& truth, double k) {
  const Eigen::Matrix<double, 6, 1> e = extrinsicError(r.T_B_C, truth);
  for (int i = 0; i < 6; ++i) EXPECT_LT(std::abs(e[i]), k * r.sigma[i]) << "degree of freedom " << i;
}

TEST(ExtrinsicCalibrationTest, HandEyeWithTheFloorRecoversTheMount) {
  const CheckerboardSpec b;
  const SE3 X = trueMount(), Y = boardInOdom(b);
  std::mt19937 rng(7);
  std::vector<BoardView> views;
  for (const SE3& T : calibrationDrive(true)) {
    for (int k = 0; k < 3; ++k) views.push_back(makeView(T, X, Y, b, 0.2, &rng));
  }
  ExtrinsicCalibrationConfig c;
  c.T_B_C_initial = nominalMount();
  c.model_odometry_noise = false;  // the odometry is exact here
  const ExtrinsicCalibrationResult r = calibrateExtrinsic(views, b, kinect(), c);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.stops, static_cast<int>(views.size()));  // no stop ids: one view, one stop
  EXPECT_EQ(r.views_used, static_cast<int>(views.size()));
  EXPECT_EQ(r.views_rejected, 0);
  EXPECT_TRUE(r.unobserved.empty()) << r.message;
  // The nominal mount is 10 mm and 0.8 deg off; the calibration within 1 mm, 0.03 deg.
  double dt0, da0;
  extrinsicDifference(X, nominalMount(), &dt0, &da0);
  EXPECT_GT(dt0 * 1e3, 9.0);
  expectNear(r.T_B_C, X, 1.0, 0.03);
  expectWithinSigmas(r, X, 4.0);
  expectNear(r.T_O_board, Y, 2.0, 0.05);
  EXPECT_LT(r.reprojection_rms_px, 0.3);
  EXPECT_GT(r.reprojection_rms_px, 0.1);  // the noise is left in the residuals, not fitted away
}

TEST(ExtrinsicCalibrationTest, TurningInPlaceLeavesTheYawUnobservedAndSaysSo) {
  // All base motions are rotations about the base's own z axis: the whole
  // mount may turn about it (yaw, and the direction of the horizontal offset).
  const CheckerboardSpec b;
  const SE3 X = trueMount(), Y = boardInOdom(b);
  std::mt19937 rng(8);
  std::vector<BoardView> views;
  for (const SE3& T : calibrationDrive(false)) views.push_back(makeView(T, X, Y, b, 0.2, &rng));
  ExtrinsicCalibrationConfig c;
  c.T_B_C_initial = nominalMount();
  const ExtrinsicCalibrationResult r = calibrateExtrinsic(views, b, kinect(), c);
  ASSERT_TRUE(r.ok) << r.message;
  const auto has = [&](const char* n) {
    return std::find(r.unobserved.begin(), r.unobserved.end(), n) != r.unobserved.end();
  };
  EXPECT_TRUE(has("yaw")) << r.message;
  EXPECT_FALSE(has("z"));  // the floor gives the height,
  EXPECT_FALSE(has("roll"));
  EXPECT_FALSE(has("pitch"));  // and the tilt
  EXPECT_NE(r.message.find("yaw"), std::string::npos);
}

TEST(ExtrinsicCalibrationTest, WithoutTheFloorPlanarMotionLeavesTheHeightUnobserved) {
  const CheckerboardSpec b;
  const SE3 X = trueMount(), Y = boardInOdom(b);
  std::mt19937 rng(9);
  std::vector<BoardView> views;
  for (const SE3& T : calibrationDrive(true)) views.push_back(makeView(T, X, Y, b, 0.2, &rng, false));
  ExtrinsicCalibrationConfig c;
  c.T_B_C_initial = nominalMount();
  c.model_odometry_noise = false;
  const ExtrinsicCalibrationResult r = calibrateExtrinsic(views, b, kinect(), c);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.floor_views, 0);
  ASSERT_EQ(r.unobserved.size(), 1u) << r.message;
  EXPECT_EQ(r.unobserved[0], "z");
  // The rest is found: rotation and horizontal position.
  double da;
  extrinsicDifference(X, r.T_B_C, nullptr, &da);
  EXPECT_LT(da / kDeg, 0.05);
  EXPECT_LT((r.T_B_C.translation() - X.translation()).head<2>().norm(), 0.002);
}

TEST(ExtrinsicCalibrationTest, OdometryErrorIsModelledNotPutIntoTheMount) {
  // The odometry's yaw walks (the gyro's angle random walk, 3 s between
  // stops) and its position slips; five views per stop.
  const CheckerboardSpec b;
  const SE3 X = trueMount(), Y = boardInOdom(b);
  std::mt19937 rng(12);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<BoardView> views;
  double yaw_err = 0.0, x_err = 0.0, y_err = 0.0;
  int stop = 0;
  for (const SE3& T : calibrationDrive(true)) {
    if (stop > 0) {
      yaw_err += 0.0015 * std::sqrt(3.0) * unit(rng);
      x_err += 0.001 * unit(rng);
      y_err += 0.001 * unit(rng);
    }
    const SE3 odo = SE3::fromXYYaw(x_err, y_err, yaw_err) * T;
    for (int k = 0; k < 5; ++k) {
      BoardView v = makeView(T, X, Y, b, 0.2, &rng, true, &odo);
      v.stamp_s = 3.0 * stop + 0.2 * k;
      v.stop = stop;
      views.push_back(v);
    }
    ++stop;
  }
  ExtrinsicCalibrationConfig c;
  c.T_B_C_initial = nominalMount();
  const ExtrinsicCalibrationResult r = calibrateExtrinsic(views, b, kinect(), c);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.stops, 7);
  EXPECT_GT(r.max_stop_correction_rad, 0.001);  // the walk was found
  expectWithinSigmas(r, X, 4.0);
  double dt, da;
  extrinsicDifference(X, r.T_B_C, &dt, &da);
  // Trusting the odometry puts its error into the mount.
  c.model_odometry_noise = false;
  const ExtrinsicCalibrationResult exact = calibrateExtrinsic(views, b, kinect(), c);
  ASSERT_TRUE(exact.ok) << exact.message;
  double dt_exact, da_exact;
  extrinsicDifference(X, exact.T_B_C, &dt_exact, &da_exact);
  EXPECT_LT(dt, 0.5 * dt_exact) << dt << " m against " << dt_exact;
  EXPECT_GT(exact.reprojection_rms_px, 2.0 * r.reprojection_rms_px);
}

TEST(ExtrinsicCalibrationTest, KnownBoardFromOneStopIsThePapersMethod) {
  // The board's pose in the base frame measured; the robot stands still.
  const CheckerboardSpec b;
  const SE3 X = trueMount(), Y = boardInOdom(b);
  std::mt19937 rng(10);
  std::vector<BoardView> views;
  for (int k = 0; k < 30; ++k) views.push_back(makeView(SE3(), X, Y, b, 0.2, &rng, false));
  ExtrinsicCalibrationConfig c;
  c.method = CalibrationMethod::kKnownBoard;
  c.T_B_board = Y;  // odom = base at the first view
  c.T_B_C_initial = nominalMount();
  // One view, the prior made negligible: the paper's formula
  // T_B_C = T_B_board * T_C_board^-1.
  const BoardPose bp = solveBoardPose(views[0].corners_px, b, kinect());
  ASSERT_TRUE(bp.ok) << bp.message;
  ExtrinsicCalibrationConfig c1 = c;
  c1.min_views = 1;
  c1.prior_translation_sigma_m = c1.prior_rotation_sigma_rad = 100.0;
  const ExtrinsicCalibrationResult one = calibrateExtrinsic({views[0]}, b, kinect(), c1);
  ASSERT_TRUE(one.ok) << one.message;
  expectNear(one.T_B_C, Y * bp.T_C_board.inverse(), 0.01, 0.001);
  // At 2.2 m from a 35 x 25 cm board one view is good to a few cm along the
  // viewing ray; 30 views average that down, and the reported sigmas say how far.
  const ExtrinsicCalibrationResult r = calibrateExtrinsic(views, b, kinect(), c);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_TRUE(r.unobserved.empty()) << r.message;
  expectNear(r.T_O_board, Y, 1e-9, 1e-9);  // given, not solved
  expectWithinSigmas(r, X, 4.0);
  EXPECT_LT(r.sigma[0], one.sigma[0] / 4.0);  // 30 views: ~1 / sqrt(30) of one
  expectNear(r.T_B_C, X, 6.0, 0.15);
}

// A board image through a camera pose: each pixel looks up the board plane.
cv::Mat renderBoard(const CheckerboardSpec& b, const SE3& T_C_board, const PinholeCamera& cam) {
  cv::Mat img(cam.height, cam.width, CV_8UC1, cv::Scalar(128));
  const SE3 T_board_C = T_C_board.inverse();
  const double s = b.square_size_m;
  const int ss = 4;  // 4 x 4 supersampling
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      int sum = 0;
      for (int k = 0; k < ss * ss; ++k) {
        const Eigen::Vector3d ray((u + (k % ss + 0.5) / ss - 0.5 - cam.cx) / cam.fx,
                                  (v + (k / ss + 0.5) / ss - 0.5 - cam.cy) / cam.fy, 1.0);
        const Eigen::Vector3d o = T_board_C.translation(), d = T_board_C.rotation() * ray;
        const double lam = -o.z() / d.z();
        const Eigen::Vector3d p = o + lam * d;
        // Squares from -1 to cols (rows): the inner corners are 0..cols-1; a
        // white margin of one square.
        const double gx = p.x() / s + 1.0, gy = p.y() / s + 1.0;
        int val = 128;
        if (lam > 0 && gx >= -1 && gy >= -1 && gx < b.cols + 2 && gy < b.rows + 2) {
          if (gx < 0 || gy < 0 || gx >= b.cols + 1 || gy >= b.rows + 1) {
            val = 230;
          } else {
            val = ((static_cast<int>(gx) + static_cast<int>(gy)) % 2) ? 230 : 25;
          }
        }
        sum += val;
      }
      img.at<uint8_t>(v, u) = static_cast<uint8_t>(sum / (ss * ss));
    }
  }
  return img;
}

TEST(ExtrinsicCalibrationTest, DetectsARenderedBoardAndSolvesItsPose) {
  const CheckerboardSpec b;
  const PinholeCamera cam = kinect();
  const SE3 X = trueMount();
  const SE3 T_C_board = X.inverse() * boardInOdom(b);
  const cv::Mat img = renderBoard(b, T_C_board, cam);
  const CheckerboardDetection d = detectCheckerboard(img, b);
  ASSERT_TRUE(d.ok) << d.message;
  ASSERT_EQ(d.corners_px.size(), 48u);
  // Canonical order: the first corner is the top left one, rows run right.
  EXPECT_LT(d.corners_px[0].x(), d.corners_px[7].x());
  EXPECT_LT(d.corners_px[0].y(), d.corners_px[40].y());
  const BoardPose bp = solveBoardPose(d.corners_px, b, cam);
  ASSERT_TRUE(bp.ok) << bp.message;
  EXPECT_LT(bp.rms_px, 0.3);
  expectNear(bp.T_C_board, T_C_board, 3.0, 0.3);
  // The same board seen upside down (camera rolled 180 deg) is still ordered
  // from the image's top left.
  const SE3 roll(rpy(0, 0, M_PI), Eigen::Vector3d::Zero());
  const CheckerboardDetection d2 = detectCheckerboard(renderBoard(b, roll * T_C_board, cam), b);
  ASSERT_TRUE(d2.ok) << d2.message;
  EXPECT_LT(d2.corners_px[0].x(), d2.corners_px[7].x());
  EXPECT_LT(d2.corners_px[0].y(), d2.corners_px[40].y());
  // BGR works as grey.
  cv::Mat bgr;
  cv::cvtColor(img, bgr, cv::COLOR_GRAY2BGR);
  EXPECT_TRUE(detectCheckerboard(bgr, b).ok);
}

TEST(ExtrinsicCalibrationTest, BadInputIsNamedAndDropped) {
  const CheckerboardSpec b;
  // Images: empty, wrong type, no board.
  EXPECT_NE(detectCheckerboard(cv::Mat(), b).message.find("empty"), std::string::npos);
  const CheckerboardDetection f = detectCheckerboard(cv::Mat(480, 640, CV_32FC1, cv::Scalar(0.5)), b);
  EXPECT_FALSE(f.ok);
  EXPECT_NE(f.message.find("8-bit"), std::string::npos);
  EXPECT_NE(detectCheckerboard(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)), b).message.find("no 8x6"),
            std::string::npos);
  // Boards and configurations.
  CheckerboardSpec sq;
  sq.cols = sq.rows = 6;
  EXPECT_THROW(sq.validate(), std::invalid_argument);
  CheckerboardSpec neg;
  neg.square_size_m = -0.05;
  EXPECT_THROW(neg.validate(), std::invalid_argument);
  ExtrinsicCalibrationConfig bad;
  bad.corner_sigma_px = 0.0;
  try {
    bad.validate();
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("corner_sigma_px"), std::string::npos);
  }
  EXPECT_THROW(calibrationMethodFromString("tsai"), std::invalid_argument);
  // Views: wrong corner count, NaN corner, NaN pose, a misdetection are dropped and counted.
  const SE3 X = trueMount(), Y = boardInOdom(b);
  std::mt19937 rng(11);
  std::vector<BoardView> views;
  for (const SE3& T : calibrationDrive(true)) views.push_back(makeView(T, X, Y, b, 0.2, &rng));
  BoardView short_view = views[0];
  short_view.corners_px.pop_back();
  BoardView nan_corner = views[1];
  nan_corner.corners_px[3].x() = std::nan("");
  BoardView nan_pose = views[2];
  nan_pose.T_O_B = SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(std::nan(""), 0, 0));
  BoardView scrambled = views[3];
  std::reverse(scrambled.corners_px.begin(), scrambled.corners_px.begin() + 8);  // mirrored first row
  views.insert(views.end(), {short_view, nan_corner, nan_pose, scrambled});
  ExtrinsicCalibrationConfig c;
  c.T_B_C_initial = nominalMount();
  const ExtrinsicCalibrationResult r = calibrateExtrinsic(views, b, kinect(), c);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.views_rejected, 4);
  EXPECT_EQ(r.views_used, 7);
  expectNear(r.T_B_C, X, 1.5, 0.05);
  // Too few views: not ok, and the reason.
  c.min_views = 20;
  const ExtrinsicCalibrationResult few = calibrateExtrinsic(views, b, kinect(), c);
  EXPECT_FALSE(few.ok);
  EXPECT_NE(few.message.find("usable board views"), std::string::npos) << few.message;
  EXPECT_NE(few.message.find("4 rejected"), std::string::npos) << few.message;
}

}  // namespace
}  // namespace groundfusion
