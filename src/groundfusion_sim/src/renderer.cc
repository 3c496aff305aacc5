#include "groundfusion_sim/renderer.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "groundfusion_sim/kinect_model.h"
#include "groundfusion_sim/materials.h"
#include "groundfusion_sim/noise_hash.h"

namespace groundfusion {
namespace sim {
namespace {

constexpr int kSubBits = 8;
constexpr std::int64_t kSub = 1 << kSubBits;
constexpr int kBandRows = 16;

inline std::int64_t floorDiv(std::int64_t a, std::int64_t b) {  // b > 0
  std::int64_t q = a / b;
  if ((a % b != 0) && (a < 0)) --q;
  return q;
}
inline std::int64_t ceilDiv(std::int64_t a, std::int64_t b) {  // b > 0
  std::int64_t q = a / b;
  if ((a % b != 0) && (a > 0)) ++q;
  return q;
}

// Sutherland-Hodgman against the plane a . p >= 0 (a = (ax, ay, az, aw) with p_w = 1).
int clipPolygon(const Eigen::Vector3f* in, int n, const Eigen::Vector4f& plane,
                Eigen::Vector3f* out) {
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = in[i];
    const Eigen::Vector3f& q = in[(i + 1) % n];
    const float dp = plane.head<3>().dot(p) + plane.w();
    const float dq = plane.head<3>().dot(q) + plane.w();
    if (dp >= 0.f) out[m++] = p;
    if ((dp >= 0.f) != (dq >= 0.f)) {
      const float t = dp / (dp - dq);
      out[m++] = p + t * (q - p);
    }
  }
  return m;
}

// 1 / sqrt(x) to ~1e-6 relative (bit trick + two Newton steps); deterministic.
inline float fastInvSqrt(float x) {
  std::uint32_t i;
  std::memcpy(&i, &x, 4);
  i = 0x5f3759dfu - (i >> 1);
  float y;
  std::memcpy(&y, &i, 4);
  y = y * (1.5f - 0.5f * x * y * y);
  return y * (1.5f - 0.5f * x * y * y);
}

// The encoding's exponent (linear = encoded^2.2): a gain g on linear colour
// scales the encoded brightness by about g^(1 / 2.2).
constexpr double kEncodingGamma = 2.2;

Eigen::Matrix3d rpyMatrix(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// x folded into [-bound, bound] by reflection at the bounds.
double reflectInto(double x, double bound) {
  if (!(bound > 0.0)) return 0.0;
  const double period = 4.0 * bound;
  double y = std::fmod(x + bound, period);
  if (y < 0.0) y += period;
  return y <= 2.0 * bound ? y - bound : 3.0 * bound - y;
}

// Linear colour -> 8-bit encoded with the colour noise, per pixel from its
// hash (the three channels from three 21-bit fields). The tables are read
// through local pointers: the 8-bit stores may alias anything, and members
// would be reloaded after every one.
struct PixelEncoder {
  const std::uint8_t* gamma8;  // linear * 4095 -> 8 bit (no noise)
  const float* gamma;          // linear * 4095 -> encoded [0, 1]
  const float* sigma;          // linear * 4095 -> noise sigma (encoded)
  const float* normal;         // normalQuantileTable()
  float gain[3];
  bool noise;

  inline void encode(const float* c, std::uint64_t h, std::uint8_t* out) const {
    std::uint8_t o[3];
    for (int ch = 0; ch < 3; ++ch) {
      const float lin = std::min(1.0f, std::max(0.0f, c[ch] * gain[ch]));
      const int idx = static_cast<int>(lin * 4095.0f + 0.5f);
      if (!noise) {
        o[ch] = gamma8[idx];
        continue;
      }
      const float g = normal[(static_cast<std::uint32_t>(h >> (21 * ch + 8))) & (kNormalTableSize - 1)];
      const float val = (gamma[idx] + sigma[idx] * g) * 255.0f + 0.5f;
      o[ch] = static_cast<std::uint8_t>(val < 0.f ? 0.f : (val > 255.f ? 255.f : val));
    }
    out[0] = o[0];
    out[1] = o[1];
    out[2] = o[2];
  }
};

PixelEncoder makeEncoder(const std::vector<std::uint8_t>& gamma8, const std::vector<float>& gamma,
                         const std::vector<float>& sigma, float gain_r, float gain_g, float gain_b,
                         bool noise) {
  PixelEncoder e;
  e.gamma8 = gamma8.data();
  e.gamma = gamma.data();
  e.sigma = sigma.data();
  e.normal = normalQuantileTable();
  e.gain[0] = gain_r;
  e.gain[1] = gain_g;
  e.gain[2] = gain_b;
  e.noise = noise;
  return e;
}

}  // namespace

Renderer::Renderer(const Config& config) : config_(config) {
  config_.camera.validate();
  config_.colour_sensor.validate();
  if (!(config_.frame_period_s > 0.0)) {
    throw std::invalid_argument("Renderer: frame_period_s must be positive");
  }
  if (!(config_.lighting.sun_direction.norm() > 0.0)) {
    throw std::invalid_argument("Renderer: lighting.sun_direction must be non-zero");
  }
  config_.lighting.sun_direction.normalize();
  gamma_lut_.resize(4096);
  gamma_lut_f_.resize(4096);
  for (int i = 0; i < 4096; ++i) {
    const float e = std::pow(i / 4095.0f, 1.0f / 2.2f);
    gamma_lut_f_[i] = e;
    gamma_lut_[i] = static_cast<std::uint8_t>(std::lround(e * 255.0f));
  }
  sigma_lut_.resize(4096);
  for (int i = 0; i < 4096; ++i) {
    sigma_lut_[i] = static_cast<float>(config_.color_noise.sigma_const +
                                       config_.color_noise.sigma_shot * std::sqrt(gamma_lut_f_[i]));
  }
  angle_lut_.resize(1024);
  theta_lut_.resize(1024);
  for (int i = 0; i < 1024; ++i) {
    const double theta = std::acos(std::min(1.0, i / 1023.0));
    const double t = std::min(theta, M_PI / 2 - 0.05);
    theta_lut_[i] = static_cast<float>(theta);
    angle_lut_[i] = static_cast<float>(t * t / ((M_PI / 2 - t) * (M_PI / 2 - t)));
  }
  ray_norm_.resize(static_cast<size_t>(config_.camera.width) * config_.camera.height);
  for (int v = 0; v < config_.camera.height; ++v) {
    for (int u = 0; u < config_.camera.width; ++u) {
      const double x = (u - config_.camera.cx) / config_.camera.fx;
      const double y = (v - config_.camera.cy) / config_.camera.fy;
      ray_norm_[static_cast<size_t>(v) * config_.camera.width + u] = std::sqrt(x * x + y * y + 1.0);
    }
  }
  normalQuantileTable();  // build before any parallel region
}

void Renderer::setup(const SceneMesh& mesh, const SE3& T_W_C) {
  const PinholeCamera& cam = config_.camera;
  const SE3 T_C_W = T_W_C.inverse();
  const Eigen::Matrix3f R = T_C_W.rotation().cast<float>();
  const Eigen::Vector3f t = T_C_W.translation().cast<float>();
  const float near = static_cast<float>(config_.near_m);
  // Guard band: one image size beyond each border.
  const float xl = static_cast<float>((-cam.width - cam.cx) / cam.fx);
  const float xr = static_cast<float>((2.0 * cam.width - cam.cx) / cam.fx);
  const float yt = static_cast<float>((-cam.height - cam.cy) / cam.fy);
  const float yb = static_cast<float>((2.0 * cam.height - cam.cy) / cam.fy);
  const Eigen::Vector4f planes[5] = {
      Eigen::Vector4f(0, 0, 1, -near), Eigen::Vector4f(1, 0, -xl, 0), Eigen::Vector4f(-1, 0, xr, 0),
      Eigen::Vector4f(0, 1, -yt, 0), Eigen::Vector4f(0, -1, yb, 0)};
  const float fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;

  screen_.clear();
  planes_.assign(mesh.triangles.size(), TriPlane());
  const int nbands = (cam.height + kBandRows - 1) / kBandRows;
  bins_.assign(nbands, std::vector<int>());

  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const MeshTriangle& tri = mesh.triangles[i];
    Eigen::Vector3f a[12], b[12];
    a[0] = R * tri.v[0] + t;
    a[1] = R * tri.v[1] + t;
    a[2] = R * tri.v[2] + t;
    const Eigen::Vector3f n_C = R * tri.normal;
    const float d_C = n_C.dot(a[0]);
    if (d_C >= 0.f) continue;  // back face (or edge-on): camera behind the plane
    int n = 3;
    Eigen::Vector3f* in = a;
    Eigen::Vector3f* out = b;
    for (int p = 0; p < 5 && n > 0; ++p) {
      // Skip the clip when all vertices are inside (the common case).
      bool all_in = true;
      for (int k = 0; k < n; ++k) {
        if (planes[p].head<3>().dot(in[k]) + planes[p].w() < 0.f) {
          all_in = false;
          break;
        }
      }
      if (all_in) continue;
      n = clipPolygon(in, n, planes[p], out);
      std::swap(in, out);
    }
    if (n < 3) continue;
    TriPlane& pl = planes_[i];
    pl.n_C = n_C;
    pl.d_C = d_C;
    pl.a = n_C.x() / (fx * d_C);
    pl.b = n_C.y() / (fy * d_C);
    pl.c = (n_C.z() - n_C.x() * cx / fx - n_C.y() * cy / fy) / d_C;
    {
      const Face& face = mesh.faces[tri.face];
      if (face.cylinder) {
        pl.u_C.setZero();
        pl.v_C.setZero();
        pl.s0 = pl.t0 = 0.f;
        pl.direct = 0.f;
      } else {
        pl.u_C = R * face.u_axis;
        pl.v_C = R * face.v_axis;
        const Eigen::Vector3f o_C = R * face.origin + t;
        pl.s0 = -o_C.dot(pl.u_C);
        pl.t0 = -o_C.dot(pl.v_C);
        pl.direct = config_.lighting.ambient +
                    config_.lighting.sun_intensity *
                        std::max(0.f, -face.normal.dot(config_.lighting.sun_direction.cast<float>()));
      }
    }
    std::int64_t X[12], Y[12];
    for (int k = 0; k < n; ++k) {
      const float iz = 1.0f / in[k].z();
      X[k] = std::llround((fx * in[k].x() * iz + cx) * kSub);
      Y[k] = std::llround((fy * in[k].y() * iz + cy) * kSub);
    }
    for (int k = 1; k + 1 < n; ++k) {
      ScreenTri s;
      s.x[0] = X[0];
      s.y[0] = Y[0];
      s.x[1] = X[k];
      s.y[1] = Y[k];
      s.x[2] = X[k + 1];
      s.y[2] = Y[k + 1];
      const std::int64_t area =
          (s.x[1] - s.x[0]) * (s.y[2] - s.y[0]) - (s.y[1] - s.y[0]) * (s.x[2] - s.x[0]);
      if (area == 0) continue;
      if (area < 0) {
        std::swap(s.x[1], s.x[2]);
        std::swap(s.y[1], s.y[2]);
      }
      const std::int64_t minx = std::min({s.x[0], s.x[1], s.x[2]});
      const std::int64_t maxx = std::max({s.x[0], s.x[1], s.x[2]});
      const std::int64_t miny = std::min({s.y[0], s.y[1], s.y[2]});
      const std::int64_t maxy = std::max({s.y[0], s.y[1], s.y[2]});
      s.xmin = static_cast<int>(std::max<std::int64_t>(0, ceilDiv(minx, kSub)));
      s.xmax = static_cast<int>(std::min<std::int64_t>(cam.width - 1, floorDiv(maxx, kSub)));
      s.ymin = static_cast<int>(std::max<std::int64_t>(0, ceilDiv(miny, kSub)));
      s.ymax = static_cast<int>(std::min<std::int64_t>(cam.height - 1, floorDiv(maxy, kSub)));
      if (s.xmin > s.xmax || s.ymin > s.ymax) continue;
      s.tri = static_cast<int>(i);
      const int id = static_cast<int>(screen_.size());
      screen_.push_back(s);
      for (int band = s.ymin / kBandRows; band <= s.ymax / kBandRows; ++band) bins_[band].push_back(id);
    }
  }
}

void Renderer::rasterize() {
  const PinholeCamera& cam = config_.camera;
  inv_depth_.create(cam.height, cam.width, CV_32FC1);
  ids_.create(cam.height, cam.width, CV_32SC1);
  const int nbands = static_cast<int>(bins_.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (int band = 0; band < nbands; ++band) {
    const int y0 = band * kBandRows, y1 = std::min(cam.height, y0 + kBandRows);
    for (int y = y0; y < y1; ++y) {
      std::fill(inv_depth_.ptr<float>(y), inv_depth_.ptr<float>(y) + cam.width, 0.0f);
      std::fill(ids_.ptr<int>(y), ids_.ptr<int>(y) + cam.width, -1);
    }
    for (int sid : bins_[band]) {
      const ScreenTri& s = screen_[sid];
      const TriPlane& pl = planes_[s.tri];
      // Edges k: from vertex k to k+1. E_k(X, Y) = dx (Y - y_k) - dy (X - x_k) >= 0 inside.
      std::int64_t dx[3], dy[3], bias[3];
      for (int k = 0; k < 3; ++k) {
        const int k1 = (k + 1) % 3;
        dx[k] = s.x[k1] - s.x[k];
        dy[k] = s.y[k1] - s.y[k];
        // Owner rule for pixels exactly on an edge (consistent for shared edges).
        const bool inclusive = dy[k] > 0 || (dy[k] == 0 && dx[k] < 0);
        bias[k] = inclusive ? 0 : -1;
      }
      const int ya = std::max(s.ymin, y0), yz = std::min(s.ymax, y1 - 1);
      for (int y = ya; y <= yz; ++y) {
        const std::int64_t Y = static_cast<std::int64_t>(y) * kSub;
        std::int64_t lo = s.xmin, hi = s.xmax;
        for (int k = 0; k < 3 && lo <= hi; ++k) {
          // E(u) = E0 + A * u with A = -dy * kSub.
          const std::int64_t E0 = dx[k] * (Y - s.y[k]) + dy[k] * s.x[k] + bias[k];
          const std::int64_t A = -dy[k] * kSub;
          if (A > 0) {
            lo = std::max(lo, ceilDiv(-E0, A));
          } else if (A < 0) {
            hi = std::min(hi, floorDiv(E0, -A));
          } else if (E0 < 0) {
            hi = lo - 1;
          }
        }
        if (lo > hi) continue;
        float* zb = inv_depth_.ptr<float>(y);
        int* ib = ids_.ptr<int>(y);
        const float base = pl.b * y + pl.c;
        for (int u = static_cast<int>(lo); u <= static_cast<int>(hi); ++u) {
          const float iz = pl.a * u + base;
          if (iz > zb[u] || (iz == zb[u] && s.tri < ib[u])) {
            zb[u] = iz;
            ib[u] = s.tri;
          }
        }
      }
    }
  }
}

void Renderer::shade(const SceneMesh& mesh, const SE3& T_W_C, long frame_index,
                     bool add_color_noise, Output* out) {
  const PinholeCamera& cam = config_.camera;
  const int W = cam.width, H = cam.height;
  out->clean_depth.create(H, W, CV_32FC1);
  cos_incidence_.create(H, W, CV_32FC1);
  if (add_color_noise) {
    out->rgb.create(H, W, CV_8UC3);
  } else {
    clean_rgb_.create(H, W, CV_32FC3);
  }
  const Eigen::Matrix3f R = T_W_C.rotation().cast<float>();
  const Eigen::Vector3f tw = T_W_C.translation().cast<float>();
  const Eigen::Matrix3f Rt = R.transpose();
  const Lighting& L = config_.lighting;
  const Eigen::Vector3f sun_C = Rt * L.sun_direction.cast<float>();
  const float ambient = L.ambient, sun_i = L.sun_intensity;
  // Point lights in the camera frame.
  std::vector<Eigen::Vector3f> lpos;
  std::vector<float> lint, lfall;
  for (const auto& l : L.lights) {
    lpos.push_back(Rt * (l.position_m.cast<float>() - tw));
    lint.push_back(l.intensity);
    lfall.push_back(1.0f / (l.falloff_m * l.falloff_m));
  }
  const int nl = static_cast<int>(lpos.size());
  const float ifx = 1.0f / cam.fx, ify = 1.0f / cam.fy;
  const float cx = cam.cx, cy = cam.cy;
  const ColorNoiseConfig& cn = config_.color_noise;
  const float gain = cn.gain;
  const PixelEncoder enc = makeEncoder(gamma_lut_, gamma_lut_f_, sigma_lut_, gain, gain, gain, cn.enabled);
  const std::uint64_t key = hashKey(config_.seed, kStreamColorNoise, frame_index);
  const Eigen::Vector3f bg = config_.background;

#pragma omp parallel for schedule(dynamic, 4)
  for (int v = 0; v < H; ++v) {
    const int* ib = ids_.ptr<int>(v);
    const float* rnorm = ray_norm_.data() + static_cast<size_t>(v) * W;
    const float* zb = inv_depth_.ptr<float>(v);
    float* dout = out->clean_depth.ptr<float>(v);
    float* cout = cos_incidence_.ptr<float>(v);
    std::uint8_t* rgb8 = add_color_noise ? out->rgb.ptr<std::uint8_t>(v) : nullptr;
    float* rgbf = add_color_noise ? nullptr : clean_rgb_.ptr<float>(v);
    const float ry = (v - cy) * ify;
    // Per-triangle data, reloaded only when the triangle changes along the row.
    int last_id = -2;
    const TriPlane* plp = nullptr;
    const Face* facep = nullptr;
    const Material* matp = nullptr;
    for (int u = 0; u < W; ++u) {
      float c[3];
      const int id = ib[u];
      if (id != last_id && id >= 0) {
        last_id = id;
        plp = &planes_[id];
        facep = &mesh.faces[mesh.triangles[id].face];
        matp = &mesh.materials[facep->material];
      }
      if (id < 0) {
        dout[u] = 0.f;
        cout[u] = 0.f;
        c[0] = bg[0];
        c[1] = bg[1];
        c[2] = bg[2];
      } else {
        const TriPlane& pl = *plp;
        const Face& face = *facep;
        const Eigen::Vector3f r((u - cx) * ifx, ry, 1.0f);
        const float ndr = pl.n_C.dot(r);
        float z = ndr < 0.f ? pl.d_C / ndr : 1.0f / zb[u];
        if (!(z > 0.f) || !std::isfinite(z)) z = 1.0f / zb[u];
        const Eigen::Vector3f pC = z * r;
        Eigen::Vector3f nC;
        float s, t, light;
        if (face.cylinder) {
          const Eigen::Vector3f pW = R * pC + tw;
          const float dx = pW.x() - face.axis_xy.x(), dy = pW.y() - face.axis_xy.y();
          const float inv = 1.0f / std::max(1e-6f, std::sqrt(dx * dx + dy * dy));
          const Eigen::Vector3f nW(dx * inv, dy * inv, 0.f);
          nC = Rt * nW;
          s = std::atan2(dy, dx) * face.radius;
          t = pW.z();
          light = ambient + sun_i * std::max(0.f, -nC.dot(sun_C));
        } else {
          nC = pl.n_C;
          s = z * r.dot(pl.u_C) + pl.s0;
          t = z * r.dot(pl.v_C) + pl.t0;
          light = pl.direct;
        }
        // Incidence: angle between the surface normal and the viewing ray.
        const float rn = rnorm[u];
        const float cos_i = std::min(1.0f, std::abs(nC.dot(r)) / rn);
        dout[u] = z;
        cout[u] = cos_i;
        const float footprint = z * ifx * rn / std::max(cos_i, 0.25f);
        float alb[3];
        materialAlbedo(*matp, s, t, footprint, alb);
        for (int k = 0; k < nl; ++k) {
          const Eigen::Vector3f l = lpos[k] - pC;
          const float ndl = nC.dot(l);
          if (ndl > 0.f) {
            const float d2 = l.squaredNorm();
            light += lint[k] * ndl * fastInvSqrt(d2) / (1.0f + d2 * lfall[k]);
          }
        }
        c[0] = alb[0] * light;
        c[1] = alb[1] * light;
        c[2] = alb[2] * light;
      }
      if (!add_color_noise) {
        rgbf[3 * u] = c[0];
        rgbf[3 * u + 1] = c[1];
        rgbf[3 * u + 2] = c[2];
        continue;
      }
      enc.encode(c, pixelHash(key, static_cast<std::uint64_t>(v) * W + u), rgb8 + 3 * u);
    }
  }
}

void Renderer::motionBlur(const Eigen::Vector3d& omega_C, long frame_index, cv::Mat* linear_out,
                          Output* out) {
  const PinholeCamera& cam = config_.camera;
  const int W = cam.width, H = cam.height;
  if (linear_out) {
    linear_out->create(H, W, CV_32FC3);
  } else {
    out->rgb.create(H, W, CV_8UC3);
  }
  const int n = config_.motion_blur_samples;
  // Rotation of the camera from mid-exposure to +T/2 (and its inverse for -T/2).
  const Eigen::Vector3d half_angle = omega_C * (0.5 * config_.exposure_s);
  const Eigen::Matrix3f Rp = so3Exp(half_angle).cast<float>();
  const Eigen::Matrix3f Rm = so3Exp(-half_angle).cast<float>();
  const bool blur = half_angle.norm() * cam.fx > 0.25;  // less than a quarter pixel: skip
  const ColorNoiseConfig& cn = config_.color_noise;
  const float gain = static_cast<float>(cn.gain);
  const PixelEncoder enc = makeEncoder(gamma_lut_, gamma_lut_f_, sigma_lut_, gain, gain, gain, cn.enabled);
  const std::uint64_t key = hashKey(config_.seed, kStreamColorNoise, frame_index);
  const float fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;

#pragma omp parallel for schedule(static)
  for (int v = 0; v < H; ++v) {
    std::uint8_t* rgb8 = linear_out ? nullptr : out->rgb.ptr<std::uint8_t>(v);
    float* lin_row = linear_out ? linear_out->ptr<float>(v) : nullptr;
    for (int u = 0; u < W; ++u) {
      float c[3] = {0.f, 0.f, 0.f};
      if (!blur) {
        const float* p = clean_rgb_.ptr<float>(v) + 3 * u;
        c[0] = p[0];
        c[1] = p[1];
        c[2] = p[2];
      } else {
        // A world point seen at time tau lies along R(omega tau)^T r now; the
        // pixel integrates the scene along the rays R(omega tau) r.
        const Eigen::Vector3f r((u - cx) / fx, (v - cy) / fy, 1.0f);
        const Eigen::Vector3f ra = Rm * r, rb = Rp * r;
        const float ua = fx * ra.x() / ra.z() + cx, va = fy * ra.y() / ra.z() + cy;
        const float ub = fx * rb.x() / rb.z() + cx, vb = fy * rb.y() / rb.z() + cy;
        for (int k = 0; k < n; ++k) {
          const float a = (k + 0.5f) / n;
          float su = ua + (ub - ua) * a, sv = va + (vb - va) * a;
          su = std::min(std::max(su, 0.f), W - 1.001f);
          sv = std::min(std::max(sv, 0.f), H - 1.001f);
          const int iu = static_cast<int>(su), iv = static_cast<int>(sv);
          const float fu = su - iu, fv = sv - iv;
          const float* p0 = clean_rgb_.ptr<float>(iv) + 3 * iu;
          const float* p1 = clean_rgb_.ptr<float>(iv + 1) + 3 * iu;
          for (int ch = 0; ch < 3; ++ch) {
            const float top = p0[ch] + (p0[3 + ch] - p0[ch]) * fu;
            const float bot = p1[ch] + (p1[3 + ch] - p1[ch]) * fu;
            c[ch] += top + (bot - top) * fv;
          }
        }
        c[0] /= n;
        c[1] /= n;
        c[2] /= n;
      }
      if (lin_row) {
        lin_row[3 * u] = c[0];
        lin_row[3 * u + 1] = c[1];
        lin_row[3 * u + 2] = c[2];
        continue;
      }
      enc.encode(c, pixelHash(key, static_cast<std::uint64_t>(v) * W + u), rgb8 + 3 * u);
    }
  }
}

void Renderer::advanceColourState(long frame_index) {
  const ColourSensorConfig& cs = config_.colour_sensor;
  ColourState& st = colour_state_;
  if (!colour_started_) {
    colour_started_ = true;
    st.exposure_gain = cs.auto_exposure ? std::min(std::max(1.0, cs.ae_gain_min), cs.ae_gain_max) : 1.0;
    wb_dev_[0] = wb_dev_[1] = 0.0;
  } else {
    const double dt = std::max(0L, frame_index - colour_last_index_) * config_.frame_period_s;
    if (cs.auto_exposure && dt > 0.0) {
      // The gain that would have brought the last frame's mean to the target
      // (encoded ~ linear^(1/2.2)), approached with the time constant in log gain.
      const double mean = std::max(st.mean_brightness, 1.0 / 255.0);
      const double log_g = std::log(st.exposure_gain);
      const double log_want = log_g + kEncodingGamma * std::log(cs.ae_target / mean);
      const double a = 1.0 - std::exp(-dt / cs.ae_time_constant_s);
      st.exposure_gain = std::min(std::max(std::exp(log_g + a * (log_want - log_g)), cs.ae_gain_min),
                                  cs.ae_gain_max);
    }
    if (cs.white_balance_drift_per_sqrt_s > 0.0 && dt > 0.0) {
      const double step = cs.white_balance_drift_per_sqrt_s * std::sqrt(dt);
      for (int k = 0; k < 2; ++k) {
        const double g = gaussianFromHash(hashKey(config_.seed, kStreamWhiteBalance,
                                                  static_cast<std::uint64_t>(frame_index), k));
        wb_dev_[k] = reflectInto(wb_dev_[k] + step * g, cs.white_balance_max_deviation);
      }
    }
  }
  colour_last_index_ = frame_index;
  st.red_gain = 1.0 + wb_dev_[0];
  st.blue_gain = 1.0 + wb_dev_[1];
}

void Renderer::buildWarpMaps(const Motion& motion, const cv::Mat& clean_depth) {
  const PinholeCamera& cam = config_.camera;
  const ColourSensorConfig& cs = config_.colour_sensor;
  const int W = cam.width, H = cam.height;
  map_x_.create(H, W, CV_32FC1);
  map_y_.create(H, W, CV_32FC1);
  // Pixels that see nothing warp at the median visible depth (2 m if none).
  float fallback = 2.0f;
  const int valid = cv::countNonZero(clean_depth);
  if (valid > 0 && valid < W * H) {
    constexpr int kBins = 2000;  // 1 cm up to 20 m
    std::vector<int> hist(kBins + 1, 0);
    int n = 0;
    for (int v = 0; v < H; v += 2) {
      const float* z = clean_depth.ptr<float>(v);
      for (int u = 0; u < W; u += 2) {
        if (z[u] > 0.f) {
          ++hist[std::min(kBins, static_cast<int>(z[u] * 100.0f))];
          ++n;
        }
      }
    }
    for (int i = 0, seen = 0; i <= kBins && n > 0; ++i) {
      seen += hist[i];
      if (2 * seen >= n) {
        fallback = (i + 0.5f) / 100.0f;
        break;
      }
    }
  }
  const SE3 T_mis(rpyMatrix(cs.misregistration_rpy_rad), cs.misregistration_xyz_m);
  Vector6d xi;
  xi << motion.v_C_mps, motion.omega_C_radps;
  const float fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;

#pragma omp parallel for schedule(static)
  for (int v = 0; v < H; ++v) {
    // Row v of the colour sensor is exposed at t + tau; the colour camera is
    // then at C(t + tau) * T_mis = C(t) * T_motion(tau) * T_mis.
    const double tau = cs.time_offset_s + cs.rolling_shutter_s * (H > 1 ? v / (H - 1.0) - 0.5 : 0.0);
    const SE3 T_e = SE3::exp(tau * xi) * T_mis;
    const Eigen::Matrix3f R = T_e.rotation().cast<float>();
    const Eigen::Vector3f t = T_e.translation().cast<float>();
    // R * ray(u, v) = a u + b, ray = ((u - cx) / fx, (v - cy) / fy, 1).
    const Eigen::Vector3f a = R.col(0) / fx;
    const Eigen::Vector3f b = R * Eigen::Vector3f(-cx / fx, (v - cy) / fy, 1.0f);
    const float* z = clean_depth.ptr<float>(v);
    float* mx = map_x_.ptr<float>(v);
    float* my = map_y_.ptr<float>(v);
    for (int u = 0; u < W; ++u) {
      // The point seen by colour pixel (u, v) (at about the depth camera's
      // depth there), in the depth camera's frame: where it was rendered.
      const float zz = z[u] > 0.f ? z[u] : fallback;
      const Eigen::Vector3f q = zz * (a * static_cast<float>(u) + b) + t;
      if (q.z() > 1e-3f) {
        const float iz = 1.0f / q.z();
        mx[u] = fx * q.x() * iz + cx;
        my[u] = fy * q.y() * iz + cy;
      } else {
        mx[u] = static_cast<float>(u);
        my[u] = static_cast<float>(v);
      }
    }
  }
}

void Renderer::colourSensor(const cv::Mat& linear, const Motion& motion, long frame_index, Output* out) {
  const PinholeCamera& cam = config_.camera;
  const ColourSensorConfig& cs = config_.colour_sensor;
  const int W = cam.width, H = cam.height;
  advanceColourState(frame_index);
  const bool moving = motion.omega_C_radps.squaredNorm() > 0.0 || motion.v_C_mps.squaredNorm() > 0.0;
  const bool misregistered = cs.misregistration_xyz_m != Eigen::Vector3d::Zero() ||
                             cs.misregistration_rpy_rad != Eigen::Vector3d::Zero();
  const bool timed = moving && (cs.time_offset_s != 0.0 || cs.rolling_shutter_s != 0.0);
  const cv::Mat* src = &linear;
  if (misregistered || timed) {
    buildWarpMaps(motion, out->clean_depth);
    // Beyond the border the rendered image's edge is repeated (a few pixels).
    cv::remap(linear, warped_rgb_, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    src = &warped_rgb_;
  }

  // Gains (colour noise's gain x auto exposure x white balance), colour noise,
  // 8-bit rounding: as in shade(), per pixel from the frame's hash.
  out->rgb.create(H, W, CV_8UC3);
  const ColorNoiseConfig& cn = config_.color_noise;
  const ColourState& st = colour_state_;
  const double g = cn.gain * st.exposure_gain;
  const PixelEncoder enc = makeEncoder(gamma_lut_, gamma_lut_f_, sigma_lut_, static_cast<float>(g * st.red_gain),
                                       static_cast<float>(g), static_cast<float>(g * st.blue_gain), cn.enabled);
  const std::uint64_t key = hashKey(config_.seed, kStreamColorNoise, frame_index);
  std::vector<std::int64_t> row_sum(H, 0);

#pragma omp parallel for schedule(static)
  for (int v = 0; v < H; ++v) {
    const float* c = src->ptr<float>(v);
    std::uint8_t* rgb8 = out->rgb.ptr<std::uint8_t>(v);
    std::int64_t sum = 0;
    for (int u = 0; u < W; ++u) {
      std::uint8_t* o = rgb8 + 3 * u;
      enc.encode(c + 3 * u, pixelHash(key, static_cast<std::uint64_t>(v) * W + u), o);
      sum += o[0] + o[1] + o[2];
    }
    row_sum[v] = sum;
  }
  std::int64_t total = 0;
  for (std::int64_t s : row_sum) total += s;
  colour_state_.mean_brightness = static_cast<double>(total) / (255.0 * 3.0 * W * H);
}

void Renderer::depthModel(long frame_index, Output* out) {
  const PinholeCamera& cam = config_.camera;
  const DepthNoiseConfig& dn = config_.depth_noise;
  const int W = cam.width, H = cam.height;
  out->depth_m.create(H, W, CV_32FC1);
  const cv::Mat& clean = out->clean_depth;
  const std::uint64_t key = hashKey(config_.seed, kStreamDepthNoise, frame_index);
  const float fb = static_cast<float>(cam.fx * dn.baseline_m);
  const float cos_start = std::cos(dn.grazing_start_deg * M_PI / 180.0);
  const float cos_max = std::cos(dn.grazing_max_deg * M_PI / 180.0);
  const float theta_start = dn.grazing_start_deg * M_PI / 180.0;
  const float inv_span = 1.0f / std::max(1e-6, (dn.grazing_max_deg - dn.grazing_start_deg) * M_PI / 180.0);
  // Tables against depth in 1 mm bins (kinect_model.h): Nguyen's base sigma,
  // the angle term's depth factor, and the quantisation variance dz^2 / 12.
  const float kBin = 0.001f;
  const int nbins = static_cast<int>(dn.max_range_m / kBin) + 256;
  std::vector<float> base(nbins), angle_k(nbins), qvar(nbins);
  for (int i = 0; i < nbins; ++i) {
    const double z = (i + 0.5) * kBin;
    base[i] = axialSigma(dn, z, 0.0);
    angle_k[i] = dn.angle_term ? 0.0001 / std::sqrt(z) : 0.0;
    const double q = dn.quantization ? quantizationStep(dn, z) : 0.0;
    qvar[i] = q * q / 12.0;
  }
  const float qk = dn.disparity_focal_px * dn.baseline_m * dn.disparity_subpixel;
  const float min_r = dn.min_range_m, max_r = dn.max_range_m;
  const float p_edge = dn.edge_dropout_prob, p_rand = dn.random_dropout_prob;
  const float jump0 = dn.edge_jump_m, jump1 = dn.edge_jump_per_m;
  const bool quant = dn.quantization;

#pragma omp parallel
  {
    std::vector<std::uint8_t> shadow(W);
#pragma omp for schedule(dynamic, 8)
    for (int v = 0; v < H; ++v) {
      const float* z = clean.ptr<float>(v);
      const float* zu = clean.ptr<float>(std::max(0, v - 1));
      const float* zd = clean.ptr<float>(std::min(H - 1, v + 1));
      const float* ci = cos_incidence_.ptr<float>(v);
      float* o = out->depth_m.ptr<float>(v);
      if (!dn.enabled) {
        for (int u = 0; u < W; ++u) o[u] = (z[u] >= min_r && z[u] <= max_r) ? z[u] : 0.f;
        continue;
      }
      // Projector shadow: the projector (at +x) lights pixel u at projector
      // column u - fb / z; a point is lit only if that column is left of the
      // columns of every surface point to its right (sweep right to left).
      std::fill(shadow.begin(), shadow.end(), 0);
      if (dn.projector_shadow) {
        const float* iz = inv_depth_.ptr<float>(v);
        float min_col = 1e30f;
        for (int u = W - 1; u >= 0; --u) {
          if (z[u] <= 0.f) continue;
          const float col = u - fb * iz[u];
          if (col >= min_col) {
            shadow[u] = 1;
          } else {
            min_col = col;
          }
        }
      }
      for (int u = 0; u < W; ++u) {
        const float zc = z[u];
        if (zc <= 0.f || shadow[u]) {
          o[u] = 0.f;
          continue;
        }
        const std::uint64_t h = pixelHash(key, static_cast<std::uint64_t>(v) * W + u);
        const std::uint32_t g_bits = static_cast<std::uint32_t>(h) & 0x1fffffu;
        const float u_edge = ((h >> 21) & 0x1fffff) * (1.0f / 2097152.0f);
        const float u_graze = ((h >> 42) & 0x1fffff) * (1.0f / 2097152.0f);
        // One uniform for both dropouts (edge_dropout_prob >= random_dropout_prob
        // in practice; edge pixels are then dropped with edge_dropout_prob).
        if (u_edge < p_rand) {
          o[u] = 0.f;
          continue;
        }
        // Depth edge: any 4-neighbour much nearer or farther.
        const float jump = jump0 + jump1 * zc;
        const float zl = u > 0 ? z[u - 1] : zc, zr = u + 1 < W ? z[u + 1] : zc;
        const bool edge = (zl > 0.f && std::abs(zl - zc) > jump) || (zr > 0.f && std::abs(zr - zc) > jump) ||
                          (zu[u] > 0.f && std::abs(zu[u] - zc) > jump) ||
                          (zd[u] > 0.f && std::abs(zd[u] - zc) > jump);
        if (edge && u_edge < p_edge) {
          o[u] = 0.f;
          continue;
        }
        // Grazing incidence: lost beyond grazing_max, increasingly from grazing_start.
        const float c = ci[u];
        if (c < cos_max) {
          o[u] = 0.f;
          continue;
        }
        const int ci_bin = static_cast<int>(c * 1023.0f + 0.5f);
        if (c < cos_start && u_graze < (theta_lut_[ci_bin] - theta_start) * inv_span) {
          o[u] = 0.f;
          continue;
        }
        const int bin = std::min(nbins - 1, static_cast<int>(zc * (1.0f / kBin)));
        const float sigma = base[bin] + angle_k[bin] * angle_lut_[ci_bin];
        const float sn = std::sqrt(std::max(sigma * sigma - qvar[bin], 0.25f * sigma * sigma));
        float m = zc + sn * tableGaussian21(g_bits);
        if (quant && m > 0.f) {
          const float d = static_cast<float>(static_cast<std::int32_t>(qk / m + 0.5f));  // m > 0
          m = d > 0.f ? qk / d : 0.f;
        }
        o[u] = (m >= min_r && m <= max_r) ? m : 0.f;
      }
    }
  }
}

void Renderer::render(const SceneMesh& mesh, const SE3& T_W_C, long frame_index,
                      const Eigen::Vector3d& omega_C, Output* out) {
  Motion motion;
  motion.omega_C_radps = omega_C;
  render(mesh, T_W_C, frame_index, motion, out);
}

void Renderer::render(const SceneMesh& mesh, const SE3& T_W_C, long frame_index,
                      const Motion& motion, Output* out) {
  const Eigen::Vector3d& omega_C = motion.omega_C_radps;
  // Fresh images every call: callers may still hold the previous frame's.
  out->rgb.release();
  out->depth_m.release();
  out->clean_depth.release();
  const double t0 = omp_get_wtime();
  setup(mesh, T_W_C);
  const double t1 = omp_get_wtime();
  rasterize();
  const double t2 = omp_get_wtime();
  const bool blur = config_.motion_blur && omega_C.norm() > 0.0;
  // Any colour sensor fault: shading and blur leave linear colour for stage 4b
  // (which then adds the noise); otherwise they add it, as before.
  const ColourSensorConfig& cs = config_.colour_sensor;
  const bool sensor = cs.geometricErrors() || cs.photometricErrors();
  shade(mesh, T_W_C, frame_index, !blur && !sensor, out);
  const double t3 = omp_get_wtime();
  if (blur) motionBlur(omega_C, frame_index, sensor ? &blurred_rgb_ : nullptr, out);
  const double t4 = omp_get_wtime();
  if (sensor) colourSensor(blur ? blurred_rgb_ : clean_rgb_, motion, frame_index, out);
  const double t5 = omp_get_wtime();
  depthModel(frame_index, out);
  const double t6 = omp_get_wtime();
  timing_.setup_ms = 1e3 * (t1 - t0);
  timing_.raster_ms = 1e3 * (t2 - t1);
  timing_.shade_ms = 1e3 * (t3 - t2);
  timing_.blur_ms = 1e3 * (t4 - t3);
  timing_.colour_sensor_ms = 1e3 * (t5 - t4);
  timing_.depth_ms = 1e3 * (t6 - t5);
  timing_.triangles_drawn = static_cast<int>(screen_.size());
  ids_.copyTo(out->triangle_id);
}

}  // namespace sim
}  // namespace groundfusion
