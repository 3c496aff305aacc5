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
//
// predict() runs the passes in order, each a function below: zBufferCentres
// (passes 1 and 2), layOutCentreGrid, dropFloatingCentres and renderDiscs
// (pass 3, whose per-row sweeps are the functions of the anonymous
// namespace, on a DiscGrid).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "groundfusion_core/mapping/surfel_map.h"

namespace groundfusion {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kMinZ = 0.05f;  // nearest rendered depth, metres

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

// What pass 3 reads: the chosen centres on the padded grid (the arrays of
// RenderScratch, camera coordinates; z = +inf where there is no centre), the
// neighbour offsets, and the parameters of the sweeps. Offsets k < K lie
// within max_splat_half_px (k = 0 is the pixel itself), K <= k < K_fill form
// the fallback's ring up to hole_fill_half_px; dist[k] is the offset's
// Chebyshev distance in pixels.
struct DiscGrid {
  const float *z, *limit, *half, *px, *py, *nx, *ny, *nz, *np, *radius2, *confidence,
      *intensity;
  const int32_t* index;
  int w = 0;                   // image width
  int P = 0, W = 0;            // padding and row pitch (w + 2 P) of the grid
  int K = 0, K_fill = 0;
  std::vector<ptrdiff_t> offset;  // K_fill grid offsets
  std::vector<float> dist;        // K_fill distances
  std::vector<float> ray_x;       // (u - cx) / fx per column
  float noise_a = 0.0f, noise_b = 0.0f;  // depth noise model (SurfelMapConfig)
  float band_sigmas = 0.0f;              // render_surface_sigmas
  bool blend = true;                     // blend_colour
  bool write_index = true;               // the index image is at this grid's resolution
  // Grid index of pixel (0, v).
  size_t rowBase(int v) const { return static_cast<size_t>(v + P) * W + P; }
};

// Depth band behind the nearest disc that belongs to the same surface: 5 mm
// plus `sigmas` of the depth noise a + b (z - 0.4)^2.
inline float surfaceBand(float z, float noise_a, float noise_b, float sigmas) {
  const float d = z - 0.4f;
  return 0.005f + sigmas * (noise_a + noise_b * d * d);
}

// The neighbour offsets of a grid of row pitch W (see DiscGrid).
void layOutOffsets(int hmax, int hfill, int W, DiscGrid* g) {
  g->K = (2 * hmax + 1) * (2 * hmax + 1);
  g->K_fill = (2 * hfill + 1) * (2 * hfill + 1);
  g->offset.assign(g->K_fill, 0);
  g->dist.assign(g->K_fill, 0.0f);
  int k = 1;
  for (int ring = 1; ring <= 2; ++ring) {
    for (int dv = -hfill; dv <= hfill; ++dv) {
      for (int du = -hfill; du <= hfill; ++du) {
        const int d = std::max(std::abs(dv), std::abs(du));
        if (d == 0 || (ring == 1) != (d <= hmax)) continue;
        g->offset[k] = static_cast<ptrdiff_t>(dv) * W + du;
        g->dist[k] = static_cast<float>(d);
        ++k;
      }
    }
  }
}

// One thread's row buffers of pass 3.
//
// The per-row sweeps below are forced inline into pass 3's row loop, where
// these buffers are allocated: with the allocation in view the compiler can
// tell that they alias nothing else and vectorises the sweeps' loops as it
// would inline code (out of line, the last loop of chooseDiscs stays scalar).
struct RowBuffers {
  RowBuffers(int K, int w)
      : zk(static_cast<size_t>(K) * w), zbest(w), z(w), blend(w), k(w) {}
  std::vector<float> zk;     // per offset k < K: depth of its disc at each pixel, +inf = none
  std::vector<float> zbest;  // nearest covering disc
  std::vector<float> z;      // the cut, then the chosen disc's depth (+inf = none)
  std::vector<float> blend;  // the blended intensity (-1: none)
  std::vector<int32_t> k;    // offset of the chosen disc
};

// Sweep A, the pixel's own centre: its plane if that is near the centre's
// depth, else the centre's depth. With a stable centre of its own, only
// neighbours clearly in front of it (nearer than `limit`, a nearer surface)
// can change the result.
[[gnu::always_inline]] inline void sweepOwnCentre(const DiscGrid& g, float ry, size_t base,
                                                  RowBuffers* rb) {
  const int w = g.w;
  const float* __restrict__ rxs = g.ray_x.data();
  const float noise_a = g.noise_a, noise_b = g.noise_b;
  const float* __restrict__ z0 = g.z + base;
  float* __restrict__ zk = rb->zk.data();
  float* __restrict__ zbest = rb->zbest.data();
  const float *__restrict__ nx0 = g.nx + base, *__restrict__ ny0 = g.ny + base,
              *__restrict__ nz0 = g.nz + base, *__restrict__ np0 = g.np + base;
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
    const bool plane = facing & (zp > kMinZ) & (zp - za < tol) & (za - zp < tol);
    const float zkv = plane ? zp : za;
    zk[u] = zkv;
    zbest[u] = zkv;
  }
}

// Sweep A, the neighbours within max_splat_half_px: ray (rx, ry, 1) meets the
// disc's plane at depth z = n.p / n.ray; |n.ray| > 0.2 |ray| (squared) and
// within the radius of the centre. Keeps each disc's depth and the nearest.
[[gnu::always_inline]] inline void sweepNeighbours(const DiscGrid& g, float ry, size_t base,
                                                   RowBuffers* rb) {
  const int w = g.w, K = g.K;
  const ptrdiff_t* offset = g.offset.data();
  const float* dist = g.dist.data();
  const float* __restrict__ rxs = g.ray_x.data();
  const float *__restrict__ gz = g.z, *__restrict__ ghalf = g.half, *__restrict__ gpx = g.px,
              *__restrict__ gpy = g.py, *__restrict__ gnx = g.nx, *__restrict__ gny = g.ny,
              *__restrict__ gnz = g.nz, *__restrict__ gnp = g.np, *__restrict__ gr2 = g.radius2;
  const float* __restrict__ zlim = g.limit + base;
  float* __restrict__ zk_all = rb->zk.data();
  float* __restrict__ zbest = rb->zbest.data();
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
                      (z > kMinZ) & (dx * dx + dy * dy + dz * dz <= r2q[u]);
      zk[u] = ok ? z : kInf;
      zbest[u] = std::min(zbest[u], zk[u]);
    }
  }
}

// Sweep B: of the discs on the nearest surface (within band() behind the
// nearest), the most confident (ties: the lower index), and the blended
// intensity of those discs. Pixels without a disc (zbest = +inf) choose
// garbage that is not used.
[[gnu::always_inline]] inline void chooseDiscs(const DiscGrid& g, float ry, size_t base,
                                               RowBuffers* rb) {
  const int w = g.w, K = g.K;
  const ptrdiff_t* offset = g.offset.data();
  const float* __restrict__ rxs = g.ray_x.data();
  const float *__restrict__ gz = g.z, *__restrict__ gpx = g.px, *__restrict__ gpy = g.py,
              *__restrict__ gr2 = g.radius2, *__restrict__ gconf = g.confidence,
              *__restrict__ gint = g.intensity;
  const int32_t* __restrict__ gidx = g.index;
  const float noise_a = g.noise_a, noise_b = g.noise_b, band_sigmas = g.band_sigmas;
  const bool blend = g.blend;
  const float* __restrict__ zk_all = rb->zk.data();
  const float* __restrict__ zbest = rb->zbest.data();
  float* __restrict__ bzr = rb->z.data();
  float* __restrict__ bint = rb->blend.data();
  int32_t* __restrict__ bkr = rb->k.data();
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
        const bool on = (z <= zc[j]) & (z < kInf);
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
      bzr[u] = zbest[u] < kInf ? zk_all[static_cast<size_t>(bk_row[j]) * w + u] : kInf;
      bint[u] = blend && sw_row[j] > 0.0f ? swi_row[j] / sw_row[j] : -1.0f;
    }
  }
}

// Fallback for the pixels no disc within max_splat_half_px covers: the discs
// of the centres in the ring up to hole_fill_half_px, with the same tests and
// choice.
[[gnu::always_inline]] inline void fillHoles(const DiscGrid& g, float ry, size_t base,
                                             RowBuffers* rb) {
  const int w = g.w, K = g.K, K_fill = g.K_fill;
  const ptrdiff_t* offset = g.offset.data();
  const float* dist = g.dist.data();
  const float* __restrict__ rxs = g.ray_x.data();
  const float *__restrict__ gz = g.z, *__restrict__ ghalf = g.half, *__restrict__ gpx = g.px,
              *__restrict__ gpy = g.py, *__restrict__ gnx = g.nx, *__restrict__ gny = g.ny,
              *__restrict__ gnz = g.nz, *__restrict__ gnp = g.np, *__restrict__ gr2 = g.radius2,
              *__restrict__ gconf = g.confidence;
  const int32_t* __restrict__ gidx = g.index;
  const float noise_a = g.noise_a, noise_b = g.noise_b, band_sigmas = g.band_sigmas;
  float* __restrict__ bzr = rb->z.data();
  int32_t* __restrict__ bkr = rb->k.data();
  struct Candidate {
    float z;
    int k;
  };
  Candidate cand[(2 * 8 + 1) * (2 * 8 + 1)];
  for (int u = 0; u < w; ++u) {
    if (bzr[u] < kInf) continue;
    const float rx = rxs[u];
    const float ray2 = rx * rx + ry * ry + 1.0f;
    float zb = kInf;
    int nc = 0;
    for (int k = K; k < K_fill; ++k) {
      const size_t q = base + offset[k] + u;
      const float zq = gz[q];
      if (!(zq < kInf) || ghalf[q] < dist[k]) continue;
      const float denom = gnx[q] * rx + gny[q] * ry + gnz[q];
      const float z = gnp[q] / denom;
      const float dx = rx * z - gpx[q], dy = ry * z - gpy[q], dz = z - zq;
      if (denom * denom > 0.04f * ray2 && z > kMinZ && dx * dx + dy * dy + dz * dz <= gr2[q]) {
        cand[nc++] = {z, k};
        zb = std::min(zb, z);
      }
    }
    if (nc == 0) continue;
    const float zcut = zb + surfaceBand(zb, noise_a, noise_b, band_sigmas);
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

// Writes row v of the prediction from the chosen discs; returns its pixels
// with a surface.
[[gnu::always_inline]] inline int writeRow(const DiscGrid& g, int v, float ry, size_t base,
                                           const RowBuffers& rb, ModelPrediction* pred) {
  const int w = g.w;
  const ptrdiff_t* offset = g.offset.data();
  const float* __restrict__ rxs = g.ray_x.data();
  const float *__restrict__ gnx = g.nx, *__restrict__ gny = g.ny, *__restrict__ gnz = g.nz,
              *__restrict__ gint = g.intensity;
  const float* __restrict__ z0 = g.z + base;
  const float* __restrict__ bzr = rb.z.data();
  const float* __restrict__ bint = rb.blend.data();
  const int32_t* __restrict__ bkr = rb.k.data();
  cv::Vec3f* V = pred->vertices.ptr<cv::Vec3f>(v);
  cv::Vec3f* N = pred->normals.ptr<cv::Vec3f>(v);
  float* I = pred->intensity.ptr<float>(v);
  float* D = pred->depth.ptr<float>(v);
  int32_t* X = g.write_index ? pred->index.ptr<int32_t>(v) : nullptr;
  const int32_t* idx0 = g.index + base;
  int valid = 0;
  for (int u = 0; u < w; ++u) {
    if (g.write_index) X[u] = z0[u] < kInf ? idx0[u] : -1;
    const float z = bzr[u];
    if (!(z < kInf)) {
      V[u] = cv::Vec3f(kNaN, kNaN, kNaN);
      N[u] = cv::Vec3f(kNaN, kNaN, kNaN);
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
  return valid;
}

}  // namespace

// The camera, the pose and the parameters of one predict() call.
struct SurfelMap::RenderView {
  RenderView(const PinholeCamera& camera, const SE3& T_W_C, const SurfelMapConfig& config)
      : w(camera.width),
        h(camera.height),
        npix(static_cast<size_t>(camera.width) * camera.height),
        fx(float(camera.fx)),
        fy(float(camera.fy)),
        cx(float(camera.cx)),
        cy(float(camera.cy)),
        hmax(config.max_splat_half_px),
        hfill(std::max(config.max_splat_half_px, config.hole_fill_half_px)),
        c_stable(config.confidence_stable),
        band_sigmas(config.render_surface_sigmas) {
    const SE3 T_C_W = T_W_C.inverse();
    R = T_C_W.rotation().cast<float>();
    t = T_C_W.translation().cast<float>();
    frustum = ViewFrustum::of(camera, T_W_C, kMinZ, config.render_max_depth_m);
  }

  int w, h;
  size_t npix;
  Eigen::Matrix3f R;  // world to camera
  Eigen::Vector3f t;
  float fx, fy, cx, cy;
  int hmax;   // max_splat_half_px
  int hfill;  // the fallback's footprint cap (>= hmax), the grid's padding
  float c_stable;
  float band_sigmas;
  ViewFrustum frustum;  // of the image, depths [kMinZ, render_max_depth_m]
  // The index image's pixels per pixel of this view along each axis (1: the
  // index image is this view's; 2: this view is its half resolution), and
  // the index image's size (render_scratch_.choice's).
  int factor = 1;
  int index_w = 0, index_h = 0;
};

ModelPrediction SurfelMap::predict(const PinholeCamera& camera, const SE3& T_W_C,
                                   int render_level) const {
  if (render_level < 0 || render_level > 3) {
    throw std::invalid_argument("SurfelMap::predict: render_level must be in [0, 3], got " +
                                std::to_string(render_level));
  }
  const PinholeCamera rcam = camera.level(render_level);
  const int w = rcam.width, h = rcam.height;
  ModelPrediction pred;
  pred.camera = camera;
  pred.render_level = render_level;
  pred.T_W_C = T_W_C;
  pred.frame_index = last_frame_index_;
  pred.map_generation = generation_;
  pred.vertices.create(h, w, CV_32FC3);
  pred.normals.create(h, w, CV_32FC3);
  pred.intensity.create(h, w, CV_32FC1);
  pred.depth.create(h, w, CV_32FC1);
  pred.index.create(camera.height, camera.width, CV_32SC1);
  if (active_.size() == 0) {
    pred.vertices.setTo(cv::Scalar(kNaN, kNaN, kNaN));
    pred.normals.setTo(cv::Scalar(kNaN, kNaN, kNaN));
    pred.intensity.setTo(0.0f);
    pred.depth.setTo(0.0f);
    pred.index.setTo(-1);
    return pred;
  }
  // The centres are z-buffered at the index image's resolution; the discs
  // are rendered at the surface images'.
  const RenderView index_view(camera, T_W_C, config_);
  RenderView view(rcam, T_W_C, config_);
  view.factor = 1 << render_level;
  view.index_w = camera.width;
  view.index_h = camera.height;
  zBufferCentres(index_view);
  pred.candidates = render_scratch_.list.size();
  layOutCentreGrid(view);
  dropFloatingCentres(view);
  pred.valid_pixels = renderDiscs(view, &pred);
  if (view.factor > 1) writeIndex(&pred.index);
  return pred;
}

// The index image from the chosen centres of passes 1 and 2 (at its own
// resolution, when the discs are rendered coarser).
void SurfelMap::writeIndex(cv::Mat* index) const {
  const uint64_t* cb = render_scratch_.choice.data();
  const int w = index->cols, h = index->rows;
#pragma omp parallel for schedule(static)
  for (int v = 0; v < h; ++v) {
    const uint64_t* row = cb + static_cast<size_t>(v) * w;
    int32_t* X = index->ptr<int32_t>(v);
    for (int u = 0; u < w; ++u) {
      X[u] = row[u] == kEmpty ? -1 : static_cast<int32_t>(row[u] & 0xffffffffu);
    }
  }
}

// Passes 1 and 2: the most confident centre on each pixel's nearest surface,
// as a confidence key per pixel in render_scratch_.choice.
void SurfelMap::zBufferCentres(const RenderView& view) const {
  const int w = view.w, h = view.h;
  const size_t npix = view.npix;
  const Eigen::Matrix3f& R = view.R;
  const Eigen::Vector3f& t = view.t;
  const float fx = view.fx, fy = view.fy, cx = view.cx, cy = view.cy;
  const bool unstable = config_.render_unstable;
  const float c_stable = view.c_stable;
  const float band_sigmas = view.band_sigmas;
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
  // The surfels of the blocks in the view frustum and depth range.
  const float far = config_.render_max_depth_m;
  s.blocks.clear();
  blocks_.visibleBlocks(view.frustum, &s.blocks);
  s.list.clear();
  for (const int32_t b : s.blocks) {
    const std::vector<int32_t>& m = blocks_.block(b).members;
    s.list.insert(s.list.end(), m.begin(), m.end());
  }
  const size_t n = s.list.size();
  const int32_t* list = s.list.data();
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
  for (size_t k = 0; k < n; ++k) {
    proj_pix[k] = -1;
    const int32_t i = list[k];
    if (!unstable && conf[i] < c_stable) continue;
    const float x = R(0, 0) * px[i] + R(0, 1) * py[i] + R(0, 2) * pz[i] + t(0);
    const float y = R(1, 0) * px[i] + R(1, 1) * py[i] + R(1, 2) * pz[i] + t(1);
    const float z = R(2, 0) * px[i] + R(2, 1) * py[i] + R(2, 2) * pz[i] + t(2);
    if (!(z >= kMinZ) || (far > 0.0f && z > far)) continue;
    const float iz = 1.0f / z;
    const int u = fastRound(fx * x * iz + cx), v = fastRound(fy * y * iz + cy);
    if (u < 0 || v < 0 || u >= w || v >= h) continue;
    const int32_t pix = v * w + u;
    proj_pix[k] = pix;
    proj_z[k] = z;
    atomicMin(zb + pix, floatBits(z));
  }

  // Pass 2: the most confident centre on each pixel's nearest surface.
#pragma omp parallel for schedule(dynamic, 4096)
  for (size_t k = 0; k < n; ++k) {
    const int32_t pix = proj_pix[k];
    if (pix < 0) continue;
    const float zmin = bitsFloat(zb[pix]);
    if (proj_z[k] > zmin + band(zmin)) continue;
    const int32_t i = list[k];
    atomicMin<uint64_t>(cb + pix, confidenceKey(conf[i], static_cast<uint32_t>(i)));
  }
}

// The chosen centre of each pixel in camera coordinates, on the padded grid
// of render_scratch_ (the padding is laid out once per image size and never
// written).
void SurfelMap::layOutCentreGrid(const RenderView& view) const {
  const int w = view.w, h = view.h;
  const Eigen::Matrix3f& R = view.R;
  const Eigen::Vector3f& t = view.t;
  const float afx = std::fabs(view.fx);
  const float c_stable = view.c_stable;
  const float band_sigmas = view.band_sigmas;
  const float min_r_px = config_.min_splat_radius_px;
  auto band = [&](float z) { return 0.005f + band_sigmas * depthSigma(z); };
  const int hfill = view.hfill;
  const int P = hfill, W = w + 2 * P;
  const size_t ngrid = static_cast<size_t>(W) * (h + 2 * P);
  RenderScratch& s = render_scratch_;
  if (s.width != w || s.height != h || s.pad != P) {
    for (auto* a : {&s.z, &s.limit, &s.half, &s.px, &s.py, &s.nx, &s.ny, &s.nz, &s.np, &s.radius2,
                    &s.confidence, &s.intensity}) {
      a->assign(ngrid, 0.0f);
    }
    s.index.assign(ngrid, -1);
    std::fill(s.z.begin(), s.z.end(), kInf);
    std::fill(s.limit.begin(), s.limit.end(), kInf);
    std::fill(s.half.begin(), s.half.end(), -1.0f);
    s.width = w;
    s.height = h;
    s.pad = P;
  }
  const uint64_t* cb = s.choice.data();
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
  const int f = view.factor, iw = view.index_w, ih = view.index_h;
  // The chosen centre of a pixel covering f x f pixels of the index image:
  // of those pixels' chosen centres, the most confident on the nearest
  // surface (as pass 2 chooses among the centres of one pixel).
  auto coarseKey = [&](int u, int v) {
    uint64_t keys[64];
    float zs[64];
    int n = 0;
    float zmin = kInf;
    for (int y = v * f; y < std::min(ih, (v + 1) * f); ++y) {
      for (int x = u * f; x < std::min(iw, (u + 1) * f); ++x) {
        const uint64_t k = cb[static_cast<size_t>(y) * iw + x];
        if (k == kEmpty) continue;
        const float* p = hot[static_cast<uint32_t>(k & 0xffffffffu)].p;
        const float z = R(2, 0) * p[0] + R(2, 1) * p[1] + R(2, 2) * p[2] + t(2);
        keys[n] = k;
        zs[n] = z;
        zmin = std::min(zmin, z);
        ++n;
      }
    }
    uint64_t best = kEmpty;
    const float cut = zmin + band(zmin);
    for (int j = 0; j < n; ++j) {
      if (zs[j] <= cut) best = std::min(best, keys[j]);
    }
    return best;
  };
#pragma omp parallel for schedule(dynamic, 8)
  for (int v = 0; v < h; ++v) {
    const size_t row = static_cast<size_t>(v) * w;
    const size_t grow = static_cast<size_t>(v + P) * W + P;
    for (int u = 0; u < w; ++u) {
      const uint64_t key = f == 1 ? cb[row + u] : coarseKey(u, v);
      const size_t g = grow + u;
      if (key == kEmpty) {
        gz[g] = kInf;
        glimit[g] = kInf;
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
      glimit[g] = hs.confidence >= c_stable ? p.z() - band(p.z()) : kInf;
      gint[g] = (0.299f * red[i] + 0.587f * green[i] + 0.114f * blue[i]) / 255.0f;
      gidx[g] = static_cast<int32_t>(i);
    }
  }
}

// Unstable centres floating alone in front of a surface (no other centre
// within hole_fill_half_px within 5 mm + 3 depth-noise sigmas of their
// depth, some farther behind) are not rendered: a single measurement in the
// tail of the depth noise (beyond noise_tail_sigmas of the surface) would
// otherwise be drawn as a disc in front of the fused surface. Fusion removes
// them once they are seen through; the prediction of the frame that created
// one must not show it.
void SurfelMap::dropFloatingCentres(const RenderView& view) const {
  const int w = view.w, h = view.h;
  const int hfill = view.hfill;
  const int P = hfill, W = w + 2 * P;
  const float c_stable = view.c_stable;
  RenderScratch& s = render_scratch_;
  float* __restrict__ gz = s.z.data();
  float* __restrict__ glimit = s.limit.data();
  const float* __restrict__ gconf = s.confidence.data();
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
        if (!(za < kInf) || gconf[g] >= c_stable) continue;
        const float b = 0.005f + 3.0f * depthSigma(za);
        bool supported = false, behind = false;
        for (int dv = -hfill; dv <= hfill && !supported; ++dv) {
          const float* zrow = gz + static_cast<ptrdiff_t>(g) + static_cast<ptrdiff_t>(dv) * W;
          for (int du = -hfill; du <= hfill; ++du) {
            const float zq = zrow[du];
            if ((dv == 0 && du == 0) || !(zq < kInf)) continue;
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
    gz[g] = kInf;
    glimit[g] = kInf;
  }
}

// Pass 3 (per pixel, vectorised along each row): the discs covering the
// pixel are its own centre's and those of its neighbours within their
// footprint. Sweep A evaluates every (neighbour offset, pixel) pair once and
// keeps the depth of each covering disc (+inf: does not cover) and the
// nearest; sweep B chooses the most confident disc on the nearest surface;
// the fallback fills the pixels left uncovered. Writes the prediction's
// images and returns its pixels with a surface.
int SurfelMap::renderDiscs(const RenderView& view, ModelPrediction* pred) const {
  const int w = view.w, h = view.h;
  const RenderScratch& s = render_scratch_;
  DiscGrid g;
  g.z = s.z.data();
  g.limit = s.limit.data();
  g.half = s.half.data();
  g.px = s.px.data();
  g.py = s.py.data();
  g.nx = s.nx.data();
  g.ny = s.ny.data();
  g.nz = s.nz.data();
  g.np = s.np.data();
  g.radius2 = s.radius2.data();
  g.confidence = s.confidence.data();
  g.intensity = s.intensity.data();
  g.index = s.index.data();
  g.w = w;
  g.P = view.hfill;
  g.W = w + 2 * g.P;
  layOutOffsets(view.hmax, view.hfill, g.W, &g);
  g.ray_x.resize(w);
  const float ifx = 1.0f / view.fx, ify = 1.0f / view.fy, cx = view.cx, cy = view.cy;
  for (int u = 0; u < w; ++u) g.ray_x[u] = (u - cx) * ifx;
  g.noise_a = config_.depth_noise_a_m;
  g.noise_b = config_.depth_noise_b_per_m;
  g.band_sigmas = view.band_sigmas;
  g.blend = config_.blend_colour;
  g.write_index = view.factor == 1;
  int valid = 0;
#pragma omp parallel reduction(+ : valid)
  {
    RowBuffers rb(g.K, w);
#pragma omp for schedule(dynamic, 8)
    for (int v = 0; v < h; ++v) {
      const float ry = (v - cy) * ify;
      const size_t base = g.rowBase(v);
      sweepOwnCentre(g, ry, base, &rb);
      sweepNeighbours(g, ry, base, &rb);
      chooseDiscs(g, ry, base, &rb);
      if (g.K_fill > g.K) fillHoles(g, ry, base, &rb);
      valid += writeRow(g, v, ry, base, rb, pred);
    }
  }
  return valid;
}

}  // namespace groundfusion
