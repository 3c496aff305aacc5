// Analytic RGB-D scenes for deterministic tests: a closed, textured room with
// boxes and a sphere (or a single plane), ray-cast exactly per pixel.
// Colour is a smooth function of the world point (so it is consistent across
// views and its gradients are informative); depth can get Gaussian noise with
// a fixed seed. Units: metres. Header-only, used by the tracking, mapping and
// pipeline tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/camera/rgbd_frame.h"
#include "groundfusion_core/camera/undistorter.h"
#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {
namespace test {

class SyntheticScene {
 public:
  struct Plane {
    Eigen::Vector3d n;  // unit normal
    double d;           // n . x = d
  };
  struct Box {
    Eigen::Vector3d lo, hi;
  };
  struct Sphere {
    Eigen::Vector3d c;
    double r;
  };

  /// A 6 x 4 x 5.3 m room (x in [-3, 3], y in [-2, 2] (y down), z in [-1.5, 3.8])
  /// with two boxes and a sphere in front of a camera at the origin looking
  /// along +z: every pose near the origin sees enough structure for 6 DoF.
  static SyntheticScene room() {
    SyntheticScene s;
    s.planes_ = {{{0, 0, -1}, -3.8}, {{0, 0, 1}, -1.5}, {{1, 0, 0}, -3.0},
                 {{-1, 0, 0}, -3.0}, {{0, 1, 0}, -2.0}, {{0, -1, 0}, -2.0}};
    s.boxes_ = {{{-1.2, 0.2, 2.2}, {-0.4, 2.0, 3.0}}, {{0.5, -0.6, 2.8}, {1.5, 0.4, 3.4}}};
    s.spheres_ = {{{0.2, 0.6, 2.0}, 0.35}};
    return s;
  }
  /// A single infinite plane n . x = d (nothing else); `textured` false: a
  /// blank (uniformly grey) wall, which only constrains 3 of the 6 DoF.
  static SyntheticScene plane(const Eigen::Vector3d& n, double d, bool textured = true) {
    SyntheticScene s;
    s.planes_ = {{n.normalized(), d}};
    s.textured_ = textured;
    return s;
  }

  /// The same scene with its colour multiplied by patchwork() (on) or not:
  /// texture with corners for feature detectors (ORB finds a few dozen
  /// keypoints on the smooth colour alone, ~600 with the patchwork).
  SyntheticScene withPatchwork(bool on = true) const {
    SyntheticScene s = *this;
    s.patchwork_ = on;
    return s;
  }

  /// A brightness factor in [0.3, 1] per cell of a 3D grid of 8 cm cubes,
  /// from a hash of the cell: a random patchwork on every surface, the same in
  /// every view. The grid is offset so that no wall or box face of room() lies
  /// on a cell boundary.
  static double patchwork(const Eigen::Vector3d& p) {
    const double cell = 0.08, offset = 0.37;
    const int64_t x = static_cast<int64_t>(std::floor(p.x() / cell + offset));
    const int64_t y = static_cast<int64_t>(std::floor(p.y() / cell + offset));
    const int64_t z = static_cast<int64_t>(std::floor(p.z() / cell + offset));
    uint64_t h = static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
                 static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4Full ^
                 static_cast<uint64_t>(z) * 0x165667B19E3779F9ull;
    h ^= h >> 33;
    h *= 0xFF51AFD7ED558CCDull;
    h ^= h >> 33;
    return 0.3 + 0.7 * static_cast<double>(h & 0xFFFF) / 65535.0;
  }

  /// Distance along the unit ray dir from o to the nearest surface (inf if none).
  double intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& dir) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Plane& p : planes_) {
      const double den = p.n.dot(dir);
      if (std::fabs(den) < 1e-12) continue;
      const double t = (p.d - p.n.dot(o)) / den;
      if (t > 1e-6 && t < best) best = t;
    }
    for (const Box& b : boxes_) {
      double t0 = -std::numeric_limits<double>::infinity(), t1 = -t0;
      for (int a = 0; a < 3; ++a) {
        if (std::fabs(dir(a)) < 1e-12) {
          if (o(a) < b.lo(a) || o(a) > b.hi(a)) t0 = t1 + 1.0;
          continue;
        }
        double ta = (b.lo(a) - o(a)) / dir(a), tb = (b.hi(a) - o(a)) / dir(a);
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      if (t0 <= t1 && t0 > 1e-6 && t0 < best) best = t0;
    }
    for (const Sphere& s : spheres_) {
      const Eigen::Vector3d oc = o - s.c;
      const double b = oc.dot(dir), c = oc.squaredNorm() - s.r * s.r;
      const double disc = b * b - c;
      if (disc < 0) continue;
      const double t = -b - std::sqrt(disc);
      if (t > 1e-6 && t < best) best = t;
    }
    return best;
  }

  /// Smooth colour of a world point, 0..255 per channel.
  static cv::Vec3b colour(const Eigen::Vector3d& p) {
    const double a = std::sin(4.1 * p.x() + 1.3 * p.y()) * std::sin(3.7 * p.z() - 2.1 * p.y());
    const double b = std::sin(2.3 * p.x() - 3.1 * p.z() + 0.7) * std::cos(5.3 * p.y() + 0.4);
    const double c = std::cos(1.7 * p.x() + 2.9 * p.y() + 2.2 * p.z());
    auto q = [](double v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 255.0))); };
    return cv::Vec3b(q(128 + 70 * a + 30 * c), q(128 + 60 * b + 30 * a), q(128 + 50 * c + 40 * b));
  }

  /// Renders an RGB-D frame at T_W_C. Depth (z, metres) beyond max_depth_m is
  /// invalid; noise: z += N(0, (sigma_a + sigma_b * z^2)) with the seed.
  RgbdFrame render(const PinholeCamera& cam, const SE3& T_W_C, double timestamp_s,
                   double sigma_a_m = 0.0, double sigma_b_per_m = 0.0, uint32_t seed = 1,
                   double max_depth_m = 10.0) const {
    cv::Mat depth(cam.height, cam.width, CV_32FC1, cv::Scalar(0));
    cv::Mat rgb(cam.height, cam.width, CV_8UC3, cv::Scalar(0, 0, 0));
    const Eigen::Matrix3d R = T_W_C.rotation();
    const Eigen::Vector3d o = T_W_C.translation();
#pragma omp parallel for schedule(static)
    for (int v = 0; v < cam.height; ++v) {
      for (int u = 0; u < cam.width; ++u) {
        const Eigen::Vector3d ray_c((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
        const Eigen::Vector3d dir = (R * ray_c).normalized();
        const double t = intersect(o, dir);
        if (!std::isfinite(t)) continue;
        const double z = t / ray_c.norm();
        if (z > max_depth_m) continue;
        depth.at<float>(v, u) = static_cast<float>(z);
        rgb.at<cv::Vec3b>(v, u) = surfaceColour(o + t * dir);
      }
    }
    if (sigma_a_m > 0.0 || sigma_b_per_m > 0.0) {
      std::mt19937 rng(seed);
      std::normal_distribution<float> g(0.0f, 1.0f);
      for (int v = 0; v < cam.height; ++v) {
        for (int u = 0; u < cam.width; ++u) {
          float& z = depth.at<float>(v, u);
          if (z > 0.0f) z += g(rng) * static_cast<float>(sigma_a_m + sigma_b_per_m * z * z);
          if (z < 0.0f) z = 0.0f;
        }
      }
    }
    return makeFrame(timestamp_s, rgb, depth);
  }

  /// The ideal pixel of `cam` that the forward model of `d` puts at raw pixel
  /// `raw` (Newton's method on distortPixel, independent of OpenCV's inverse).
  static Eigen::Vector2d idealPixel(const PinholeCamera& cam, const LensDistortion& d,
                                    const Eigen::Vector2d& raw) {
    Eigen::Vector2d p = raw;
    const Eigen::Vector2d hx(1e-4, 0.0), hy(0.0, 1e-4);
    for (int it = 0; it < 30; ++it) {
      const Eigen::Vector2d r = distortPixel(cam, d, p) - raw;
      if (r.norm() < 1e-10) break;
      Eigen::Matrix2d J;
      J.col(0) = (distortPixel(cam, d, p + hx) - distortPixel(cam, d, p - hx)) / 2e-4;
      J.col(1) = (distortPixel(cam, d, p + hy) - distortPixel(cam, d, p - hy)) / 2e-4;
      p -= J.inverse() * r;
    }
    return p;
  }

  /// The frame a camera with lens distortion `d` (and intrinsics `cam`) takes
  /// at T_W_C: each raw pixel ray-cast exactly along the ray of the ideal
  /// pixel that distorts onto it; depth is the camera-frame z of the hit.
  /// Noise-free; colour as render() gives it.
  RgbdFrame renderDistorted(const PinholeCamera& cam, const LensDistortion& d, const SE3& T_W_C,
                            double timestamp_s) const {
    cv::Mat depth(cam.height, cam.width, CV_32FC1, cv::Scalar(0));
    cv::Mat rgb(cam.height, cam.width, CV_8UC3, cv::Scalar(0, 0, 0));
    const Eigen::Matrix3d R = T_W_C.rotation();
    const Eigen::Vector3d o = T_W_C.translation();
#pragma omp parallel for schedule(static)
    for (int v = 0; v < cam.height; ++v) {
      for (int u = 0; u < cam.width; ++u) {
        const Eigen::Vector2d p = idealPixel(cam, d, Eigen::Vector2d(u, v));
        const Eigen::Vector3d ray_c((p.x() - cam.cx) / cam.fx, (p.y() - cam.cy) / cam.fy, 1.0);
        const Eigen::Vector3d dir = (R * ray_c).normalized();
        const double t = intersect(o, dir);
        if (!std::isfinite(t)) continue;
        depth.at<float>(v, u) = static_cast<float>(t / ray_c.norm());
        rgb.at<cv::Vec3b>(v, u) = surfaceColour(o + t * dir);
      }
    }
    return makeFrame(timestamp_s, rgb, depth);
  }

 private:
  cv::Vec3b surfaceColour(const Eigen::Vector3d& p) const {
    cv::Vec3b c = textured_ ? colour(p) : cv::Vec3b(128, 128, 128);
    if (patchwork_) {
      const double f = patchwork(p);
      for (int k = 0; k < 3; ++k) c[k] = cv::saturate_cast<uint8_t>(c[k] * f);
    }
    return c;
  }

  std::vector<Plane> planes_;
  std::vector<Box> boxes_;
  std::vector<Sphere> spheres_;
  bool textured_ = true;
  bool patchwork_ = false;
};

/// The Kinect camera at full resolution (640 x 480, f = 525 px).
inline PinholeCamera kinectCamera() {
  PinholeCamera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 525.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

/// The Kinect camera at half resolution (320 x 240, f = 262.5 px, centre
/// 159.5, 119.5), as the system-level tests render it.
inline PinholeCamera halfKinectCamera() { return kinectCamera().level(1); }

/// Pose from a translation and a rotation vector (radians).
inline SE3 poseFrom(const Eigen::Vector3d& t, const Eigen::Vector3d& w) {
  return SE3(so3Exp(w), t);
}

}  // namespace test
}  // namespace groundfusion
