#include "groundfusion_core/calibration/extrinsic_calibration.h"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/fusion/planar_motion.h"
#include "groundfusion_core/odometry/odometry_buffer.h"

namespace groundfusion {

namespace {

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(what); }

bool finite(const SE3& T) { return T.matrix().allFinite(); }

// The least-squares problem: parameters are perturbations of T_B_C = (t, R)
// as t = t0 + v, R = exp(w) R0 (v, w in base axes), then the same for
// T_O_board when it is solved, then a planar correction (dx, dy, dyaw) of
// every stop's base pose but the first (which fixes the odom frame).
struct Problem {
  const std::vector<const BoardView*>& views;
  const std::vector<Eigen::Vector3d>& object;
  const PinholeCamera& camera;
  const ExtrinsicCalibrationConfig& config;
  SE3 X0, Y0;
  bool solve_board = false;
  std::vector<int> view_stop;       // stop of each view
  std::vector<SE3> stop_pose;       // odometry pose of each stop
  std::vector<Eigen::Vector3d> stop_sigma;  // odometry sigma (x, y, yaw) from the previous stop
  bool correct_stops = false;

  int corner_residuals() const { return static_cast<int>(views.size() * object.size() * 2); }
  int floor_views() const {
    if (!config.use_floor) return 0;
    int n = 0;
    for (const BoardView* v : views) n += v->has_floor ? 1 : 0;
    return n;
  }
  int corrected_stops() const { return correct_stops ? static_cast<int>(stop_pose.size()) - 1 : 0; }
  int size() const { return corner_residuals() + 3 * floor_views() + 3 * corrected_stops() + 6; }
  int boardParams() const { return solve_board ? 6 : 0; }
  int params() const { return 6 + boardParams() + 3 * corrected_stops(); }

  static SE3 apply(const SE3& T0, const double* p) {
    const Eigen::Vector3d v(p[0], p[1], p[2]), w(p[3], p[4], p[5]);
    return SE3(so3Exp(w) * T0.rotation(), T0.translation() + v);
  }
  SE3 X(const Eigen::VectorXd& p) const { return apply(X0, p.data()); }
  SE3 Y(const Eigen::VectorXd& p) const { return solve_board ? apply(Y0, p.data() + 6) : Y0; }
  Eigen::Vector3d correction(const Eigen::VectorXd& p, int stop) const {
    if (!correct_stops || stop == 0) return Eigen::Vector3d::Zero();
    return p.segment<3>(6 + boardParams() + 3 * (stop - 1));
  }
  SE3 stopPose(const Eigen::VectorXd& p, int stop) const {
    const Eigen::Vector3d c = correction(p, stop);
    const SE3& T = stop_pose[static_cast<size_t>(stop)];
    return SE3(so3Exp(Eigen::Vector3d(0, 0, c.z())) * T.rotation(),
               T.translation() + Eigen::Vector3d(c.x(), c.y(), 0.0));
  }

  // Residuals normalised by their sigmas (corners: before the robust weights).
  Eigen::VectorXd residuals(const Eigen::VectorXd& p) const {
    Eigen::VectorXd r(size());
    const SE3 X = this->X(p), Y = this->Y(p);
    const SE3 X_inv = X.inverse();
    std::vector<SE3> T_C_board(stop_pose.size());
    for (size_t s = 0; s < stop_pose.size(); ++s) {
      T_C_board[s] = X_inv * stopPose(p, static_cast<int>(s)).inverse() * Y;
    }
    const double sc = 1.0 / config.corner_sigma_px;
    int k = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      const BoardView* v = views[i];
      const SE3& T = T_C_board[static_cast<size_t>(view_stop[i])];
      for (size_t j = 0; j < object.size(); ++j) {
        const Eigen::Vector3d pc = T * object[j];
        const double z = pc.z() > 1e-6 ? pc.z() : 1e-6;
        r[k++] = (camera.fx * pc.x() / z + camera.cx - v->corners_px[j].x()) * sc;
        r[k++] = (camera.fy * pc.y() / z + camera.cy - v->corners_px[j].y()) * sc;
      }
    }
    if (config.use_floor) {
      for (const BoardView* v : views) {
        if (!v->has_floor) continue;
        const Eigen::Vector3d nB = X.rotation() * v->floor_normal_C;
        r[k++] = nB.x() / config.floor_normal_sigma_rad;
        r[k++] = nB.y() / config.floor_normal_sigma_rad;
        r[k++] = (X.translation().z() - v->floor_height_m) / config.floor_height_sigma_m;
      }
    }
    for (int s = 1; s <= corrected_stops(); ++s) {
      const Eigen::Vector3d d = correction(p, s) - correction(p, s - 1);
      for (int a = 0; a < 3; ++a) r[k++] = d[a] / stop_sigma[static_cast<size_t>(s)][a];
    }
    const Eigen::Vector3d dt = X.translation() - config.T_B_C_initial.translation();
    const Eigen::Vector3d dw = so3Log(X.rotation() * config.T_B_C_initial.rotation().transpose());
    for (int i = 0; i < 3; ++i) r[k++] = dt[i] / config.prior_translation_sigma_m;
    for (int i = 0; i < 3; ++i) r[k++] = dw[i] / config.prior_rotation_sigma_rad;
    return r;
  }

  // Square roots of the Huber weights (1 for the other rows).
  Eigen::VectorXd robustWeights(const Eigen::VectorXd& r) const {
    Eigen::VectorXd w = Eigen::VectorXd::Ones(r.size());
    const double h = config.huber_px / config.corner_sigma_px;
    for (int k = 0; k + 1 < corner_residuals(); k += 2) {
      const double e = std::hypot(r[k], r[k + 1]);
      if (e > h) w[k] = w[k + 1] = std::sqrt(h / e);
    }
    return w;
  }

  Eigen::MatrixXd jacobian(const Eigen::VectorXd& p) const {
    Eigen::MatrixXd J(size(), params());
    const double h = 1e-6;
    for (int i = 0; i < params(); ++i) {
      Eigen::VectorXd a = p, b = p;
      a[i] += h;
      b[i] -= h;
      J.col(i) = (residuals(a) - residuals(b)) / (2.0 * h);
    }
    return J;
  }

  static double cost(const Eigen::VectorXd& r, const Eigen::VectorXd& w) {
    return (r.cwiseProduct(w)).squaredNorm();
  }
};

}  // namespace

void CheckerboardSpec::validate() const {
  if (cols < 2) bad("board cols must be >= 2 (inner corners), got " + std::to_string(cols));
  if (rows < 2) bad("board rows must be >= 2 (inner corners), got " + std::to_string(rows));
  if (cols == rows) bad("board cols and rows must differ (a square board has no unique orientation)");
  if (!(square_size_m > 0.0) || !std::isfinite(square_size_m)) {
    bad("board square_size_m must be > 0, got " + std::to_string(square_size_m));
  }
}

std::vector<Eigen::Vector3d> CheckerboardSpec::objectPoints() const {
  std::vector<Eigen::Vector3d> p;
  p.reserve(static_cast<size_t>(corners()));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) p.emplace_back(c * square_size_m, r * square_size_m, 0.0);
  }
  return p;
}

CheckerboardDetection detectCheckerboard(const cv::Mat& image, const CheckerboardSpec& board) {
  CheckerboardDetection d;
  board.validate();
  if (image.empty()) {
    d.message = "empty image";
    return d;
  }
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    d.message = "expected an 8-bit grey or BGR image, got type " + std::to_string(image.type()) +
                " with " + std::to_string(image.channels()) + " channels";
    return d;
  }
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = image;
  }
  std::vector<cv::Point2f> c;
  const cv::Size size(board.cols, board.rows);
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
  if (!cv::findChessboardCorners(gray, size, c, flags) ||
      c.size() != static_cast<size_t>(board.corners())) {
    d.message = "no " + std::to_string(board.cols) + "x" + std::to_string(board.rows) +
                " checkerboard found";
    return d;
  }
  cv::cornerSubPix(gray, c, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  // Canonical order: rows run to the right in the image (a 180 degree turn of
  // the index otherwise), and the board frame is right-handed with z into
  // the board (a mirrored index otherwise: reverse the order of the rows).
  auto at = [&](int r, int col) { return c[static_cast<size_t>(r * board.cols + col)]; };
  const cv::Point2f row_dir = at(0, board.cols - 1) - at(0, 0);
  if (row_dir.x < 0.0f) std::reverse(c.begin(), c.end());
  const cv::Point2f rd = at(0, board.cols - 1) - at(0, 0);
  const cv::Point2f cd = at(board.rows - 1, 0) - at(0, 0);
  if (rd.x * cd.y - rd.y * cd.x < 0.0f) {
    std::vector<cv::Point2f> flipped;
    flipped.reserve(c.size());
    for (int r = board.rows - 1; r >= 0; --r) {
      for (int col = 0; col < board.cols; ++col) flipped.push_back(at(r, col));
    }
    c.swap(flipped);
  }
  d.corners_px.reserve(c.size());
  for (const cv::Point2f& p : c) d.corners_px.emplace_back(p.x, p.y);
  d.ok = true;
  return d;
}

BoardPose solveBoardPose(const std::vector<Eigen::Vector2d>& corners_px,
                         const CheckerboardSpec& board, const PinholeCamera& camera) {
  BoardPose bp;
  board.validate();
  if (corners_px.size() != static_cast<size_t>(board.corners())) {
    bp.message = "expected " + std::to_string(board.corners()) + " corners, got " +
                 std::to_string(corners_px.size());
    return bp;
  }
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (const Eigen::Vector3d& p : board.objectPoints()) obj.emplace_back(p.x(), p.y(), p.z());
  for (const Eigen::Vector2d& u : corners_px) {
    if (!u.allFinite()) {
      bp.message = "non-finite corner coordinates";
      return bp;
    }
    img.emplace_back(u.x(), u.y());
  }
  const cv::Matx33d K(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
      bp.message = "solvePnP failed";
      return bp;
    }
    cv::solvePnPRefineLM(obj, img, K, cv::noArray(), rvec, tvec);
  } catch (const cv::Exception& e) {
    bp.message = std::string("solvePnP failed: ") + e.what();
    return bp;
  }
  cv::Matx33d Rm;
  cv::Rodrigues(rvec, Rm);
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = Rm(i, j);
  }
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  bp.T_C_board = SE3(R, t);
  double ss = 0.0;
  for (size_t k = 0; k < obj.size(); ++k) {
    const Eigen::Vector3d pc = bp.T_C_board * Eigen::Vector3d(obj[k].x, obj[k].y, obj[k].z);
    const double u = camera.fx * pc.x() / pc.z() + camera.cx;
    const double v = camera.fy * pc.y() / pc.z() + camera.cy;
    ss += (u - img[k].x) * (u - img[k].x) + (v - img[k].y) * (v - img[k].y);
  }
  bp.rms_px = std::sqrt(ss / obj.size());
  if (!std::isfinite(bp.rms_px) || t.z() <= 0.0) {
    bp.message = "solvePnP gave a board behind the camera or a non-finite fit";
    return bp;
  }
  bp.ok = true;
  return bp;
}

const char* toString(CalibrationMethod method) {
  return method == CalibrationMethod::kKnownBoard ? "known_board" : "hand_eye";
}

CalibrationMethod calibrationMethodFromString(const std::string& name) {
  if (name == "known_board") return CalibrationMethod::kKnownBoard;
  if (name == "hand_eye") return CalibrationMethod::kHandEye;
  bad("calibration method must be 'known_board' or 'hand_eye', got '" + name + "'");
}

void ExtrinsicCalibrationConfig::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) bad(std::string(name) + " must be > 0, got " + std::to_string(v));
  };
  positive(prior_translation_sigma_m, "prior_translation_sigma_m");
  positive(prior_rotation_sigma_rad, "prior_rotation_sigma_rad");
  positive(corner_sigma_px, "corner_sigma_px");
  positive(huber_px, "huber_px");
  positive(floor_normal_sigma_rad, "floor_normal_sigma_rad");
  positive(floor_height_sigma_m, "floor_height_sigma_m");
  positive(max_view_rms_px, "max_view_rms_px");
  positive(odometry_yaw_noise_rad_per_sqrt_s, "odometry_yaw_noise_rad_per_sqrt_s");
  positive(odometry_xy_noise_m_per_sqrt_m, "odometry_xy_noise_m_per_sqrt_m");
  positive(odometry_xy_floor_m, "odometry_xy_floor_m");
  if (!(odometry_yaw_scale_error >= 0.0)) bad("odometry_yaw_scale_error must be >= 0");
  if (!(odometry_xy_scale_error >= 0.0)) bad("odometry_xy_scale_error must be >= 0");
  if (min_views < 1) bad("min_views must be >= 1, got " + std::to_string(min_views));
  if (max_iterations < 1) bad("max_iterations must be >= 1, got " + std::to_string(max_iterations));
  if (!(observed_fraction > 0.0 && observed_fraction < 1.0)) {
    bad("observed_fraction must be in (0, 1), got " + std::to_string(observed_fraction));
  }
  if (!finite(T_B_board)) bad("T_B_board must be finite");
  if (!finite(T_B_C_initial)) bad("T_B_C_initial must be finite");
}

namespace {

// The usable views: the right corners, finite poses, a good single-view fit;
// their board poses in *poses. The others are counted in res->views_rejected.
std::vector<const BoardView*> usableViews(const std::vector<BoardView>& views,
                                          const CheckerboardSpec& board,
                                          const PinholeCamera& camera,
                                          const ExtrinsicCalibrationConfig& config,
                                          std::vector<BoardPose>* poses,
                                          ExtrinsicCalibrationResult* res) {
  std::vector<const BoardView*> used;
  for (const BoardView& v : views) {
    const bool finite_view = finite(v.T_O_B) && std::isfinite(v.stamp_s) &&
                             (!v.has_floor || (v.floor_normal_C.allFinite() &&
                                               std::isfinite(v.floor_height_m) &&
                                               std::abs(v.floor_normal_C.norm() - 1.0) < 1e-3));
    const BoardPose bp = finite_view ? solveBoardPose(v.corners_px, board, camera) : BoardPose();
    if (!bp.ok || bp.rms_px > config.max_view_rms_px) {
      ++res->views_rejected;
      continue;
    }
    used.push_back(&v);
    poses->push_back(bp);
  }
  return used;
}

// Stops: the views of one stop id share a base pose (their mean odometry
// pose, planar), in the order of their first views; consecutive stops are
// tied by the odometry's noise over the time, distance and turn between them.
void groupStops(const ExtrinsicCalibrationConfig& config, Problem* pb) {
  const std::vector<const BoardView*>& used = pb->views;
  std::vector<std::vector<size_t>> members;
  std::vector<int> ids;
  pb->view_stop.assign(used.size(), -1);
  for (size_t i = 0; i < used.size(); ++i) {
    const int id = used[i]->stop;
    int s = -1;
    if (id >= 0) {
      for (size_t j = 0; j < ids.size(); ++j) {
        if (ids[j] == id) s = static_cast<int>(j);
      }
    }
    if (s < 0) {
      s = static_cast<int>(members.size());
      members.emplace_back();
      ids.push_back(id);
    }
    members[static_cast<size_t>(s)].push_back(i);
    pb->view_stop[i] = s;
  }
  std::vector<double> stop_time;
  for (const auto& m : members) {
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    double c = 0.0, sn = 0.0;
    bool planar = true;
    for (size_t i : m) {
      const SE3& T = used[i]->T_O_B;
      t += T.translation();
      const double yaw = std::atan2(T.rotation()(1, 0), T.rotation()(0, 0));
      c += std::cos(yaw);
      sn += std::sin(yaw);
      planar = planar && std::abs(T.translation().z()) < 1e-6 && T.rotation()(2, 2) > 1.0 - 1e-9;
    }
    t /= static_cast<double>(m.size());
    pb->stop_pose.push_back(planar ? SE3::fromXYYaw(t.x(), t.y(), std::atan2(sn, c))
                                   : used[m.front()]->T_O_B);
    stop_time.push_back(used[m.front()]->stamp_s);
  }
  pb->stop_sigma.assign(pb->stop_pose.size(), Eigen::Vector3d::Ones());
  for (size_t s = 1; s < pb->stop_pose.size(); ++s) {
    const SE3 d = pb->stop_pose[s - 1].inverse() * pb->stop_pose[s];
    const double dt = std::abs(stop_time[s] - stop_time[s - 1]);
    const double dist = d.translation().head<2>().norm();
    const double dyaw = std::abs(std::atan2(d.rotation()(1, 0), d.rotation()(0, 0)));
    const double sy = std::sqrt(std::pow(config.odometry_yaw_noise_rad_per_sqrt_s, 2) * dt +
                                std::pow(config.odometry_yaw_scale_error * dyaw, 2) + 1e-12);
    const double sxy = std::sqrt(std::pow(config.odometry_xy_noise_m_per_sqrt_m, 2) * dist +
                                 std::pow(config.odometry_xy_scale_error * dist, 2) +
                                 std::pow(config.odometry_xy_floor_m, 2));
    pb->stop_sigma[s] = Eigen::Vector3d(sxy, sxy, sy);
  }
  pb->correct_stops = config.model_odometry_noise && pb->stop_pose.size() > 1;
}

// The least-squares state: parameters, residuals, their robust weights and
// the cost.
struct Solution {
  Eigen::VectorXd p, r, w;
  double cost = 0.0;
};

// Levenberg-Marquardt from p = 0 (the initial T_B_C and board pose, no stop
// corrections). Returns the iterations used.
int levenbergMarquardt(const Problem& pb, int max_iterations, Solution* sol) {
  Eigen::VectorXd& p = sol->p;
  Eigen::VectorXd& r = sol->r;
  Eigen::VectorXd& w = sol->w;
  double& cost = sol->cost;
  p = Eigen::VectorXd::Zero(pb.params());
  r = pb.residuals(p);
  w = pb.robustWeights(r);
  cost = Problem::cost(r, w);
  double lambda = 1e-3;
  int it = 0;
  for (; it < max_iterations; ++it) {
    const Eigen::MatrixXd J = w.asDiagonal() * pb.jacobian(p);
    const Eigen::VectorXd g = J.transpose() * r.cwiseProduct(w);
    const Eigen::MatrixXd H = J.transpose() * J;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::MatrixXd A = H;
      A.diagonal() += lambda * H.diagonal().cwiseMax(1e-9);
      const Eigen::VectorXd dp = -A.ldlt().solve(g);
      const Eigen::VectorXd pn = p + dp;
      const Eigen::VectorXd rn = pb.residuals(pn);
      const Eigen::VectorXd wn = pb.robustWeights(rn);
      const double cn = Problem::cost(rn, wn);
      if (std::isfinite(cn) && cn < cost) {
        const double rel = (cost - cn) / std::max(cost, 1e-300);
        p = pn;
        r = rn;
        w = wn;
        cost = cn;
        lambda = std::max(lambda * 0.3, 1e-9);
        improved = true;
        if (rel < 1e-12 || dp.norm() < 1e-12) it = max_iterations;  // converged
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;  // no step lowers the cost: at the minimum
  }
  return std::min(it + 1, max_iterations);
}

// Residual statistics of the solution (unweighted, in pixels and metres /
// radians): per view and overall reprojection RMS, floor RMS.
void residualStatistics(const Problem& pb, const Eigen::VectorXd& r,
                        const ExtrinsicCalibrationConfig& config,
                        ExtrinsicCalibrationResult* res) {
  const size_t views = pb.views.size(), corners = pb.object.size();
  const int nc = pb.corner_residuals();
  double ss = 0.0;
  int k = 0;
  for (size_t i = 0; i < views; ++i) {
    double vs = 0.0;
    for (size_t j = 0; j < corners; ++j, k += 2) {
      vs += (r[k] * r[k] + r[k + 1] * r[k + 1]);
    }
    vs *= config.corner_sigma_px * config.corner_sigma_px;
    ss += vs;
    res->view_rms_px.push_back(std::sqrt(vs / corners));
    res->worst_view_rms_px = std::max(res->worst_view_rms_px, res->view_rms_px.back());
  }
  res->reprojection_rms_px = std::sqrt(ss / (views * corners));
  if (res->floor_views > 0) {
    double sn = 0.0, sh = 0.0;
    for (int f = 0; f < res->floor_views; ++f) {
      const int b = nc + 3 * f;
      sn += (r[b] * r[b] + r[b + 1] * r[b + 1]) * config.floor_normal_sigma_rad *
            config.floor_normal_sigma_rad;
      sh += r[b + 2] * r[b + 2] * config.floor_height_sigma_m * config.floor_height_sigma_m;
    }
    res->floor_normal_rms_rad = std::sqrt(sn / res->floor_views);
    res->floor_height_rms_m = std::sqrt(sh / res->floor_views);
  }
}

// Posterior 1-sigma of the camera's six degrees of freedom, the covariance
// scaled up by the residuals when they exceed the assumed noise; those not
// well below the prior's go to res->unobserved.
void posteriorSigmas(const Problem& pb, const Solution& sol,
                     const ExtrinsicCalibrationConfig& config, ExtrinsicCalibrationResult* res) {
  const Eigen::MatrixXd J = sol.w.asDiagonal() * pb.jacobian(sol.p);
  const Eigen::MatrixXd H = J.transpose() * J;
  const int dof = std::max(1, static_cast<int>(sol.r.size()) - pb.params());
  const double scale = std::max(1.0, sol.cost / dof);
  const Eigen::MatrixXd cov =
      H.ldlt().solve(Eigen::MatrixXd::Identity(pb.params(), pb.params())) * scale;
  static const char* kNames[6] = {"x", "y", "z", "roll", "pitch", "yaw"};
  for (int i = 0; i < 6; ++i) {
    res->sigma[i] = std::sqrt(std::max(0.0, cov(i, i)));
    const double prior = i < 3 ? config.prior_translation_sigma_m : config.prior_rotation_sigma_rad;
    if (!(res->sigma[i] < config.observed_fraction * prior)) res->unobserved.push_back(kNames[i]);
  }
}

// The one-line summary of a successful calibration.
std::string summaryMessage(const ExtrinsicCalibrationResult& res,
                           const ExtrinsicCalibrationConfig& config) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(3) << toString(config.method) << ": " << res.views_used
     << " views (" << res.views_rejected << " rejected) at " << res.stops << " stops, "
     << res.floor_views << " with the floor, reprojection RMS " << res.reprojection_rms_px
     << " px";
  if (!res.unobserved.empty()) {
    os << "; weakly determined (posterior sigma above " << config.observed_fraction
       << " of the prior's, held near the initial value by it):";
    for (const std::string& n : res.unobserved) os << " " << n;
  }
  return os.str();
}

}  // namespace

ExtrinsicCalibrationResult calibrateExtrinsic(const std::vector<BoardView>& views,
                                              const CheckerboardSpec& board,
                                              const PinholeCamera& camera,
                                              const ExtrinsicCalibrationConfig& config) {
  board.validate();
  camera.validate();
  config.validate();
  ExtrinsicCalibrationResult res;
  res.T_B_C = config.T_B_C_initial;
  std::vector<BoardPose> poses;
  const std::vector<const BoardView*> used =
      usableViews(views, board, camera, config, &poses, &res);
  if (static_cast<int>(used.size()) < config.min_views) {
    res.message = std::to_string(used.size()) + " usable board views of " +
                  std::to_string(views.size()) + " (" + std::to_string(res.views_rejected) +
                  " rejected: wrong corner count, non-finite pose or PnP fit worse than " +
                  std::to_string(config.max_view_rms_px) + " px); at least " +
                  std::to_string(config.min_views) + " needed";
    return res;
  }
  const std::vector<Eigen::Vector3d> object = board.objectPoints();
  Problem pb{used, object, camera, config, config.T_B_C_initial, SE3(), false, {}, {}, {}, false};
  pb.solve_board = config.method == CalibrationMethod::kHandEye;
  groupStops(config, &pb);
  res.stops = static_cast<int>(pb.stop_pose.size());
  if (pb.solve_board) {
    // The board where the first view sees it through the initial mount.
    pb.Y0 = pb.stop_pose[0] * config.T_B_C_initial * poses[0].T_C_board;
  } else {
    pb.Y0 = pb.stop_pose[0] * config.T_B_board;
    // Start from the first view's direct solution (the paper's formula).
    pb.X0 = config.T_B_board * poses[0].T_C_board.inverse();
  }
  Solution sol;
  res.iterations = levenbergMarquardt(pb, config.max_iterations, &sol);
  res.T_B_C = pb.X(sol.p);
  res.T_O_board = pb.Y(sol.p);
  for (int st = 1; st <= pb.corrected_stops(); ++st) {
    const Eigen::Vector3d c = pb.correction(sol.p, st);
    res.max_stop_correction_m = std::max(res.max_stop_correction_m, c.head<2>().norm());
    res.max_stop_correction_rad = std::max(res.max_stop_correction_rad, std::abs(c.z()));
  }
  res.views_used = static_cast<int>(used.size());
  res.floor_views = pb.floor_views();
  residualStatistics(pb, sol.r, config, &res);
  posteriorSigmas(pb, sol, config, &res);
  if (!finite(res.T_B_C)) {
    res.message = "the solution is not finite";
    return res;
  }
  res.ok = true;
  res.message = summaryMessage(res, config);
  return res;
}

void ViewSelectorConfig::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) bad(std::string(name) + " must be > 0, got " + std::to_string(v));
  };
  positive(still_window_s, "still_window_s");
  positive(still_translation_m, "still_translation_m");
  positive(still_angle_rad, "still_angle_rad");
  positive(new_stop_translation_m, "new_stop_translation_m");
  positive(new_stop_angle_rad, "new_stop_angle_rad");
  if (views_per_stop < 1) bad("views_per_stop must be >= 1, got " + std::to_string(views_per_stop));
  if (min_frame_gap < 1) bad("min_frame_gap must be >= 1, got " + std::to_string(min_frame_gap));
}

CalibrationViewSelector::CalibrationViewSelector(const ViewSelectorConfig& config) : config_(config) {
  config_.validate();
}

int CalibrationViewSelector::consider(long frame_index, double stamp_s, const OdometryBuffer& odometry,
                                      SE3* T_O_B) {
  const OdometryQuery q0 = odometry.poseAt(stamp_s - config_.still_window_s);
  const OdometryQuery q = odometry.poseAt(stamp_s);
  bool still = false;
  if (q0.ok() && q.ok()) {
    const SE3 d = q0.T_O_B.inverse() * q.T_O_B;
    still = d.translation().norm() < config_.still_translation_m && d.angle() < config_.still_angle_rad;
  }
  if (!still) {
    was_still_ = false;
    return -1;
  }
  if (!was_still_) {
    const SE3 d = stop_pose_.inverse() * q.T_O_B;
    if (stops_ == 0 || d.translation().norm() > config_.new_stop_translation_m ||
        d.angle() > config_.new_stop_angle_rad) {
      ++stops_;
      taken_at_stop_ = 0;
      stop_pose_ = q.T_O_B;
    }
    was_still_ = true;
  }
  if (taken_at_stop_ >= config_.views_per_stop || frame_index - last_taken_ < config_.min_frame_gap) {
    return -1;
  }
  if (T_O_B) *T_O_B = q.T_O_B;
  return stops_ - 1;
}

void CalibrationViewSelector::accepted(long frame_index) {
  ++taken_at_stop_;
  last_taken_ = frame_index;
}

bool makeBoardView(const cv::Mat& bgr, const cv::Mat& depth_m, double stamp_s, const SE3& T_O_B,
                   int stop, const CheckerboardSpec& board, const PinholeCamera& camera,
                   const SE3& T_B_C_expected, BoardView* view, std::string* message,
                   std::string* floor_message) {
  const CheckerboardDetection det = detectCheckerboard(bgr, board);
  if (!det.ok) {
    if (message) *message = det.message;
    return false;
  }
  BoardView v;
  v.stamp_s = stamp_s;
  v.corners_px = det.corners_px;
  v.T_O_B = T_O_B;
  v.stop = stop;
  if (!depth_m.empty()) {
    if (depth_m.type() != CV_32FC1 || depth_m.cols != camera.width || depth_m.rows != camera.height) {
      if (floor_message) {
        *floor_message = "depth is not a " + std::to_string(camera.width) + "x" +
                         std::to_string(camera.height) + " CV_32FC1 image";
      }
    } else {
      Eigen::Vector3d n;
      double h;
      expectedFloor(T_B_C_expected, &n, &h);
      const FloorPlane fp = fitFloorPlane(depth_m, camera, n, h, FloorFitConfig());
      if (fp.ok) {
        v.has_floor = true;
        v.floor_normal_C = fp.normal;
        v.floor_height_m = fp.height_m;
      } else if (floor_message) {
        *floor_message = fp.message;
      }
    }
  }
  *view = v;
  return true;
}

std::string calibrationReportYaml(const ExtrinsicCalibrationResult& res,
                                  const ExtrinsicCalibrationConfig& config) {
  std::ostringstream os;
  os << std::setprecision(6);
  const double deg = 180.0 / M_PI;
  os << "calibration:\n";
  os << "  method: " << toString(config.method) << "\n";
  os << "  views: " << res.views_used << "\n";
  os << "  views_rejected: " << res.views_rejected << "\n";
  os << "  floor_views: " << res.floor_views << "\n";
  os << "  stops: " << res.stops << "\n";
  os << "  max_stop_correction_mm_deg: [" << res.max_stop_correction_m * 1e3 << ", "
     << res.max_stop_correction_rad * deg << "]\n";
  os << "  reprojection_rms_px: " << res.reprojection_rms_px << "\n";
  os << "  worst_view_rms_px: " << res.worst_view_rms_px << "\n";
  os << "  floor_normal_rms_deg: " << res.floor_normal_rms_rad * deg << "\n";
  os << "  floor_height_rms_mm: " << res.floor_height_rms_m * 1e3 << "\n";
  os << "  sigma_xyz_mm: [" << res.sigma[0] * 1e3 << ", " << res.sigma[1] * 1e3 << ", "
     << res.sigma[2] * 1e3 << "]\n";
  os << "  sigma_rpy_deg: [" << res.sigma[3] * deg << ", " << res.sigma[4] * deg << ", "
     << res.sigma[5] * deg << "]\n";
  os << "  unobserved: [";
  for (size_t i = 0; i < res.unobserved.size(); ++i) os << (i ? ", " : "") << res.unobserved[i];
  os << "]\n";
  const Eigen::Vector3d t = res.T_O_board.translation();
  const Eigen::Quaterniond q = res.T_O_board.quaternion();
  os << std::setprecision(12);
  os << "  board_in_odom:\n";
  os << "    translation_m: [" << t.x() << ", " << t.y() << ", " << t.z() << "]\n";
  os << "    rotation_xyzw: [" << q.x() << ", " << q.y() << ", " << q.z() << ", " << q.w() << "]\n";
  return os.str();
}

void extrinsicDifference(const SE3& a, const SE3& b, double* translation_m, double* angle_rad) {
  if (translation_m) *translation_m = (b.translation() - a.translation()).norm();
  if (angle_rad) *angle_rad = (a.inverse() * b).angle();
}

Eigen::Matrix<double, 6, 1> extrinsicError(const SE3& estimate, const SE3& reference) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = estimate.translation() - reference.translation();
  e.tail<3>() = so3Log(estimate.rotation() * reference.rotation().transpose());
  return e;
}

Extrinsic calibratedExtrinsic(const ExtrinsicCalibrationResult& result,
                              const ExtrinsicCalibrationConfig& config, const std::string& parent_frame,
                              const std::string& child_frame, const std::string& who) {
  Extrinsic out;
  out.parent_frame = parent_frame;
  out.child_frame = child_frame;
  out.T_parent_child = result.T_B_C;
  char when[32];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::strftime(when, sizeof(when), "%Y-%m-%d %H:%M UTC", &tm);
  out.source = who + " " + toString(config.method) + ", " + when;
  out.extra_yaml = calibrationReportYaml(result, config);
  return out;
}

}  // namespace groundfusion
