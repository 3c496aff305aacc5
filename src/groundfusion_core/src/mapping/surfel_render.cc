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
// it), and of the discs on that surface the most confident is rendered; its
// intensity is the mean of those discs' colours, each weighted by
// 1 - (distance of the pixel's ray from the disc's centre / radius)^2
// (blend_colour), so that the texture is interpolated between the centres
// and does not shift towards the most confident ones. (A
// pixel with a stable centre of its own keeps it unless a nearer surface
// covers it: only the neighbours clearly in front are evaluated there.)
// A pixel that no disc within max_splat_half_px covers takes the discs of
// the centres up to hole_fill_half_px away (fusion at half resolution puts
// the centres ~2 px apart). Before pass 3, unstable centres floating alone
// in front of a surface (single measurements from the far tail of the depth
// noise) are removed from the centre grid.
// The chosen centres are kept as a structure of arrays on a padded pixel
// grid, so that pass 3 runs along each row with contiguous vector loads and
// no bounds checks; it evaluates every (pixel, neighbour offset) pair once.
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
// The bits of non-negative floats order as the floats.
inline float bitsFloat(uint32_t bits) {
  float z;
  std::memcpy(&z, &bits, sizeof(z));
  return z;
}
// Keys ordered by decreasing (non-negative) confidence, then index.
inline uint64_t confidenceKey(float confidence, uint32_t i) {
  return (static_cast<uint64_t>(~floatBits(std::max(confidence, 0.0f))) << 32) | i;
}
template <typename T>
inline void atomicMin(T* slot, T key) {
  T cur = __atomic_load_n(slot, __ATOMIC_RELAXED);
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
  const bool blend = config_.blend_colour;
  // Depth band behind the nearest centre that belongs to the same surface.
  auto band = [&](float z) { return 0.005f + band_sigmas * depthSigma(z); };

  RenderScratch& s = render_scratch_;
  s.depth_bits.resize(npix);
  s.choice.resize(npix);
  {
    uint32_t* zb0 = s.depth_bits.data();
    uint64_t* cb0 = s.choice.data();
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < npix; ++i) {
      zb0[i] = ~uint32_t(0);
      cb0[i] = kEmpty;
    }
  }
  s.proj_pix.resize(n);
  s.proj_z.resize(n);
  uint32_t* zb = s.depth_bits.data();
  uint64_t* cb = s.choice.data();
  int32_t* proj_pix = s.proj_pix.data();
  float* proj_z = s.proj_z.data();
  const float *px = active_.px.data(), *py = active_.py.data(), *pz = active_.pz.data();
  const float* conf = active_.confidence.data();

  // Pass 1: transform and project every rendered surfel once; z-buffer the
  // centres. (Dynamic schedules here and below: the work per surfel or row
  // depends on where the surface is; every result is independent of the
  // order.)
#pragma omp parallel for schedule(dynamic, 4096)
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
    atomicMin(zb + pix, floatBits(z));
  }

  // Pass 2: the most confident centre on each pixel's nearest surface.
#pragma omp parallel for schedule(dynamic, 4096)
  for (size_t i = 0; i < n; ++i) {
    const int32_t pix = proj_pix[i];
    if (pix < 0) continue;
    const float zmin = bitsFloat(zb[pix]);
    if (proj_z[i] > zmin + band(zmin)) continue;
    atomicMin<uint64_t>(cb + pix, confidenceKey(conf[i], static_cast<uint32_t>(i)));
  }

  // The chosen centre of each pixel in camera coordinates, on the padded
  // grid (the padding is laid out once per image size and never written).
  const int hfill = std::max(hmax, config_.hole_fill_half_px);
  const int P = hfill, W = w + 2 * P;
  const size_t ngrid = static_cast<size_t>(W) * (h + 2 * P);
  if (s.width != w || s.height != h || s.pad != P) {
    for (auto* a : {&s.z, &s.limit, &s.half, &s.px, &s.py, &s.nx, &s.ny, &s.nz, &s.np, &s.radius2,
                    &s.confidence, &s.intensity}) {
      a->assign(ngrid, 0.0f);
    }
    s.index.assign(ngrid, -1);
    std::fill(s.z.begin(), s.z.end(), inf);
    std::fill(s.limit.begin(), s.limit.end(), inf);
    std::fill(s.half.begin(), s.half.end(), -1.0f);
    s.width = w;
    s.height = h;
    s.pad = P;
  }
  float* __restrict__ gz = s.z.data();
  float* __restrict__ glimit = s.limit.data();
  float* __restrict__ ghalf = s.half.data();
  float* __restrict__ gpx = s.px.data();
  float* __restrict__ gpy = s.py.data();
  float* __restrict__ gnx = s.nx.data();
  float* __restrict__ gny = s.ny.data();
  float* __restrict__ gnz = s.nz.data();
  float* __restrict__ gnp = s.np.data();
  float* __restrict__ gr2 = s.radius2.data();
  float* __restrict__ gconf = s.confidence.data();
  float* __restrict__ gint = s.intensity.data();
  int32_t* __restrict__ gidx = s.index.data();
  const HotSurfel* hot = hot_.data();
  const float *red = active_.red.data(), *green = active_.green.data(),
              *blue = active_.blue.data();
#pragma omp parallel for schedule(dynamic, 8)
  for (int v = 0; v < h; ++v) {
    const size_t row = static_cast<size_t>(v) * w;
    const size_t grow = static_cast<size_t>(v + P) * W + P;
    for (int u = 0; u < w; ++u) {
      const uint64_t key = cb[row + u];
      const size_t g = grow + u;
      if (key == kEmpty) {
        gz[g] = inf;
        glimit[g] = inf;
        continue;
      }
      const uint32_t i = static_cast<uint32_t>(key & 0xffffffffu);
      const HotSurfel& hs = hot[i];
      const Eigen::Vector3f p = R * Eigen::Vector3f(hs.p[0], hs.p[1], hs.p[2]) + t;
      const Eigen::Vector3f nn = R * Eigen::Vector3f(hs.n[0], hs.n[1], hs.n[2]);
      // Discs at least min_splat_radius_px wide, so that the chosen centres
      // (about one per pixel, anywhere within it) leave no gaps.
      const float radius_m = std::max(hs.radius_m, min_r_px * p.z() / afx);
      const float r_px = radius_m * afx / p.z();
      gz[g] = p.z();
      // (Capped at the fallback's footprint; for the distances within
      // max_splat_half_px, half >= d is the same test as with hmax's cap.)
      ghalf[g] = static_cast<float>(std::min(hfill, static_cast<int>(std::ceil(r_px - 0.5f))));
      gpx[g] = p.x();
      gpy[g] = p.y();
      gnx[g] = nn.x();
      gny[g] = nn.y();
      gnz[g] = nn.z();
      gnp[g] = nn.x() * p.x() + nn.y() * p.y() + nn.z() * p.z();
      gr2[g] = radius_m * radius_m;
      gconf[g] = std::max(hs.confidence, 0.0f);
      glimit[g] = hs.confidence >= c_stable ? p.z() - band(p.z()) : inf;
      gint[g] = (0.299f * red[i] + 0.587f * green[i] + 0.114f * blue[i]) / 255.0f;
      gidx[g] = static_cast<int32_t>(i);
    }
  }

  // Unstable centres floating alone in front of a surface (no other centre
  // within hole_fill_half_px within 5 mm + 3 depth-noise sigmas of their
  // depth, some farther behind) are not
  // rendered: a single measurement in the tail of the depth noise (beyond
  // noise_tail_sigmas of the surface) would otherwise be drawn as a disc in
  // front of the fused surface. Fusion removes them once they are seen
  // through; the prediction of the frame that created one must not show it.
  {
    std::vector<size_t> drops;
#pragma omp parallel
    {
      std::vector<size_t> local;
#pragma omp for schedule(dynamic, 8) nowait
      for (int v = 0; v < h; ++v) {
        const size_t grow = static_cast<size_t>(v + P) * W + P;
        for (int u = 0; u < w; ++u) {
          const size_t g = grow + u;
          const float za = gz[g];
          if (!(za < inf) || gconf[g] >= c_stable) continue;
          const float b = 0.005f + 3.0f * depthSigma(za);
          bool supported = false, behind = false;
          for (int dv = -hfill; dv <= hfill && !supported; ++dv) {
            const float* zrow = gz + static_cast<ptrdiff_t>(g) + static_cast<ptrdiff_t>(dv) * W;
            for (int du = -hfill; du <= hfill; ++du) {
              const float zq = zrow[du];
              if ((dv == 0 && du == 0) || !(zq < inf)) continue;
              if (zq - za <= b && za - zq <= b) {
                supported = true;
                break;
              }
              behind |= zq > za + b;
            }
          }
          if (!supported && behind) local.push_back(g);
        }
      }
#pragma omp critical
      drops.insert(drops.end(), local.begin(), local.end());
    }
    for (const size_t g : drops) {
      gz[g] = inf;
      glimit[g] = inf;
    }
  }

  // Pass 3 (per pixel, vectorised along each row): the discs covering the
  // pixel are its own centre's and those of its neighbours within their
  // footprint. Sweep A evaluates every (neighbour offset, pixel) pair once
  // and keeps the depth of each covering disc (+inf: does not cover) and the
  // nearest; sweep B chooses the most confident disc on the nearest surface.
  // Offsets within max_splat_half_px (k < K, k = 0 is the pixel itself),
  // then the fallback's ring (K <= k < K_fill).
  const int K = (2 * hmax + 1) * (2 * hmax + 1);
  const int K_fill = (2 * hfill + 1) * (2 * hfill + 1);
  std::vector<ptrdiff_t> offset(K_fill);
  std::vector<float> dist(K_fill);
  {
    int k = 1;
    offset[0] = 0;
    dist[0] = 0.0f;
    for (int ring = 1; ring <= 2; ++ring) {
      for (int dv = -hfill; dv <= hfill; ++dv) {
        for (int du = -hfill; du <= hfill; ++du) {
          const int d = std::max(std::abs(dv), std::abs(du));
          if (d == 0 || (ring == 1) != (d <= hmax)) continue;
          offset[k] = static_cast<ptrdiff_t>(dv) * W + du;
          dist[k] = static_cast<float>(d);
          ++k;
        }
      }
    }
  }
  std::vector<float> ray_x(w);
  for (int u = 0; u < w; ++u) ray_x[u] = (u - cx) * ifx;
  const float* __restrict__ rxs = ray_x.data();
  const float noise_a = config_.depth_noise_a_m, noise_b = config_.depth_noise_b_per_m;
  int valid = 0;
#pragma omp parallel reduction(+ : valid)
  {
    std::vector<float> zbuf(static_cast<size_t>(K) * w), zbest_row(w), bz_row(w);
    std::vector<float> blend_row(w);  // the blended intensity (-1: none)
    float* __restrict__ bint = blend_row.data();
    std::vector<int32_t> bk_row(w);
    float* __restrict__ zk_all = zbuf.data();
    float* __restrict__ zbest = zbest_row.data();
    float* __restrict__ bzr = bz_row.data();
    int32_t* __restrict__ bkr = bk_row.data();
#pragma omp for schedule(dynamic, 8)
    for (int v = 0; v < h; ++v) {
      const float ry = (v - cy) * ify;
      const size_t base = static_cast<size_t>(v + P) * W + P;
      const float* __restrict__ z0 = gz + base;
      const float* __restrict__ zlim = glimit + base;
      // Sweep A, the pixel's own centre: its plane if that is near the
      // centre's depth, else the centre's depth. With a stable centre of its
      // own, only neighbours clearly in front of it (nearer than `limit`, a
      // nearer surface) can change the result.
      {
        float* __restrict__ zk = zk_all;
        const float *__restrict__ nx0 = gnx + base, *__restrict__ ny0 = gny + base,
                    *__restrict__ nz0 = gnz + base, *__restrict__ np0 = gnp + base;
#pragma omp simd
        for (int u = 0; u < w; ++u) {
          const float rx = rxs[u];
          const float ray2 = rx * rx + ry * ry + 1.0f;
          // za = +inf (no centre) gives zk = +inf without a test.
          const float za = z0[u];
          const float denom = nx0[u] * rx + ny0[u] * ry + nz0[u];
          const bool facing = denom * denom > 0.04f * ray2;
          const float zp = np0[u] / denom;
          const float da = za - 0.4f;
          const float sig = noise_a + noise_b * da * da;
          const float tol = 0.005f + 3.0f * sig;
          const bool plane = facing & (zp > min_z) & (zp - za < tol) & (za - zp < tol);
          const float zkv = plane ? zp : za;
          zk[u] = zkv;
          zbest[u] = zkv;
        }
      }
      // Sweep A, the neighbours: ray (rx, ry, 1) meets the disc's plane at
      // depth z = n.p / n.ray; |n.ray| > 0.2 |ray| (squared) and within the
      // radius of the centre.
      for (int k = 1; k < K; ++k) {
        const ptrdiff_t o = static_cast<ptrdiff_t>(base) + offset[k];
        const float d = dist[k];
        const float *__restrict__ zq = gz + o, *__restrict__ hq = ghalf + o,
                    *__restrict__ xq = gpx + o, *__restrict__ yq = gpy + o,
                    *__restrict__ nxq = gnx + o, *__restrict__ nyq = gny + o,
                    *__restrict__ nzq = gnz + o, *__restrict__ npq = gnp + o,
                    *__restrict__ r2q = gr2 + o;
        float* __restrict__ zk = zk_all + static_cast<size_t>(k) * w;
#pragma omp simd
        for (int u = 0; u < w; ++u) {
          const float rx = rxs[u];
          const float ray2 = rx * rx + ry * ry + 1.0f;
          const float denom = nxq[u] * rx + nyq[u] * ry + nzq[u];
          const float z = npq[u] / denom;
          const float dx = rx * z - xq[u], dy = ry * z - yq[u], dz = z - zq[u];
          const bool ok = (zq[u] < zlim[u]) & (hq[u] >= d) & (denom * denom > 0.04f * ray2) &
                          (z > min_z) & (dx * dx + dy * dy + dz * dz <= r2q[u]);
          zk[u] = ok ? z : inf;
          zbest[u] = std::min(zbest[u], zk[u]);
        }
      }
      // Sweep B: of the discs on the nearest surface (within band() behind
      // the nearest), the most confident (ties: the lower index). Pixels
      // without a disc (zbest = +inf) choose garbage that is not used.
      {
        float* __restrict__ zcut = bzr;  // the cut, then the chosen depth
#pragma omp simd
        for (int u = 0; u < w; ++u) {
          const float zn = zbest[u];
          const float dn = zn - 0.4f;
          zcut[u] = zn + (0.005f + band_sigmas * (noise_a + noise_b * dn * dn));
        }
        float bconf_row[1024], sw_row[1024], swi_row[1024];
        int32_t bidx_row[1024], bk_row[1024];
        for (int u0 = 0; u0 < w; u0 += 1024) {
          const int nu = std::min(1024, w - u0);
#pragma omp simd
          for (int j = 0; j < nu; ++j) {
            bconf_row[j] = -1.0f;
            bidx_row[j] = 0;
            bk_row[j] = 0;
            sw_row[j] = 0.0f;
            swi_row[j] = 0.0f;
          }
          const float* __restrict__ zc = zcut + u0;
          const float* __restrict__ rx0 = rxs + u0;
          for (int k = 0; k < K; ++k) {
            const ptrdiff_t o = static_cast<ptrdiff_t>(base) + offset[k] + u0;
            const float* __restrict__ cq = gconf + o;
            const int32_t* __restrict__ iq = gidx + o;
            const float* __restrict__ zk = zk_all + static_cast<size_t>(k) * w + u0;
            const float *__restrict__ xq = gpx + o, *__restrict__ yq = gpy + o,
                        *__restrict__ zq = gz + o, *__restrict__ r2q = gr2 + o,
                        *__restrict__ iq_int = gint + o;
#pragma omp simd
            for (int j = 0; j < nu; ++j) {
              const float c = cq[j];
              const int32_t i = iq[j];
              const float z = zk[j];
              const bool on = (z <= zc[j]) & (z < inf);
              const bool better =
                  on & ((c > bconf_row[j]) | ((c == bconf_row[j]) & (i < bidx_row[j])));
              bconf_row[j] = better ? c : bconf_row[j];
              bidx_row[j] = better ? i : bidx_row[j];
              bk_row[j] = better ? k : bk_row[j];
              // The colour weight: the distance from the disc's centre to where
              // the pixel's ray meets it, against its radius (the pixel's own
              // centre, whose small disc need not reach the ray, keeps a weight
              // above 0). Computed for every disc, then selected: the loop is
              // vectorised (this file is built with -fno-trapping-math).
              const float dx = rx0[j] * z - xq[j], dy = ry * z - yq[j], dz = z - zq[j];
              const float w1 = 1.0f - (dx * dx + dy * dy + dz * dz) / r2q[j];
              const float wb = on ? (w1 > 1e-3f ? w1 : 1e-3f) : 0.0f;
              sw_row[j] += wb;
              swi_row[j] += wb * iq_int[j];
            }
          }
          for (int j = 0; j < nu; ++j) {
            const int u = u0 + j;
            bkr[u] = bk_row[j];
            bzr[u] = zbest[u] < inf ? zk_all[static_cast<size_t>(bk_row[j]) * w + u] : inf;
            bint[u] = blend && sw_row[j] > 0.0f ? swi_row[j] / sw_row[j] : -1.0f;
          }
        }
      }
      // Fallback for the pixels no disc within max_splat_half_px covers:
      // the discs of the centres in the ring up to hole_fill_half_px, with
      // the same tests and choice.
      if (K_fill > K) {
        struct Candidate {
          float z;
          int k;
        };
        Candidate cand[(2 * 8 + 1) * (2 * 8 + 1)];
        for (int u = 0; u < w; ++u) {
          if (bzr[u] < inf) continue;
          const float rx = rxs[u];
          const float ray2 = rx * rx + ry * ry + 1.0f;
          float zb = inf;
          int nc = 0;
          for (int k = K; k < K_fill; ++k) {
            const size_t q = base + offset[k] + u;
            const float zq = gz[q];
            if (!(zq < inf) || ghalf[q] < dist[k]) continue;
            const float denom = gnx[q] * rx + gny[q] * ry + gnz[q];
            const float z = gnp[q] / denom;
            const float dx = rx * z - gpx[q], dy = ry * z - gpy[q], dz = z - zq;
            if (denom * denom > 0.04f * ray2 && z > min_z && dx * dx + dy * dy + dz * dz <= gr2[q]) {
              cand[nc++] = {z, k};
              zb = std::min(zb, z);
            }
          }
          if (nc == 0) continue;
          const float zcut = zb + band(zb);
          float bconf = -1.0f;
          int32_t bidx = 0;
          for (int j = 0; j < nc; ++j) {
            if (cand[j].z > zcut) continue;
            const size_t q = base + offset[cand[j].k] + u;
            const float c = gconf[q];
            const int32_t i = gidx[q];
            if (c > bconf || (c == bconf && i < bidx)) {
              bconf = c;
              bidx = i;
              bzr[u] = cand[j].z;
              bkr[u] = cand[j].k;
            }
          }
        }
      }
      // Output.
      cv::Vec3f* V = pred.vertices.ptr<cv::Vec3f>(v);
      cv::Vec3f* N = pred.normals.ptr<cv::Vec3f>(v);
      float* I = pred.intensity.ptr<float>(v);
      float* D = pred.depth.ptr<float>(v);
      int32_t* X = pred.index.ptr<int32_t>(v);
      const int32_t* idx0 = gidx + base;
      for (int u = 0; u < w; ++u) {
        X[u] = z0[u] < inf ? idx0[u] : -1;
        const float z = bzr[u];
        if (!(z < inf)) {
          V[u] = cv::Vec3f(nan, nan, nan);
          N[u] = cv::Vec3f(nan, nan, nan);
          D[u] = 0.0f;
          I[u] = 0.0f;
          continue;
        }
        const size_t q = base + offset[bkr[u]] + u;
        const float rx = rxs[u];
        float n0 = gnx[q], n1 = gny[q], n2 = gnz[q];
        if (n0 * rx + n1 * ry + n2 > 0.0f) {  // face the camera
          n0 = -n0;
          n1 = -n1;
          n2 = -n2;
        }
        V[u] = cv::Vec3f(rx * z, ry * z, z);
        N[u] = cv::Vec3f(n0, n1, n2);
        D[u] = z;
        // (The fallback's pixels, covered by no disc within
        // max_splat_half_px, have no blend: the chosen disc's colour.)
        I[u] = bint[u] >= 0.0f ? bint[u] : gint[q];
        ++valid;
      }
    }
  }
  pred.valid_pixels = valid;
  return pred;
}

}  // namespace groundfusion
