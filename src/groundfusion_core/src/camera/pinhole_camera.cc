#include "groundfusion_core/camera/pinhole_camera.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace groundfusion {

void PinholeCamera::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("PinholeCamera: " + what);
  };
  if (width <= 0) fail("width must be > 0, got " + std::to_string(width));
  if (height <= 0) fail("height must be > 0, got " + std::to_string(height));
  // A real camera: focal lengths giving a field of view below 170 deg
  // (|f| >= size / 2 / tan(85 deg); negative for a flipped axis, as ICL-NUIM's
  // fy), and the principal point inside the image.
  const double min_fx = 0.5 * width / std::tan(85.0 * M_PI / 180.0);
  const double min_fy = 0.5 * height / std::tan(85.0 * M_PI / 180.0);
  if (!std::isfinite(fx) || !(std::abs(fx) >= min_fx)) {
    fail("fx must be a focal length of at least " + std::to_string(min_fx) +
         " px in magnitude (a field of view below 170 deg), got " + std::to_string(fx));
  }
  if (!std::isfinite(fy) || !(std::abs(fy) >= min_fy)) {
    fail("fy must be a focal length of at least " + std::to_string(min_fy) +
         " px in magnitude (a field of view below 170 deg), got " + std::to_string(fy));
  }
  if (!std::isfinite(cx) || cx < -0.5 || cx > width - 0.5) {
    fail("cx must lie inside the image ([-0.5, " + std::to_string(width - 0.5) + "] px), got " + std::to_string(cx));
  }
  if (!std::isfinite(cy) || cy < -0.5 || cy > height - 0.5) {
    fail("cy must lie inside the image ([-0.5, " + std::to_string(height - 0.5) + "] px), got " + std::to_string(cy));
  }
}

PinholeCamera PinholeCamera::level(int level) const {
  if (level < 0) throw std::invalid_argument("PinholeCamera::level: negative level");
  PinholeCamera c = *this;
  for (int i = 0; i < level; ++i) {
    c.width = (c.width + 1) / 2;
    c.height = (c.height + 1) / 2;
    c.fx *= 0.5;
    c.fy *= 0.5;
    // Pixel centre u at the finer level maps to (u - 0.5) / 2 at the coarser one.
    c.cx = (c.cx - 0.5) * 0.5;
    c.cy = (c.cy - 0.5) * 0.5;
  }
  return c;
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d K;
  K << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return K;
}

std::string PinholeCamera::toString() const {
  std::ostringstream os;
  os << width << "x" << height << " fx=" << fx << " fy=" << fy << " cx=" << cx << " cy=" << cy;
  return os.str();
}

namespace {
void requireType(const cv::Mat& m, int type, const char* what) {
  if (m.empty()) throw std::invalid_argument(std::string(what) + ": empty image");
  if (m.type() != type) {
    throw std::invalid_argument(std::string(what) + ": wrong image type " + std::to_string(m.type()) +
                                " (expected " + std::to_string(type) + ")");
  }
}
}  // namespace

namespace {
// One output pixel of downsampleDepth from up to four samples, in the order
// (0,0), (1,0), (0,1), (1,1); n = number of samples present.
inline float blockDepth(const float* z, int n, float max_diff_m) {
  // Invalid samples count as +inf for the minimum and add exactly 0 to the
  // sum, so the result equals the mean over the valid samples near the
  // nearest one, summed in sample order.
  const float inf = std::numeric_limits<float>::infinity();
  bool ok[4];
  float ref = inf;
  for (int i = 0; i < n; ++i) {
    ok[i] = z[i] > 0.0f && std::isfinite(z[i]);
    ref = std::min(ref, ok[i] ? z[i] : inf);
  }
  float sum = 0.0f;
  int cnt = 0;
  for (int i = 0; i < n; ++i) {
    const bool use = ok[i] && z[i] - ref <= max_diff_m;
    sum += use ? z[i] : 0.0f;
    cnt += use;
  }
  return cnt > 0 ? sum / cnt : 0.0f;
}
// Full 2x2 blocks of one output row, 8 at a time (GCC/Clang vector
// extension): the same arithmetic as blockDepth (invalid = +inf for the
// minimum and 0 in the sum, summed in sample order); returns the number of
// output pixels written (a multiple of 8, at most n).
typedef float v8f __attribute__((vector_size(32)));
typedef float v8f_unaligned __attribute__((vector_size(32), aligned(4)));
typedef int v8i __attribute__((vector_size(32)));

inline int downsampleDepthRow8(const float* r0, const float* r1, int n, float max_diff_m,
                               float* o) {
  const v8i even = {0, 2, 4, 6, 8, 10, 12, 14}, odd = {1, 3, 5, 7, 9, 11, 13, 15};
  const float inf = std::numeric_limits<float>::infinity();
  const float fmax = std::numeric_limits<float>::max();
  const v8f vinf = v8f{} + inf, vfmax = v8f{} + fmax, vdiff = v8f{} + max_diff_m;
  const v8f zero = v8f{}, one = v8f{} + 1.0f;
  int x = 0;
  for (; x + 8 <= n; x += 8) {
    const v8f p0 = *reinterpret_cast<const v8f_unaligned*>(r0 + 2 * x);
    const v8f p1 = *reinterpret_cast<const v8f_unaligned*>(r0 + 2 * x + 8);
    const v8f q0 = *reinterpret_cast<const v8f_unaligned*>(r1 + 2 * x);
    const v8f q1 = *reinterpret_cast<const v8f_unaligned*>(r1 + 2 * x + 8);
    const v8f a = __builtin_shuffle(p0, p1, even), b = __builtin_shuffle(p0, p1, odd);
    const v8f c = __builtin_shuffle(q0, q1, even), d = __builtin_shuffle(q0, q1, odd);
    const v8i oa = (a > zero) & (a <= vfmax), ob = (b > zero) & (b <= vfmax);
    const v8i oc = (c > zero) & (c <= vfmax), od = (d > zero) & (d <= vfmax);
    const v8f ma = oa ? a : vinf, mb = ob ? b : vinf, mc = oc ? c : vinf, md = od ? d : vinf;
    const v8f mab = mb < ma ? mb : ma, mcd = md < mc ? md : mc;
    const v8f ref = mcd < mab ? mcd : mab;
    const v8i ua = oa & (a - ref <= vdiff), ub = ob & (b - ref <= vdiff);
    const v8i uc = oc & (c - ref <= vdiff), ud = od & (d - ref <= vdiff);
    const v8f sum = (((ua ? a : zero) + (ub ? b : zero)) + (uc ? c : zero)) + (ud ? d : zero);
    const v8f cnt = ((ua ? one : zero) + (ub ? one : zero)) + ((uc ? one : zero) + (ud ? one : zero));
    // cnt = 0 only with sum = 0.
    *reinterpret_cast<v8f_unaligned*>(o + x) = sum / (cnt < one ? one : cnt);
  }
  return x;
}
}  // namespace

namespace {
// exp(x) for x <= 0 (x below -87 gives 0), branch-free so that the loops that
// call it vectorise: 2^(x log2 e) as 2^n times a degree-6 polynomial of the
// fraction (relative error ~1e-7 on [0, 1)).
inline float expNonPositive(float x) {
  const float t = std::max(x, -87.0f) * 1.44269504f;
  const float fl = std::floor(t);
  const float f = t - fl;
  float p = 1.5353362e-4f;
  p = p * f + 1.3398874e-3f;
  p = p * f + 9.6180779e-3f;
  p = p * f + 5.5503406e-2f;
  p = p * f + 2.4022652e-1f;
  p = p * f + 6.9314720e-1f;
  p = p * f + 1.0f;
  const int32_t bits = (static_cast<int32_t>(fl) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return x < -87.0f ? 0.0f : p * scale;
}
}  // namespace

cv::Mat bilateralFilterDepth(const cv::Mat& depth, int diameter_px, float sigma_depth_m,
                             float sigma_space_px) {
  requireType(depth, CV_32FC1, "bilateralFilterDepth");
  if (diameter_px < 1 || diameter_px % 2 == 0) {
    throw std::invalid_argument("bilateralFilterDepth: diameter_px must be odd and >= 1, got " +
                                std::to_string(diameter_px));
  }
  if (!(sigma_depth_m > 0.0f) || !(sigma_space_px > 0.0f)) {
    throw std::invalid_argument("bilateralFilterDepth: sigma_depth_m and sigma_space_px must be > 0");
  }
  const int r = diameter_px / 2, w = depth.cols, h = depth.rows;
  // The taps of the disc (cv::bilateralFilter's: distance <= radius).
  struct Tap {
    int dy, dx;
    float weight;
  };
  std::vector<Tap> taps;
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx) {
      const float d2 = static_cast<float>(dx * dx + dy * dy);
      if (std::sqrt(d2) > r) continue;
      taps.push_back({dy, dx, std::exp(-0.5f * d2 / (sigma_space_px * sigma_space_px))});
    }
  }
  // Padded by r on every side, mirrored (reflect-101).
  cv::Mat padded;
  cv::copyMakeBorder(depth, padded, r, r, r, r, cv::BORDER_REFLECT_101);
  const float range_coeff = -0.5f / (sigma_depth_m * sigma_depth_m);
  const float fmax = std::numeric_limits<float>::max();
  cv::Mat out(h, w, CV_32FC1);
#pragma omp parallel
  {
    std::vector<float> sum(w), wsum(w);
#pragma omp for schedule(static)
    for (int y = 0; y < h; ++y) {
      const float* __restrict__ c = padded.ptr<float>(y + r) + r;
      float* __restrict__ s = sum.data();
      float* __restrict__ ws = wsum.data();
      std::fill(sum.begin(), sum.end(), 0.0f);
      std::fill(wsum.begin(), wsum.end(), 0.0f);
      for (const Tap& tap : taps) {
        const float* __restrict__ q = padded.ptr<float>(y + r + tap.dy) + r + tap.dx;
        const float tw = tap.weight;
#pragma omp simd
        for (int x = 0; x < w; ++x) {
          const bool valid = (q[x] > 0.0f) & (q[x] <= fmax);
          const float qv = valid ? q[x] : 0.0f;  // NaN and inf add nothing
          const float d = qv - c[x];
          const float wt = valid ? tw * expNonPositive(range_coeff * d * d) : 0.0f;
          s[x] += wt * qv;
          ws[x] += wt;
        }
      }
      float* o = out.ptr<float>(y);
#pragma omp simd
      for (int x = 0; x < w; ++x) o[x] = (c[x] > 0.0f) & (c[x] <= fmax) ? s[x] / ws[x] : 0.0f;
    }
  }
  return out;
}

cv::Mat downsampleDepth(const cv::Mat& depth, float max_diff_m) {
  requireType(depth, CV_32FC1, "downsampleDepth");
  const int w = (depth.cols + 1) / 2, h = (depth.rows + 1) / 2;
  cv::Mat out(h, w, CV_32FC1);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    float* o = out.ptr<float>(y);
    const float* r0 = depth.ptr<float>(2 * y);
    const bool has_r1 = 2 * y + 1 < depth.rows;
    const float* r1 = has_r1 ? depth.ptr<float>(2 * y + 1) : r0;
    // Full 2x2 blocks 8 at a time, then the rest (and an odd last column /
    // row) one by one.
    const int done = has_r1 ? downsampleDepthRow8(r0, r1, depth.cols / 2, max_diff_m, o) : 0;
    for (int x = done; x < w; ++x) {
      const int xx = 2 * x;
      const bool has_c1 = xx + 1 < depth.cols;
      float z[4];
      int n = 0;
      z[n++] = r0[xx];
      if (has_c1) z[n++] = r0[xx + 1];
      if (has_r1) {
        z[n++] = r1[xx];
        if (has_c1) z[n++] = r1[xx + 1];
      }
      o[x] = blockDepth(z, n, max_diff_m);
    }
  }
  return out;
}

cv::Mat downsampleIntensity(const cv::Mat& intensity) {
  requireType(intensity, CV_32FC1, "downsampleIntensity");
  // The mean of each 2x2 block (of the pixels an odd last row / column has):
  // coarse pixel u' is centred on fine u = 2 u' + 0.5, as the depth pyramid
  // and PinholeCamera::level() (and the model's intensity) have it.
  const int w = (intensity.cols + 1) / 2, h = (intensity.rows + 1) / 2;
  cv::Mat out(h, w, CV_32FC1);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    float* o = out.ptr<float>(y);
    const float* r0 = intensity.ptr<float>(2 * y);
    const bool has_r1 = 2 * y + 1 < intensity.rows;
    const float* r1 = has_r1 ? intensity.ptr<float>(2 * y + 1) : r0;
    for (int x = 0; x < w; ++x) {
      const int xx = 2 * x;
      const int xx1 = xx + 1 < intensity.cols ? xx + 1 : xx;
      o[x] = 0.25f * (r0[xx] + r0[xx1] + r1[xx] + r1[xx1]);
    }
  }
  return out;
}

std::vector<cv::Mat> buildDepthPyramid(const cv::Mat& depth, int levels, float max_diff_m) {
  if (levels < 1) throw std::invalid_argument("buildDepthPyramid: levels must be >= 1");
  std::vector<cv::Mat> pyr{depth};
  for (int i = 1; i < levels; ++i) pyr.push_back(downsampleDepth(pyr.back(), max_diff_m));
  return pyr;
}

std::vector<cv::Mat> buildIntensityPyramid(const cv::Mat& intensity, int levels) {
  if (levels < 1) throw std::invalid_argument("buildIntensityPyramid: levels must be >= 1");
  std::vector<cv::Mat> pyr{intensity};
  for (int i = 1; i < levels; ++i) pyr.push_back(downsampleIntensity(pyr.back()));
  return pyr;
}

cv::Mat depthToVertexMap(const cv::Mat& depth, const PinholeCamera& camera) {
  requireType(depth, CV_32FC1, "depthToVertexMap");
  if (depth.cols != camera.width || depth.rows != camera.height) {
    throw std::invalid_argument("depthToVertexMap: depth is " + std::to_string(depth.cols) + "x" +
                                std::to_string(depth.rows) + " but the camera is " +
                                std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float ifx = static_cast<float>(1.0 / camera.fx), ify = static_cast<float>(1.0 / camera.fy);
  const float cx = static_cast<float>(camera.cx), cy = static_cast<float>(camera.cy);
  cv::Mat out(depth.rows, depth.cols, CV_32FC3);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < depth.rows; ++y) {
    const float* d = depth.ptr<float>(y);
    cv::Vec3f* o = out.ptr<cv::Vec3f>(y);
    for (int x = 0; x < depth.cols; ++x) {
      const float z = d[x];
      if (z > 0.0f && std::isfinite(z)) {
        o[x] = cv::Vec3f((x - cx) * ifx * z, (y - cy) * ify * z, z);
      } else {
        o[x] = cv::Vec3f(nan, nan, nan);
      }
    }
  }
  return out;
}

cv::Mat vertexToNormalMap(const cv::Mat& vertices, float max_neighbour_dist_m) {
  requireType(vertices, CV_32FC3, "vertexToNormalMap");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const cv::Vec3f nan3(nan, nan, nan);
  const float max_d2 = max_neighbour_dist_m * max_neighbour_dist_m;
  cv::Mat out(vertices.rows, vertices.cols, CV_32FC3);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < vertices.rows; ++y) {
    cv::Vec3f* o = out.ptr<cv::Vec3f>(y);
    if (y == 0 || y == vertices.rows - 1) {
      for (int x = 0; x < vertices.cols; ++x) o[x] = nan3;
      continue;
    }
    const cv::Vec3f* up = vertices.ptr<cv::Vec3f>(y - 1);
    const cv::Vec3f* row = vertices.ptr<cv::Vec3f>(y);
    const cv::Vec3f* down = vertices.ptr<cv::Vec3f>(y + 1);
    o[0] = nan3;
    o[vertices.cols - 1] = nan3;
    for (int x = 1; x < vertices.cols - 1; ++x) {
      o[x] = nan3;
      const cv::Vec3f& c = row[x];
      const cv::Vec3f& l = row[x - 1];
      const cv::Vec3f& r = row[x + 1];
      const cv::Vec3f& u = up[x];
      const cv::Vec3f& d = down[x];
      if (std::isnan(c[2]) || std::isnan(l[2]) || std::isnan(r[2]) || std::isnan(u[2]) ||
          std::isnan(d[2])) {
        continue;
      }
      const cv::Vec3f dx = r - l, dy = d - u;
      if (dx.dot(dx) > 4.0f * max_d2 || dy.dot(dy) > 4.0f * max_d2) continue;
      cv::Vec3f n = dx.cross(dy);
      const float len = std::sqrt(n.dot(n));
      if (!(len > 0.0f)) continue;
      n *= 1.0f / len;
      if (n.dot(c) > 0.0f) n = -n;  // face the camera
      o[x] = n;
    }
  }
  return out;
}

}  // namespace groundfusion
