#include "groundfusion_core/fusion/planar_motion.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>

namespace groundfusion {

void FloorFitConfig::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("FloorFitConfig: " + what); };
  auto positive = [&](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) fail(std::string(name) + " must be > 0");
  };
  positive(max_range_m, "max_range_m");
  if (!(max_tilt_rad > 0.0 && max_tilt_rad < M_PI / 2)) fail("max_tilt_rad must be in (0, pi/2)");
  positive(initial_band_m, "initial_band_m");
  if (!(initial_band_per_m >= 0.0)) fail("initial_band_per_m must be >= 0");
  positive(band_sigmas, "band_sigmas");
  positive(depth_sigma_m, "depth_sigma_m");
  if (!(depth_sigma_per_m2 >= 0.0)) fail("depth_sigma_per_m2 must be >= 0");
  if (refits < 1) fail("refits must be >= 1");
  if (!(min_normal_cos >= 0.0 && min_normal_cos < 1.0)) fail("min_normal_cos must be in [0, 1)");
  if (stride_px < 1) fail("stride_px must be >= 1");
  if (min_points < 3) fail("min_points must be >= 3");
  if (!(min_extent_m >= 0.0)) fail("min_extent_m must be >= 0");
}

void expectedFloor(const SE3& T_B_C, Eigen::Vector3d* normal, double* height_m) {
  // z_B = e_z . (R p_C + t) = (R^T e_z) . p_C + t_z, and the floor is z_B = 0.
  *normal = T_B_C.rotation().transpose() * Eigen::Vector3d::UnitZ();
  *height_m = T_B_C.translation().z();
}

namespace {

struct PlaneSums {
  double w = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Matrix3d pp = Eigen::Matrix3d::Zero();
  int n = 0;
  double sq = 0.0;  // sum of squared distances to the selecting plane
};

// The points within the band of the plane n . p + h = 0: initial_band_m +
// initial_band_per_m z in the first pass (`first`), band_sigmas sigma(z) after.
PlaneSums collect(const cv::Mat& depth, const PinholeCamera& cam, const Eigen::Vector3d& n,
                  double h, bool first, const FloorFitConfig& c) {
  PlaneSums s;
  for (int v = 0; v < depth.rows; v += c.stride_px) {
    const float* row = depth.ptr<float>(v);
    for (int u = 0; u < depth.cols; u += c.stride_px) {
      const double z = row[u];
      if (!(z > 0.0) || z > c.max_range_m) continue;
      const Eigen::Vector3d p = cam.backProject(u, v, z);
      const double dist = n.dot(p) + h;
      const double sigma = c.depth_sigma_m + c.depth_sigma_per_m2 * z * z;
      const double band = first ? c.initial_band_m + c.initial_band_per_m * z : c.band_sigmas * sigma;
      if (std::abs(dist) > band) continue;
      // The local surface must face along n: a wall or a box side standing on
      // the floor has points within the band too.
      const int k = 2 * c.stride_px;
      if (u < k || v < k || u + k >= depth.cols || v + k >= depth.rows) continue;
      const float zl = row[u - k], zr = row[u + k];
      const float zu = depth.ptr<float>(v - k)[u], zd = depth.ptr<float>(v + k)[u];
      if (!(zl > 0.0f && zr > 0.0f && zu > 0.0f && zd > 0.0f)) continue;
      const Eigen::Vector3d du = cam.backProject(u + k, v, zr) - cam.backProject(u - k, v, zl);
      const Eigen::Vector3d dv = cam.backProject(u, v + k, zd) - cam.backProject(u, v - k, zu);
      const Eigen::Vector3d nl = du.cross(dv);
      const double nl_norm = nl.norm();
      if (!(nl_norm > 0.0) || std::abs(nl.dot(n)) < c.min_normal_cos * nl_norm) continue;
      const double w = 1.0 / (sigma * sigma);
      s.w += w;
      s.p += w * p;
      s.pp += w * p * p.transpose();
      s.sq += dist * dist;
      ++s.n;
    }
  }
  return s;
}

}  // namespace

FloorPlane fitFloorPlane(const cv::Mat& depth_m, const PinholeCamera& camera,
                         const Eigen::Vector3d& n_expected, double h_expected,
                         const FloorFitConfig& config) {
  FloorPlane out;
  if (depth_m.empty() || depth_m.type() != CV_32FC1) {
    out.message = "depth must be a non-empty CV_32FC1 image";
    return out;
  }
  if (depth_m.cols != camera.width || depth_m.rows != camera.height) {
    out.message = "depth is " + std::to_string(depth_m.cols) + "x" + std::to_string(depth_m.rows) +
                  ", the camera " + std::to_string(camera.width) + "x" +
                  std::to_string(camera.height);
    return out;
  }
  const double n_norm = n_expected.norm();
  if (!(n_norm > 0.0) || !std::isfinite(h_expected)) {
    out.message = "the expected floor normal is zero or not finite";
    return out;
  }
  const Eigen::Vector3d n0 = n_expected / n_norm;
  Eigen::Vector3d n = n0;
  double h = h_expected;
  for (int pass = 0; pass <= config.refits; ++pass) {
    const PlaneSums s = collect(depth_m, camera, n, h, pass == 0, config);
    if (s.n < config.min_points) {
      out.message = std::to_string(s.n) + " depth points within the band of the " +
                    (pass == 0 ? "expected" : "fitted") + " floor (need " +
                    std::to_string(config.min_points) + ")";
      return out;
    }
    const Eigen::Vector3d mean = s.p / s.w;
    const Eigen::Matrix3d cov = s.pp / s.w - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    const Eigen::Vector3d ev = es.eigenvalues();  // ascending
    if (!(ev(1) >= config.min_extent_m * config.min_extent_m)) {
      out.message = "the floor points spread only " + std::to_string(std::sqrt(std::max(ev(1), 0.0))) +
                    " m (need " + std::to_string(config.min_extent_m) + ")";
      return out;
    }
    n = es.eigenvectors().col(0);
    if (n.dot(n0) < 0.0) n = -n;
    h = -n.dot(mean);
    out.points = s.n;
  }
  if (!n.allFinite() || !std::isfinite(h)) {
    out.message = "the floor fit is not finite";
    return out;
  }
  const double tilt = std::acos(std::min(1.0, n.dot(n0)));
  if (tilt > config.max_tilt_rad) {
    out.message = "the fitted floor is " + std::to_string(tilt) +
                  " rad from the expected one (max " + std::to_string(config.max_tilt_rad) + ")";
    return out;
  }
  // RMS of the final inliers about the final plane.
  const PlaneSums fin = collect(depth_m, camera, n, h, false, config);
  out.rms_m = fin.n > 0 ? std::sqrt(fin.sq / fin.n) : 0.0;
  out.normal = n;
  out.height_m = h;
  out.ok = true;
  return out;
}

SE3 projectToPlanarMotion(const SE3& T_W_C, const Eigen::Vector3d& n) {
  const Eigen::Quaterniond q = T_W_C.quaternion();
  const double along = q.vec().dot(n);
  Eigen::Quaterniond twist(q.w(), along * n.x(), along * n.y(), along * n.z());
  const double norm = twist.norm();
  // A zero twist means a half-turn swing: no rotation about n is nearest.
  twist = norm > 1e-12 ? Eigen::Quaterniond(twist.coeffs() / norm) : Eigen::Quaterniond::Identity();
  const Eigen::Vector3d t = T_W_C.translation() - n * n.dot(T_W_C.translation());
  return SE3(twist, t);
}

bool FloorNormalEstimator::add(const FloorPlane& plane) {
  if (!plane.ok || !plane.normal.allFinite() || !std::isfinite(plane.height_m) ||
      !(plane.normal.norm() > 0.5)) {
    return false;
  }
  if (frames_ >= min_frames_) {
    const double dev = std::acos(std::min(1.0, plane.normal.dot(normal())));
    if (dev > max_deviation_rad_) {
      ++refused_;
      return false;
    }
  }
  normal_sum_ += plane.normal;
  height_sum_ += plane.height_m;
  ++frames_;
  return true;
}

Eigen::Vector3d FloorNormalEstimator::normal() const {
  const double n = normal_sum_.norm();
  return n > 0.0 ? Eigen::Vector3d(normal_sum_ / n) : Eigen::Vector3d::Zero();
}

}  // namespace groundfusion
