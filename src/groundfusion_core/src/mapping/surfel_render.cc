// SurfelMap::predict(): CPU rendering of the active surfels.
//
// Pass A renders each surfel's centre as a point (z-buffered, nearest first):
// this is the index map for fusion, and where a pixel holds a centre it is
// that surfel which supplies depth (its plane at the pixel ray), normal and
// colour. Taking the nearest of several overlapping noisy splats instead
// would bias the prediction towards the camera by about a noise sigma.
// Pass B splats discs (radius from the surfel, footprint capped) only where
// they fill a pixel without a centre, or lie clearly in front of it (so a
// sparse near surface still occludes what is behind it).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "groundfusion_core/mapping/surfel_map.h"

namespace groundfusion {
namespace {

// Round to nearest (faster than std::lround; |x| far below the int range).
inline int fastRound(float x) {
  const float y = x + 0.5f;
  const int i = static_cast<int>(y);
  return i - (y < static_cast<float>(i));  // floor(y) without a libm call
}

constexpr uint64_t kEmpty = ~uint64_t(0);

inline uint64_t packKey(float z, uint32_t i) {
  uint32_t zbits;
  std::memcpy(&zbits, &z, sizeof(zbits));
  return (static_cast<uint64_t>(zbits) << 32) | i;
}
inline float keyDepth(uint64_t key) {
  const uint32_t zbits = static_cast<uint32_t>(key >> 32);
  float z;
  std::memcpy(&z, &zbits, sizeof(z));
  return z;
}
inline void atomicMin(uint64_t* slot, uint64_t key) {
  uint64_t cur = __atomic_load_n(slot, __ATOMIC_RELAXED);
  while (key < cur &&
         !__atomic_compare_exchange_n(slot, &cur, key, true, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {
  }
}

}  // namespace

ModelPrediction SurfelMap::predict(const PinholeCamera& camera, const SE3& T_W_C) const {
  const int w = camera.width, h = camera.height;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  ModelPrediction pred;
  pred.camera = camera;
  pred.T_W_C = T_W_C;
  pred.frame_index = last_frame_index_;
  pred.map_generation = generation_;
  pred.vertices = cv::Mat(h, w, CV_32FC3, cv::Scalar(nan, nan, nan));
  pred.normals = cv::Mat(h, w, CV_32FC3, cv::Scalar(nan, nan, nan));
  pred.intensity = cv::Mat::zeros(h, w, CV_32FC1);
  pred.depth = cv::Mat::zeros(h, w, CV_32FC1);
  pred.index = cv::Mat(h, w, CV_32SC1, cv::Scalar(-1));
  const size_t n = active_.size();
  if (n == 0) return pred;

  const SE3 T_C_W = T_W_C.inverse();
  const Eigen::Matrix3f R = T_C_W.rotation().cast<float>();
  const Eigen::Vector3f t = T_C_W.translation().cast<float>();
  const float fx = float(camera.fx), fy = float(camera.fy), cx = float(camera.cx),
              cy = float(camera.cy);
  const float ifx = 1.0f / fx, ify = 1.0f / fy;
  const float min_z = 0.05f;
  const int hmax = config_.max_splat_half_px;
  const bool unstable = config_.render_unstable;
  const float c_stable = config_.confidence_stable;
  auto rendered = [&](size_t i) { return unstable || active_.confidence[i] >= c_stable; };
  // Splats closer than this to a pixel's centre sample belong to its surface.
  auto tolerance = [&](float z) { return 0.005f + 3.0f * depthSigma(z); };

  // Pass A: centres.
  std::vector<uint64_t> abuf(static_cast<size_t>(w) * h, kEmpty);
  uint64_t* ab = abuf.data();
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; ++i) {
    if (!rendered(i)) continue;
    const Eigen::Vector3f p = R * Eigen::Vector3f(active_.px[i], active_.py[i], active_.pz[i]) + t;
    if (p.z() < min_z) continue;
    const int u = static_cast<int>(fastRound(fx * p.x() / p.z() + cx));
    const int v = static_cast<int>(fastRound(fy * p.y() / p.z() + cy));
    if (u < 0 || v < 0 || u >= w || v >= h) continue;
    atomicMin(ab + static_cast<size_t>(v) * w + u, packKey(p.z(), static_cast<uint32_t>(i)));
  }

  // Pass A2: of the centres on the nearest surface of a pixel, keep the one
  // nearest to the pixel centre (the minimum depth of several noisy samples
  // would be biased towards the camera). abuf keeps that surface's depth.
  std::vector<uint64_t> cbuf(static_cast<size_t>(w) * h, kEmpty);
  uint64_t* cb = cbuf.data();
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; ++i) {
    if (!rendered(i)) continue;
    const Eigen::Vector3f p = R * Eigen::Vector3f(active_.px[i], active_.py[i], active_.pz[i]) + t;
    if (p.z() < min_z) continue;
    const float uf = fx * p.x() / p.z() + cx, vf = fy * p.y() / p.z() + cy;
    const int u = static_cast<int>(fastRound(uf)), v = static_cast<int>(fastRound(vf));
    if (u < 0 || v < 0 || u >= w || v >= h) continue;
    const size_t pix = static_cast<size_t>(v) * w + u;
    const float zmin = keyDepth(ab[pix]);
    if (p.z() > zmin + tolerance(zmin)) continue;
    const float d2 = (uf - u) * (uf - u) + (vf - v) * (vf - v);  // < 0.5
    atomicMin(cb + pix, packKey(d2 + 1.0f, static_cast<uint32_t>(i)));
  }
#pragma omp parallel for schedule(static)
  for (size_t pix = 0; pix < cbuf.size(); ++pix) {
    if (cb[pix] == kEmpty) continue;
    const uint32_t i = static_cast<uint32_t>(cb[pix] & 0xffffffffu);
    const Eigen::Vector3f p = R * Eigen::Vector3f(active_.px[i], active_.py[i], active_.pz[i]) + t;
    ab[pix] = packKey(p.z(), i);
  }

  // Pass B: disc splats, where no centre sample of the same (or a nearer)
  // surface exists.
  std::vector<uint64_t> bbuf(static_cast<size_t>(w) * h, kEmpty);
  uint64_t* bb = bbuf.data();
#pragma omp parallel for schedule(dynamic, 4096)
  for (size_t i = 0; i < n; ++i) {
    if (!rendered(i)) continue;
    const Eigen::Vector3f p = R * Eigen::Vector3f(active_.px[i], active_.py[i], active_.pz[i]) + t;
    if (p.z() < min_z) continue;
    const float iz = 1.0f / p.z();
    const float r = active_.radius_m[i];
    const float r_px = r * std::fabs(fx) * iz;
    const int half = std::min(hmax, static_cast<int>(std::ceil(r_px - 0.5f)));
    if (half <= 0) continue;
    const Eigen::Vector3f nn = R * Eigen::Vector3f(active_.nx[i], active_.ny[i], active_.nz[i]);
    const int u0 = static_cast<int>(fastRound(fx * p.x() * iz + cx));
    const int v0 = static_cast<int>(fastRound(fy * p.y() * iz + cy));
    if (u0 + half < 0 || v0 + half < 0 || u0 - half >= w || v0 - half >= h) continue;
    const float np = nn.dot(p);
    const float r2 = r * r;
    const float tol = tolerance(p.z());
    for (int v = std::max(0, v0 - half); v <= std::min(h - 1, v0 + half); ++v) {
      const float ry = (v - cy) * ify;
      for (int u = std::max(0, u0 - half); u <= std::min(w - 1, u0 + half); ++u) {
        const size_t pix = static_cast<size_t>(v) * w + u;
        const uint64_t a = ab[pix];
        if (a != kEmpty && p.z() > keyDepth(a) - tol) continue;  // a centre is here
        const float rx = (u - cx) * ifx;
        // Ray (rx, ry, 1) meets the surfel plane at depth z = n.p / n.ray.
        const float denom = nn.x() * rx + nn.y() * ry + nn.z();
        // |denom| > 0.2 |ray|, squared (no sqrt in the inner loop).
        if (!(denom * denom > 0.04f * (rx * rx + ry * ry + 1.0f))) continue;
        const float z = np / denom;
        if (!(z > min_z)) continue;
        const float dx = rx * z - p.x(), dy = ry * z - p.y(), dz = z - p.z();
        if (dx * dx + dy * dy + dz * dz > r2) continue;
        atomicMin(bb + pix, packKey(z, static_cast<uint32_t>(i)));
      }
    }
  }

  int valid = 0;
#pragma omp parallel for schedule(static) reduction(+ : valid)
  for (int v = 0; v < h; ++v) {
    cv::Vec3f* V = pred.vertices.ptr<cv::Vec3f>(v);
    cv::Vec3f* N = pred.normals.ptr<cv::Vec3f>(v);
    float* I = pred.intensity.ptr<float>(v);
    float* D = pred.depth.ptr<float>(v);
    int32_t* X = pred.index.ptr<int32_t>(v);
    const float ry = (v - cy) * ify;
    for (int u = 0; u < w; ++u) {
      const size_t pix = static_cast<size_t>(v) * w + u;
      const uint64_t a = ab[pix], b = bb[pix];
      if (a != kEmpty) X[u] = static_cast<int32_t>(a & 0xffffffffu);
      const Eigen::Vector3f ray((u - cx) * ifx, ry, 1.0f);
      uint32_t i;
      float z;
      if (b != kEmpty && (a == kEmpty || keyDepth(b) < keyDepth(a))) {
        i = static_cast<uint32_t>(b & 0xffffffffu);
        z = keyDepth(b);
      } else if (a != kEmpty) {
        i = static_cast<uint32_t>(a & 0xffffffffu);
        z = keyDepth(a);  // centre depth; refined on the surfel's plane below
        const Eigen::Vector3f p =
            R * Eigen::Vector3f(active_.px[i], active_.py[i], active_.pz[i]) + t;
        const Eigen::Vector3f nn =
            R * Eigen::Vector3f(active_.nx[i], active_.ny[i], active_.nz[i]);
        const float den = nn.dot(ray);
        if (std::fabs(den) > 0.2f * ray.norm()) {
          const float zp = nn.dot(p) / den;
          if (zp > min_z && std::fabs(zp - z) < tolerance(z)) z = zp;
        }
      } else {
        continue;
      }
      Eigen::Vector3f nn = R * Eigen::Vector3f(active_.nx[i], active_.ny[i], active_.nz[i]);
      if (nn.dot(ray) > 0.0f) nn = -nn;  // face the camera
      V[u] = cv::Vec3f(ray.x() * z, ray.y() * z, z);
      N[u] = cv::Vec3f(nn.x(), nn.y(), nn.z());
      D[u] = z;
      I[u] = (0.299f * active_.red[i] + 0.587f * active_.green[i] + 0.114f * active_.blue[i]) /
             255.0f;
      ++valid;
    }
  }
  pred.valid_pixels = valid;
  return pred;
}

}  // namespace groundfusion
