// SurfelMap::predict(): CPU rendering of the active surfels.
//
// Every rendered surfel is transformed into the camera once (pass 1), and
// its centre pixel, depth and sub-pixel offset are kept for pass 2.
//
// Pass 1 z-buffers the centres (nearest first), which gives the depth of the
// nearest surface at each pixel. Pass 2 then chooses, among the centres that
// lie on that surface (within render_surface_sigmas of the depth noise behind
// the nearest one), the most confident surfel: it supplies depth (its plane
// at the pixel's ray), normal and colour, and it is the index map's entry for
// fusion. The nearest of several noisy samples would bias the prediction
// towards the camera, and the unstable surfels that fusion creates from the
// tail of the depth noise (measurements beyond the association gate) would
// otherwise show through a well-fused surface.
// Pass 3 (per pixel) collects the discs that cover the pixel (radius from the
// surfel, footprint capped at max_splat_half_px): its own chosen centre's and
// those of the chosen centres of its neighbours. The nearest disc defines the
// pixel's surface (so a sparse near surface still occludes what is behind
// it), and of the discs on that surface the most confident is rendered. (A
// pixel with a stable centre of its own keeps it unless a nearer surface
// covers it: only the neighbours clearly in front are evaluated there.)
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

inline uint32_t floatBits(float z) {
  uint32_t bits;
  std::memcpy(&bits, &z, sizeof(bits));
  return bits;
}
// Keys ordered by (non-negative) depth, then index.
inline uint64_t packKey(float z, uint32_t i) {
  return (static_cast<uint64_t>(floatBits(z)) << 32) | i;
}
inline float keyDepth(uint64_t key) {
  const uint32_t zbits = static_cast<uint32_t>(key >> 32);
  float z;
  std::memcpy(&z, &zbits, sizeof(z));
  return z;
}
// Keys ordered by decreasing (non-negative) confidence, then index.
inline uint64_t confidenceKey(float confidence, uint32_t i) {
  return (static_cast<uint64_t>(~floatBits(std::max(confidence, 0.0f))) << 32) | i;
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
  const size_t npix = static_cast<size_t>(w) * h;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  ModelPrediction pred;
  pred.camera = camera;
  pred.T_W_C = T_W_C;
  pred.frame_index = last_frame_index_;
  pred.map_generation = generation_;
  pred.vertices.create(h, w, CV_32FC3);
  pred.normals.create(h, w, CV_32FC3);
  pred.intensity.create(h, w, CV_32FC1);
  pred.depth.create(h, w, CV_32FC1);
  pred.index.create(h, w, CV_32SC1);
  const size_t n = active_.size();
  if (n == 0) {
    pred.vertices.setTo(cv::Scalar(nan, nan, nan));
    pred.normals.setTo(cv::Scalar(nan, nan, nan));
    pred.intensity.setTo(0.0f);
    pred.depth.setTo(0.0f);
    pred.index.setTo(-1);
    return pred;
  }

  const SE3 T_C_W = T_W_C.inverse();
  const Eigen::Matrix3f R = T_C_W.rotation().cast<float>();
  const Eigen::Vector3f t = T_C_W.translation().cast<float>();
  const float fx = float(camera.fx), fy = float(camera.fy), cx = float(camera.cx),
              cy = float(camera.cy);
  const float ifx = 1.0f / fx, ify = 1.0f / fy, afx = std::fabs(fx);
  const float min_z = 0.05f;
  const int hmax = config_.max_splat_half_px;
  const bool unstable = config_.render_unstable;
  const float c_stable = config_.confidence_stable;
  const float band_sigmas = config_.render_surface_sigmas;
  const float min_r_px = config_.min_splat_radius_px;
  // Depth band behind the nearest centre that belongs to the same surface.
  auto band = [&](float z) { return 0.005f + band_sigmas * depthSigma(z); };
  // A plane intersection this close to the centre's depth is trusted.
  auto tolerance = [&](float z) { return 0.005f + 3.0f * depthSigma(z); };

  RenderScratch& s = render_scratch_;
  s.depth_key.assign(npix, kEmpty);
  s.choice.assign(npix, kEmpty);
  s.proj_pix.resize(n);
  s.proj_z.resize(n);
  uint64_t* zb = s.depth_key.data();
  uint64_t* cb = s.choice.data();
  int32_t* proj_pix = s.proj_pix.data();
  float* proj_z = s.proj_z.data();
  const float *px = active_.px.data(), *py = active_.py.data(), *pz = active_.pz.data();
  const float* conf = active_.confidence.data();

  // Pass 1: transform and project every rendered surfel once; z-buffer the
  // centres.
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; ++i) {
    proj_pix[i] = -1;
    if (!unstable && conf[i] < c_stable) continue;
    const float x = R(0, 0) * px[i] + R(0, 1) * py[i] + R(0, 2) * pz[i] + t(0);
    const float y = R(1, 0) * px[i] + R(1, 1) * py[i] + R(1, 2) * pz[i] + t(1);
    const float z = R(2, 0) * px[i] + R(2, 1) * py[i] + R(2, 2) * pz[i] + t(2);
    if (!(z >= min_z)) continue;
    const float iz = 1.0f / z;
    const int u = fastRound(fx * x * iz + cx), v = fastRound(fy * y * iz + cy);
    if (u < 0 || v < 0 || u >= w || v >= h) continue;
    const int32_t pix = v * w + u;
    proj_pix[i] = pix;
    proj_z[i] = z;
    atomicMin(zb + pix, packKey(z, static_cast<uint32_t>(i)));
  }

  // Pass 2: the most confident centre on each pixel's nearest surface.
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; ++i) {
    const int32_t pix = proj_pix[i];
    if (pix < 0) continue;
    const float zmin = keyDepth(zb[pix]);
    if (proj_z[i] > zmin + band(zmin)) continue;
    atomicMin(cb + pix, confidenceKey(conf[i], static_cast<uint32_t>(i)));
  }

  // The chosen centre of each pixel in camera coordinates.
  s.centres.resize(npix);
  s.centre_z.resize(npix);
  s.centre_half.resize(npix);
  CentreRecord* centres = s.centres.data();
  float* centre_z = s.centre_z.data();
  int8_t* centre_half = s.centre_half.data();
  s.centre_conf.resize(npix);
  float* centre_conf = s.centre_conf.data();
#pragma omp parallel for schedule(static)
  for (size_t pix = 0; pix < npix; ++pix) {
    const uint64_t key = cb[pix];
    if (key == kEmpty) {
      centre_z[pix] = inf;
      centre_half[pix] = -1;
      centre_conf[pix] = -1.0f;
      continue;
    }
    const uint32_t i = static_cast<uint32_t>(key & 0xffffffffu);
    CentreRecord& c = centres[pix];
    const HotSurfel& hs = hot_[i];
    const Eigen::Vector3f p = R * Eigen::Vector3f(hs.p[0], hs.p[1], hs.p[2]) + t;
    const Eigen::Vector3f nn = R * Eigen::Vector3f(hs.n[0], hs.n[1], hs.n[2]);
    c.p[0] = p.x(); c.p[1] = p.y(); c.p[2] = p.z();
    c.n[0] = nn.x(); c.n[1] = nn.y(); c.n[2] = nn.z();
    // Discs at least min_splat_radius_px wide, so that the chosen centres
    // (about one per pixel, anywhere within it) leave no gaps.
    c.radius_m = std::max(hs.radius_m, min_r_px * p.z() / afx);
    c.radius2 = c.radius_m * c.radius_m;
    c.np = c.n[0] * c.p[0] + c.n[1] * c.p[1] + c.n[2] * c.p[2];
    c.confidence = hs.confidence;
    c.intensity =
        (0.299f * active_.red[i] + 0.587f * active_.green[i] + 0.114f * active_.blue[i]) / 255.0f;
    c.index = static_cast<int32_t>(i);
    centre_z[pix] = p.z();
    centre_conf[pix] = c.confidence;
    const float r_px = c.radius_m * afx / p.z();
    centre_half[pix] = static_cast<int8_t>(std::min(hmax, static_cast<int>(std::ceil(r_px - 0.5f))));
  }

  // Pass 3 (per pixel): splats of the neighbouring centres, then the output.
  int valid = 0;
#pragma omp parallel for schedule(dynamic, 8) reduction(+ : valid)
  for (int v = 0; v < h; ++v) {
    cv::Vec3f* V = pred.vertices.ptr<cv::Vec3f>(v);
    cv::Vec3f* N = pred.normals.ptr<cv::Vec3f>(v);
    float* I = pred.intensity.ptr<float>(v);
    float* D = pred.depth.ptr<float>(v);
    int32_t* X = pred.index.ptr<int32_t>(v);
    const float ry = (v - cy) * ify;
    const int v0 = std::max(0, v - hmax), v1 = std::min(h - 1, v + hmax);
    struct Candidate {
      float z;
      int32_t pix;
    };
    Candidate cand[(2 * 8 + 1) * (2 * 8 + 1)];
    for (int u = 0; u < w; ++u) {
      const size_t pix = static_cast<size_t>(v) * w + u;
      X[u] = centre_z[pix] < inf ? centres[pix].index : -1;
      const float rx = (u - cx) * ifx;
      const float ray2 = rx * rx + ry * ry + 1.0f;
      // The discs covering the pixel: its own centre's and its neighbours'.
      // With a centre of its own, only the neighbours clearly in front of it
      // (a nearer surface) or more confident than it can change the result.
      const float za = centre_z[pix];
      const float zlimit = za < inf && centre_conf[pix] >= c_stable ? za - band(za) : inf;
      int nc = 0;
      float zbest = inf;
      const int u0 = std::max(0, u - hmax), u1 = std::min(w - 1, u + hmax);
      for (int vv = v0; vv <= v1; ++vv) {
        const int dy = std::abs(vv - v);
        const size_t row = static_cast<size_t>(vv) * w;
        for (int uu = u0; uu <= u1; ++uu) {
          const size_t q = row + uu;
          const int half = centre_half[q];  // -1: no centre
          if (q != pix && !(centre_z[q] < zlimit)) continue;  // also skips empty ones
          if (std::max(dy, std::abs(uu - u)) > half) continue;
          const CentreRecord& c = centres[q];
          // Ray (rx, ry, 1) meets the surfel plane at depth z = n.p / n.ray.
          const float denom = c.n[0] * rx + c.n[1] * ry + c.n[2];
          // |denom| > 0.2 |ray|, squared (no sqrt in the inner loop).
          const bool facing = denom * denom > 0.04f * ray2;
          float z = facing ? c.np / denom : 0.0f;
          if (q == pix) {
            // The pixel's own centre: its plane if that is near the centre's
            // depth, else the centre's depth.
            if (!(facing && z > min_z && std::fabs(z - c.p[2]) < tolerance(c.p[2]))) z = c.p[2];
          } else {
            if (!facing || !(z > min_z)) continue;
            const float dx = rx * z - c.p[0], dyy = ry * z - c.p[1], dz = z - c.p[2];
            if (dx * dx + dyy * dyy + dz * dz > c.radius2) continue;
          }
          cand[nc++] = {z, static_cast<int32_t>(q)};
          zbest = std::min(zbest, z);
        }
      }
      const CentreRecord* src = nullptr;
      float z = 0.0f;
      if (nc > 0) {
        // The most confident disc on the nearest surface.
        const float zcut = zbest + band(zbest);
        uint64_t best = kEmpty;
        for (int k = 0; k < nc; ++k) {
          if (cand[k].z > zcut) continue;
          const CentreRecord& c = centres[cand[k].pix];
          const uint64_t key = confidenceKey(c.confidence, static_cast<uint32_t>(c.index));
          if (key < best) {
            best = key;
            src = &c;
            z = cand[k].z;
          }
        }
      }
      if (src == nullptr) {
        V[u] = cv::Vec3f(nan, nan, nan);
        N[u] = cv::Vec3f(nan, nan, nan);
        D[u] = 0.0f;
        I[u] = 0.0f;
        continue;
      }
      float n0 = src->n[0], n1 = src->n[1], n2 = src->n[2];
      if (n0 * rx + n1 * ry + n2 > 0.0f) {  // face the camera
        n0 = -n0;
        n1 = -n1;
        n2 = -n2;
      }
      V[u] = cv::Vec3f(rx * z, ry * z, z);
      N[u] = cv::Vec3f(n0, n1, n2);
      D[u] = z;
      I[u] = src->intensity;
      ++valid;
    }
  }
  pred.valid_pixels = valid;
  return pred;
}

}  // namespace groundfusion
