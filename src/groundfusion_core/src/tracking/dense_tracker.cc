#include "groundfusion_core/tracking/dense_tracker.h"

#include <omp.h>

#include <Eigen/Eigenvalues>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace groundfusion {

void DenseTrackerConfig::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("DenseTrackerConfig: " + what);
  };
  if (num_levels < 1 || num_levels > kMaxLevels) {
    fail("num_levels must be in [1, " + std::to_string(kMaxLevels) + "], got " +
         std::to_string(num_levels));
  }
  if (static_cast<int>(iterations_per_level.size()) != num_levels) {
    fail("iterations_per_level must have num_levels (" + std::to_string(num_levels) +
         ") entries, got " + std::to_string(iterations_per_level.size()));
  }
  for (int it : iterations_per_level) {
    if (it < 0) fail("iterations_per_level entries must be >= 0");
  }
  if (level0_stride < 1 || level0_stride > 4) {
    fail("level0_stride must be in [1, 4], got " + std::to_string(level0_stride));
  }
  if (level1_stride < 1 || level1_stride > 4) {
    fail("level1_stride must be in [1, 4], got " + std::to_string(level1_stride));
  }
  if (!(w_rgb >= 0.0)) fail("w_rgb must be >= 0");
  if (!(huber_icp_m > 0.0)) fail("huber_icp_m must be > 0");
  if (!(huber_rgb > 0.0)) fail("huber_rgb must be > 0");
  if (!(max_icp_distance_m > 0.0)) fail("max_icp_distance_m must be > 0");
  if (!(max_normal_angle_deg > 0.0 && max_normal_angle_deg <= 180.0)) {
    fail("max_normal_angle_deg must be in (0, 180]");
  }
  if (!(max_rgb_residual > 0.0)) fail("max_rgb_residual must be > 0");
  if (!(min_rgb_gradient >= 0.0)) fail("min_rgb_gradient must be >= 0");
  if (!(rgb_max_depth_diff_m > 0.0)) fail("rgb_max_depth_diff_m must be > 0");
  if (!(depth_noise_a_m > 0.0) || !(depth_noise_b_per_m >= 0.0)) {
    fail("depth_noise_a_m must be > 0 and depth_noise_b_per_m >= 0");
  }
  if (!(convergence_translation_m >= 0.0)) fail("convergence_translation_m must be >= 0");
  if (!(convergence_rotation_rad >= 0.0)) fail("convergence_rotation_rad must be >= 0");
  if (!(convergence_level_scale >= 1.0 && convergence_level_scale <= 16.0)) {
    fail("convergence_level_scale must be in [1, 16]");
  }
  if (!(weak_eigenvalue_ratio > 0.0 && weak_eigenvalue_ratio < 1.0)) {
    fail("weak_eigenvalue_ratio must be in (0, 1)");
  }
  if (min_inliers < 6) fail("min_inliers must be >= 6");
  if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0))
    fail("min_inlier_ratio must be in [0, 1]");
  if (!(max_motion_translation_m > 0.0)) fail("max_motion_translation_m must be > 0");
  if (!(max_motion_rotation_rad > 0.0)) fail("max_motion_rotation_rad must be > 0");
  if (!(rgb_affine_max_gain >= 1.0) || !std::isfinite(rgb_affine_max_gain)) fail("rgb_affine_max_gain must be >= 1");
  if (!(rgb_affine_max_bias >= 0.0) || !std::isfinite(rgb_affine_max_bias)) fail("rgb_affine_max_bias must be >= 0");
  if (!(rgb_gradient_scale >= 0.0) || !std::isfinite(rgb_gradient_scale)) fail("rgb_gradient_scale must be >= 0");
  if (rgb_edge_band_px < 0 || rgb_edge_band_px > 16) fail("rgb_edge_band_px must be in [0, 16]");
  if (!(rgb_edge_jump_ratio > 0.0) || !std::isfinite(rgb_edge_jump_ratio)) fail("rgb_edge_jump_ratio must be > 0");
  if (!(rgb_consistency_chi2 >= 0.0) || !std::isfinite(rgb_consistency_chi2)) fail("rgb_consistency_chi2 must be >= 0");
  if (rgb_consistency_pixels < 1) fail("rgb_consistency_pixels must be >= 1");
  if (!(rgb_weak_direction_weight >= 0.0) || !std::isfinite(rgb_weak_direction_weight)) {
    fail("rgb_weak_direction_weight must be >= 0");
  }
}

const char* toString(RgbWeighting w) { return w == RgbWeighting::kNoise ? "noise" : "fixed"; }

const char* toString(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kOk:
      return "ok";
    case TrackingStatus::kNoPrediction:
      return "no_prediction";
    case TrackingStatus::kTooFewInliers:
      return "too_few_inliers";
    case TrackingStatus::kDegenerate:
      return "degenerate";
    case TrackingStatus::kExcessiveMotion:
      return "excessive_motion";
  }
  return "unknown";
}

EigenAnalysis analyseSystem(const Matrix6d& H, double ratio) {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> es(H);
  EigenAnalysis ea;
  ea.eigenvalues = es.eigenvalues();  // ascending
  ea.eigenvectors = es.eigenvectors();
  const double max_ev = ea.eigenvalues(5);
  if (!(max_ev > 0.0)) {
    ea.weak_count = 6;
    return ea;
  }
  while (ea.weak_count < 6 && !(ea.eigenvalues(ea.weak_count) >= ratio * max_ev)) ++ea.weak_count;
  return ea;
}

std::string TrackingHealth::weakAxesString() const {
  static const char* kNames[6] = {"tx", "ty", "tz", "rx", "ry", "rz"};
  std::string s;
  for (int i = 0; i < 6; ++i) {
    if (weak_axes_mask & (1 << i)) {
      if (!s.empty()) s += ",";
      s += kNames[i];
    }
  }
  return s;
}

TrackingFrame buildTrackingFrame(const cv::Mat& depth, const cv::Mat& intensity,
                                 const PinholeCamera& camera, int levels,
                                 const cv::Mat& normal_depth, int normal_level) {
  if (depth.type() != CV_32FC1 || intensity.type() != CV_32FC1) {
    throw std::invalid_argument("buildTrackingFrame: depth and intensity must be CV_32FC1");
  }
  if (depth.cols != camera.width || depth.rows != camera.height ||
      intensity.size() != depth.size()) {
    throw std::invalid_argument(
        "buildTrackingFrame: depth " + std::to_string(depth.cols) + "x" +
        std::to_string(depth.rows) + ", intensity " + std::to_string(intensity.cols) + "x" +
        std::to_string(intensity.rows) + " and camera " + std::to_string(camera.width) + "x" +
        std::to_string(camera.height) + " must agree");
  }
  const cv::Mat& nd = normal_depth.empty() ? depth : normal_depth;
  if (nd.size() != depth.size() || nd.type() != CV_32FC1) {
    throw std::invalid_argument("buildTrackingFrame: normal_depth must match depth");
  }
  TrackingFrame f;
  f.depth = buildDepthPyramid(depth, levels);
  std::vector<cv::Mat> nd_pyr = normal_depth.empty() ? f.depth : buildDepthPyramid(nd, levels);
  f.intensity = buildIntensityPyramid(intensity, levels);
  const int nl = std::min(normal_level, levels - 1);
  for (int l = 0; l < levels; ++l) {
    f.cameras.push_back(camera.level(l));
    f.vertices.push_back(depthToVertexMap(f.depth[l], f.cameras[l]));
    if (l < nl) {
      f.normals.emplace_back();
    } else if (normal_depth.empty()) {
      f.normals.push_back(vertexToNormalMap(f.vertices[l]));  // same depth: reuse
    } else {
      f.normals.push_back(vertexToNormalMap(depthToVertexMap(nd_pyr[l], f.cameras[l])));
    }
  }
  // Levels finer than normal_level take their normals from it (a baseline of
  // 2^k pixels over averaged depth: much less noise on Kinect-class depth),
  // where the depths agree.
  for (int l = nl - 1; l >= 0; --l) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const int k = nl - l;
    const cv::Mat& dl = nd_pyr[l];
    cv::Mat nout(dl.size(), CV_32FC3);
    const cv::Mat& nsrc = f.normals[nl];
    const cv::Mat& dsrc = nd_pyr[nl];
#pragma omp parallel for schedule(static)
    for (int y = 0; y < dl.rows; ++y) {
      const float* d = dl.ptr<float>(y);
      cv::Vec3f* o = nout.ptr<cv::Vec3f>(y);
      const int ys = std::min(y >> k, nsrc.rows - 1);
      const cv::Vec3f* src = nsrc.ptr<cv::Vec3f>(ys);
      const float* ds = dsrc.ptr<float>(ys);
      for (int x = 0; x < dl.cols; ++x) {
        const int xs = std::min(x >> k, nsrc.cols - 1);
        const bool ok = d[x] > 0.0f && std::fabs(ds[xs] - d[x]) < 0.05f * d[x];
        o[x] = ok ? src[xs] : cv::Vec3f(nan, nan, nan);
      }
    }
    f.normals[l] = nout;
  }
  int valid = 0;
#pragma omp parallel for schedule(static) reduction(+ : valid)
  for (int y = 0; y < depth.rows; ++y) {
    const float* d = depth.ptr<float>(y);
    for (int x = 0; x < depth.cols; ++x) valid += d[x] > 0.0f;
  }
  f.valid_pixels = valid;
  return f;
}

// Upper triangle of H (21), b (6), and the error statistics of one linearisation.
struct DenseTracker::System {
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  Matrix6d H_icp = Matrix6d::Zero();  // the ICP term alone (consistency check)
  Vector6d b_icp = Vector6d::Zero();
  double icp_scale = 1.0;               // the factor H_icp and b_icp carry over the raw sums
  double rgb_weight = 0.0;              // the factor of the photometric system in H
  int n_icp = 0, n_rgb = 0;
  double rho_icp = 0.0, rho_rgb = 0.0;  // robust error sums
  double sq_icp = 0.0, sq_rgb = 0.0;    // squared residual sums
  // Weighted sums over the photometric inliers of the predicted (P) against
  // the current (I) intensity: the affine brightness fit.
  double aw = 0.0, ai = 0.0, ap = 0.0, aii = 0.0, aip = 0.0;
  int stride = 1;                       // pixel stride it was evaluated with
};

// The Gauss-Newton state of one track() call, carried from level to level.
struct DenseTracker::Solve {
  SE3 T_R_C;               // the estimate: the current camera in the reference camera
  TrackingIteration info;  // what the hook is shown
  System last;             // the finest level's last system (valid with have_last)
  bool have_last = false;
  bool degenerate = false;  // the finest level's system could not be solved
  int global_it = 0;        // iterations over all levels so far
  // Photometric state: brightness of the current frame, the measured noise
  // of both terms (previous iteration), the consistency factor.
  double gain = 1.0, bias = 0.0;
  double sigma2_icp = 0.0, sigma2_rgb = 0.0;  // 0: not measured yet (priors)
  double consistency_factor = 1.0;
  double consistency_chi2 = 0.0;
};

namespace {

// Eight float lanes (GCC/Clang vector extension: one AVX register, or two
// SSE registers in the portable build).
typedef float v8f __attribute__((vector_size(32)));
typedef float v8f_unaligned __attribute__((vector_size(32), aligned(4)));
constexpr int kLanes = 8;

// Unaligned load of 8 floats (a macro-like cast: no vector-returning function
// in the portable ABI).
#define GF_LOAD8(p) (*reinterpret_cast<const v8f_unaligned*>(p))

// Four float lanes: one record of PredictionLevel::photometric.
typedef float v4f __attribute__((vector_size(16)));
typedef float v4f_unaligned __attribute__((vector_size(16), aligned(4)));
#define GF_LOAD4(p) (*reinterpret_cast<const v4f_unaligned*>(p))

// Sum of the lanes in a fixed order.
inline float laneSum(const v8f& v) {
  return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
}

// Per-thread accumulator in double, fed row by row; threads are reduced in a
// fixed order afterwards (no lock per pixel). h: upper triangle of J^T W J
// row by row, g: J^T W r.
struct Accumulator {
  double h[21] = {0};
  double g[6] = {0};
  double rho = 0.0, sq = 0.0, k2 = 0.0;
  int n = 0;

  void merge(const Accumulator& o) {
    for (int i = 0; i < 21; ++i) h[i] += o.h[i];
    for (int i = 0; i < 6; ++i) g[i] += o.g[i];
    rho += o.rho;
    sq += o.sq;
    k2 += o.k2;
    n += o.n;
  }
  void unpack(double scale, Matrix6d* H, Vector6d* b) const {
    int k = 0;
    for (int i = 0; i < 6; ++i) {
      for (int j = i; j < 6; ++j) {
        (*H)(i, j) += scale * h[k];
        if (j != i) (*H)(j, i) += scale * h[k];
        ++k;
      }
      (*b)(i) -= scale * g[i];
    }
  }
};

// The terms of one image row in structure-of-arrays form (phase 1 of the
// accumulation: Jacobian, residual and weight per inlier), summed in float
// with kLanes independent lanes (phase 2), then added to an Accumulator.
class TermBuffer {
 public:
  explicit TermBuffer(int capacity)
      : cap_((capacity + kLanes - 1) / kLanes * kLanes),
        storage_(static_cast<size_t>(8) * cap_ + kLanes) {
    // 32-byte aligned start; cap_ is a multiple of kLanes.
    const uintptr_t addr = reinterpret_cast<uintptr_t>(storage_.data());
    base_ = storage_.data() + ((32 - addr % 32) % 32) / sizeof(float);
  }
  void clear() {
    n_ = 0;
    rho_ = sq_ = k2_ = 0.0f;
  }
  inline void push(const float J[6], float r, float w, float rho, float k2 = 1.0f) {
    float* c = base_ + n_;
    for (int k = 0; k < 6; ++k) c[k * cap_] = J[k];
    c[6 * cap_] = r;
    c[7 * cap_] = w;
    rho_ += rho;
    sq_ += r * r;
    k2_ += k2;
    ++n_;
  }
  /// Adds the row's 21 + 6 sums and statistics to `acc` and clears the row.
  void flushInto(Accumulator* acc) {
    if (n_ > 0) {
      const int n = (n_ + kLanes - 1) / kLanes * kLanes;
      for (int k = 0; k < 8; ++k) {
        for (int x = n_; x < n; ++x) base_[k * cap_ + x] = 0.0f;
      }
      float out[27];
      sumRow<0>(n, out);
      sumRow<1>(n, out);
      sumRow<2>(n, out);
      sumRow<3>(n, out);
      sumRow<4>(n, out);
      sumRow<5>(n, out);
      int k = 0, o = 0;
      for (int i = 0; i < 6; ++i) {
        for (int j = i; j < 6; ++j) acc->h[k++] += out[o++];
        acc->g[i] += out[o++];
      }
      acc->rho += rho_;
      acc->sq += sq_;
      acc->k2 += k2_;
      acc->n += n_;
    }
    clear();
  }

 private:
  // Row I of the 6x7 block [J^T W J | J^T W r]: sums of w J_I J_j (j >= I)
  // and w J_I r, written to out at the packed offset of row I.
  template <int I>
  void sumRow(int n, float* out) const {
    constexpr int kCols = 7 - I;
    constexpr int kOffset = I * 7 - I * (I - 1) / 2;  // sum of (7 - i), i < I
    v8f acc[kCols];
    for (int j = 0; j < kCols; ++j) acc[j] = v8f{};
    const float* w = base_ + 7 * cap_;
    const float* ji = base_ + I * cap_;
    for (int x = 0; x < n; x += kLanes) {
      const v8f wj = GF_LOAD8(w + x) * GF_LOAD8(ji + x);
      for (int j = 0; j < kCols; ++j) acc[j] += wj * GF_LOAD8(base_ + (I + j) * cap_ + x);
    }
    for (int j = 0; j < kCols; ++j) out[kOffset + j] = laneSum(acc[j]);
  }

  int cap_;
  std::vector<float> storage_;
  float* base_ = nullptr;
  int n_ = 0;
  float rho_ = 0.0f, sq_ = 0.0f, k2_ = 0.0f;
};

inline void robust(bool huber, float delta, float r, float* w, float* rho) {
  const float a = std::fabs(r);
  if (!huber || a <= delta) {
    *w = 1.0f;
    *rho = 0.5f * r * r;
  } else {
    *w = delta / a;
    *rho = delta * (a - 0.5f * delta);
  }
}

inline bool validVertex(const cv::Vec3f& v) { return !std::isnan(v[2]); }

// The reference's vertex and normal bilinearly interpolated at pixel (u, v)
// where its 2x2 footprint lies on one surface (every vertex and normal
// valid, depths within 5 mm + 3 sigma of the nearest pixel's); else *rv and
// *rn (the nearest pixel's) are kept.
inline void interpolateReference(const PredictionLevel& ref, float u, float v, float noise_a,
                                 float noise_b, cv::Vec3f* rv, cv::Vec3f* rn) {
  const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= ref.vertices.cols || y0 + 1 >= ref.vertices.rows) return;
  const cv::Vec3f* V0 = ref.vertices.ptr<cv::Vec3f>(y0) + x0;
  const cv::Vec3f* V1 = ref.vertices.ptr<cv::Vec3f>(y0 + 1) + x0;
  const cv::Vec3f* N0 = ref.normals.ptr<cv::Vec3f>(y0) + x0;
  const cv::Vec3f* N1 = ref.normals.ptr<cv::Vec3f>(y0 + 1) + x0;
  const float z = (*rv)[2], dz = z - 0.4f;
  const float tol = 0.005f + 3.0f * (noise_a + noise_b * dz * dz);
  const cv::Vec3f* vs[4] = {V0, V0 + 1, V1, V1 + 1};
  const cv::Vec3f* ns[4] = {N0, N0 + 1, N1, N1 + 1};
  for (int k = 0; k < 4; ++k) {
    if (!(std::fabs((*vs[k])[2] - z) <= tol) || std::isnan((*ns[k])[2])) return;
  }
  const float ax = u - x0, ay = v - y0;
  const float w[4] = {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
  cv::Vec3f pv(0, 0, 0), pn(0, 0, 0);
  for (int k = 0; k < 4; ++k) {
    pv += w[k] * *vs[k];
    pn += w[k] * *ns[k];
  }
  const float len = std::sqrt(pn.dot(pn));
  if (!(len > 1e-3f)) return;
  *rv = pv;
  *rn = pn * (1.0f / len);
}

// Valid current pixels at level 0 on the grid of the given stride.
int evaluatedValidPixels(const TrackingFrame& frame, int stride) {
  if (stride == 1) return frame.valid_pixels;
  const cv::Mat& v = frame.vertices[0];
  int n = 0;
  for (int y = 0; y < v.rows; y += stride) {
    const cv::Vec3f* row = v.ptr<cv::Vec3f>(y);
    for (int x = 0; x < v.cols; x += stride) n += validVertex(row[x]);
  }
  return n;
}

}  // namespace

DenseTracker::DenseTracker(const DenseTrackerConfig& config) : config_(config) {
  config_.validate();
}

double DenseTracker::rgbWeight(const Solve& solve) const {
  double w = config_.w_rgb * solve.consistency_factor;
  if (config_.rgb_weighting == RgbWeighting::kNoise) {
    // Priors until measured: the depth noise at 1 m (what the ICP residuals
    // are scaled to) and 0.03 intensity units.
    const double sigma_1m = config_.depth_noise_a_m + config_.depth_noise_b_per_m * 0.36;
    const double s2_icp = solve.sigma2_icp > 0.0 ? solve.sigma2_icp : sigma_1m * sigma_1m;
    const double s2_rgb = solve.sigma2_rgb > 0.0 ? solve.sigma2_rgb : 0.03 * 0.03;
    w *= s2_icp / s2_rgb;
  }
  return w;
}

void DenseTracker::updatePhotometricState(const System& s, Solve* solve) const {
  // Noise: 2 rho / n, the robust mean square (quadratic within the Huber
  // threshold, linear beyond: outliers do not inflate it).
  constexpr int kMinPixels = 50;
  if (s.n_icp >= kMinPixels) solve->sigma2_icp = s.icp_scale * 2.0 * s.rho_icp / s.n_icp;
  if (s.n_rgb >= kMinPixels) solve->sigma2_rgb = std::max(1e-8, 2.0 * s.rho_rgb / s.n_rgb);
  if (!config_.rgb_affine || s.n_rgb < kMinPixels || !(s.aw > 0.0)) return;
  // Weighted least squares of P = gain I + bias, with a weak prior towards
  // (1, 0) (a scene of one grey leaves the gain undetermined).
  const double lambda = 1e-3 * s.aw;
  Eigen::Matrix2d A;
  A << s.aii + lambda, s.ai, s.ai, s.aw + lambda;
  const Eigen::Vector2d rhs(s.aip + lambda, s.ap);
  const Eigen::Vector2d x = A.ldlt().solve(rhs);
  if (!x.allFinite()) return;
  const double gmax = config_.rgb_affine_max_gain, bmax = config_.rgb_affine_max_bias;
  solve->gain = std::min(gmax, std::max(1.0 / gmax, x(0)));
  solve->bias = std::min(bmax, std::max(-bmax, x(1)));
}

void DenseTracker::checkConsistency(const System& s, Solve* solve) const {
  if (config_.rgb_consistency_chi2 <= 0.0 || s.n_rgb == 0 || s.n_icp < 6) return;
  // The step of the ICP term alone from the joint estimate, in the ICP's own
  // information: b^T H^+ b (weak directions left out), per raw residual
  // variance, scaled to rgb_consistency_pixels pixels.
  const EigenAnalysis ea = analyseSystem(s.H_icp, config_.weak_eigenvalue_ratio);
  double q = 0.0;
  for (int i = ea.weak_count; i < 6; ++i) {
    const double proj = ea.eigenvectors.col(i).dot(s.b_icp);
    q += proj * proj / ea.eigenvalues(i);
  }
  const double area = static_cast<double>(s.stride) * s.stride;
  const double s2 = solve->sigma2_icp > 0.0 ? solve->sigma2_icp : 1e-6;
  const double chi2 = q / (area * s2) * config_.rgb_consistency_pixels / s.n_icp;
  solve->consistency_chi2 = chi2;
  if (chi2 > config_.rgb_consistency_chi2) solve->consistency_factor *= config_.rgb_consistency_chi2 / chi2;
}

cv::Mat photometricEdgeMask(const cv::Mat& depth, int band_px, double jump_ratio) {
  if (depth.type() != CV_32FC1) throw std::invalid_argument("photometricEdgeMask: depth must be CV_32FC1");
  const float ratio = static_cast<float>(jump_ratio);
  cv::Mat edge(depth.size(), CV_8UC1);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < depth.rows; ++y) {
    const float* z = depth.ptr<float>(y);
    const float* zd = depth.ptr<float>(y + 1 < depth.rows ? y + 1 : y);
    uint8_t* e = edge.ptr<uint8_t>(y);
    // Branch-free (vectorised; the file is built with -fno-trapping-math);
    // the last column compares with itself on the right.
    auto edgeAt = [&](int x, float zr) -> uint8_t {
      const float zc = z[x], zb = zd[x];
      const float lim = ratio * zc;
      const bool hole = !(zc > 0.0f) | !(zr > 0.0f) | !(zb > 0.0f);
      const bool jump = (std::fabs(zr - zc) > lim) | (std::fabs(zb - zc) > lim);
      return (hole | jump) ? 255 : 0;
    };
    const int last = depth.cols - 1;
#pragma omp simd
    for (int x = 0; x < last; ++x) e[x] = edgeAt(x, z[x + 1]);
    e[last] = edgeAt(last, z[last]);
  }
  cv::Mat grown, mask;
  const int b = std::max(0, band_px);
  cv::dilate(edge, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * b + 1, 2 * b + 1)));
  cv::bitwise_not(grown, mask);
  return mask;
}

std::vector<cv::Mat> DenseTracker::photometricMasks(const TrackingFrame& frame, int levels) const {
  std::vector<cv::Mat> masks(levels);
  if (config_.rgb_edge_band_px <= 0) return masks;
  for (int l = 0; l < levels; ++l) {
    masks[l] = photometricEdgeMask(frame.depth[l], std::max(1, config_.rgb_edge_band_px >> l),
                                   config_.rgb_edge_jump_ratio);
  }
  return masks;
}

DenseTracker::System DenseTracker::buildSystem(const TrackingFrame& frame,
                                               const PredictionLevel& ref, const cv::Mat& photo,
                                               const cv::Mat& mask, int level, const SE3& T_R_C,
                                               bool use_rgb, int stride, const Solve& solve) const {
  const cv::Mat& cur_v = frame.vertices[level];
  const cv::Mat& cur_n = frame.normals[level];
  const cv::Mat& cur_i = frame.intensity[level];
  const PinholeCamera& cam = ref.camera;
  const int rw = ref.vertices.cols, rh = ref.vertices.rows;
  const Eigen::Matrix3f R = T_R_C.rotation().cast<float>();
  const Eigen::Vector3f t = T_R_C.translation().cast<float>();
  const float fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const float cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);
  const float max_d2 = static_cast<float>(config_.max_icp_distance_m * config_.max_icp_distance_m);
  const float cos_max = static_cast<float>(std::cos(config_.max_normal_angle_deg * M_PI / 180.0));
  const bool huber = config_.robust_kernel == RobustKernel::kHuber;
  const float d_icp = static_cast<float>(config_.huber_icp_m);
  const float d_rgb = static_cast<float>(config_.huber_rgb);
  const float max_rgb = static_cast<float>(config_.max_rgb_residual);
  const float min_g2 = static_cast<float>(config_.min_rgb_gradient * config_.min_rgb_gradient);
  const float rgb_dz = static_cast<float>(config_.rgb_max_depth_diff_m);
  const bool noise_weighting = config_.icp_noise_weighting;
  const float noise_a = static_cast<float>(config_.depth_noise_a_m);
  const float noise_b = static_cast<float>(config_.depth_noise_b_per_m);
  const float sigma_1m = noise_a + noise_b * 0.36f;
  const float gain = static_cast<float>(solve.gain), bias = static_cast<float>(solve.bias);
  // rgb_gradient_scale is per pixel at the finest level: the reference's
  // pixels are (finest width / its width) of those.
  const float gscale = static_cast<float>(config_.rgb_gradient_scale *
                                          (static_cast<double>(frame.vertices[0].cols) / rw));
  const float gscale2 = gscale * gscale;
  const bool use_mask = !mask.empty();
  // A reference coarser than the frame's level (a prediction rendered at
  // half resolution): its surface interpolated at the warped point.
  const bool coarse_ref = rw < cur_v.cols;

  // Rows are summed in fixed blocks handed out dynamically (the valid pixels
  // are unevenly spread over the image: a static split leaves one thread
  // waiting), then the blocks are reduced in order: the result does not
  // depend on the number of threads or on which thread summed a block.
  const int rows = (cur_v.rows + stride - 1) / stride;
  constexpr int kBlockRows = 4;
  const int nblocks = (rows + kBlockRows - 1) / kBlockRows;
  std::vector<Accumulator> acc_icp(nblocks), acc_rgb(nblocks);
  std::vector<std::array<double, 5>> acc_aff(nblocks, std::array<double, 5>{});
#pragma omp parallel
  {
    TermBuffer ri(cur_v.cols), rr(cur_v.cols);
#pragma omp for schedule(dynamic, 1)
    for (int blk = 0; blk < nblocks; ++blk) {
      Accumulator& ai = acc_icp[blk];
      Accumulator& ar = acc_rgb[blk];
      std::array<double, 5>& aa = acc_aff[blk];
      const int yi_end = std::min(rows, (blk + 1) * kBlockRows);
      for (int yi = blk * kBlockRows; yi < yi_end; ++yi) {
        const int y = yi * stride;
        const cv::Vec3f* V = cur_v.ptr<cv::Vec3f>(y);
        const cv::Vec3f* N = cur_n.ptr<cv::Vec3f>(y);
        const float* I = cur_i.ptr<float>(y);
        const uint8_t* M = use_mask ? mask.ptr<uint8_t>(y) : nullptr;
        for (int x = 0; x < cur_v.cols; x += stride) {
          const cv::Vec3f& vc = V[x];
          if (!validVertex(vc)) continue;
          const Eigen::Vector3f p = R * Eigen::Vector3f(vc[0], vc[1], vc[2]) + t;
          if (p.z() <= 1e-3f) continue;
          const float iz = 1.0f / p.z();
          const float u = fx * p.x() * iz + cx, v = fy * p.y() * iz + cy;
          if (!(u > -0.5f && v > -0.5f && u < rw - 0.5f && v < rh - 0.5f)) continue;
          const int ui = static_cast<int>(u + 0.5f), vi = static_cast<int>(v + 0.5f);
          cv::Vec3f rv = ref.vertices.at<cv::Vec3f>(vi, ui);
          if (!validVertex(rv)) continue;
          cv::Vec3f rn = ref.normals.at<cv::Vec3f>(vi, ui);
          if (coarse_ref) interpolateReference(ref, u, v, noise_a, noise_b, &rv, &rn);
          // Point-to-plane ICP.
          const cv::Vec3f& nc = N[x];
          if (validVertex(nc)) {
            const Eigen::Vector3f n(rn[0], rn[1], rn[2]);
            const Eigen::Vector3f d = p - Eigen::Vector3f(rv[0], rv[1], rv[2]);
            const Eigen::Vector3f nc_r = R * Eigen::Vector3f(nc[0], nc[1], nc[2]);
            if (!std::isnan(rn[2]) && d.squaredNorm() <= max_d2 && n.dot(nc_r) >= cos_max) {
              float k = 1.0f;
              if (noise_weighting) {
                const float dz = vc[2] - 0.4f;
                k = sigma_1m / (noise_a + noise_b * dz * dz);
              }
              const float r = k * n.dot(d);
              const Eigen::Vector3f pxn = k * p.cross(n);
              const Eigen::Vector3f kn = k * n;
              const float J[6] = {kn.x(), kn.y(), kn.z(), pxn.x(), pxn.y(), pxn.z()};
              float w, rho;
              robust(huber, d_icp, r, &w, &rho);
              ri.push(J, r, w, rho, k * k);
            }
          }
          // Photometric term: bilinear predicted intensity at the warped pixel.
          if (!use_rgb || std::fabs(p.z() - rv[2]) > rgb_dz) continue;
          if (use_mask && M[x] == 0) continue;
          if (!(u >= 0.0f && v >= 0.0f)) continue;
          const int x0 = static_cast<int>(u), y0 = static_cast<int>(v);
          if (x0 + 1 >= rw || y0 + 1 >= rh) continue;
          // One record per footprint pixel: (intensity, gx, gy, footprint valid).
          const float* P0 = photo.ptr<float>(y0) + 4 * x0;
          if (P0[3] == 0.0f) continue;
          const float* P1 = photo.ptr<float>(y0 + 1) + 4 * x0;
          const float ax = u - x0, ay = v - y0;
          const float w00 = (1 - ax) * (1 - ay), w10 = ax * (1 - ay), w01 = (1 - ax) * ay,
                      w11 = ax * ay;
          const v4f bil = w00 * GF_LOAD4(P0) + w10 * GF_LOAD4(P0 + 4) + w01 * GF_LOAD4(P1) +
                          w11 * GF_LOAD4(P1 + 4);
          const float gx = bil[1], gy = bil[2];
          if (gx * gx + gy * gy < min_g2) continue;
          const float r = bil[0] - (gain * I[x] + bias);
          if (std::fabs(r) > max_rgb) continue;
          const float jx = gx * fx * iz, jy = gy * fy * iz;
          const Eigen::Vector3f JT(jx, jy, -(jx * p.x() + jy * p.y()) * iz);
          const Eigen::Vector3f Jw = p.cross(JT);
          const float J[6] = {JT.x(), JT.y(), JT.z(), Jw.x(), Jw.y(), Jw.z()};
          float w, rho;
          robust(huber, d_rgb, r, &w, &rho);
          if (gscale2 > 0.0f) {
            const float wg = gscale2 / (gscale2 + gx * gx + gy * gy);
            w *= wg;
            rho *= wg;
          }
          rr.push(J, r, w, rho);
          aa[0] += w;
          aa[1] += w * I[x];
          aa[2] += w * bil[0];
          aa[3] += w * I[x] * I[x];
          aa[4] += w * I[x] * bil[0];
        }
        ri.flushInto(&ai);
        rr.flushInto(&ar);
      }
    }
  }
  Accumulator icp, rgb;
  System s;
  for (int i = 0; i < nblocks; ++i) {
    icp.merge(acc_icp[i]);
    rgb.merge(acc_rgb[i]);
    s.aw += acc_aff[i][0];
    s.ai += acc_aff[i][1];
    s.ap += acc_aff[i][2];
    s.aii += acc_aff[i][3];
    s.aip += acc_aff[i][4];
  }
  // The noise scaling redistributes the ICP weight over depths; normalising
  // by the mean squared scale keeps the balance with the photometric term.
  // A subsampled level stands for stride^2 times as many pixels.
  const double area = static_cast<double>(stride) * stride;
  const double icp_scale = icp.k2 > 0.0 ? icp.n / icp.k2 : 1.0;
  icp.unpack(area * icp_scale, &s.H_icp, &s.b_icp);
  s.H = s.H_icp;
  s.b = s.b_icp;
  s.icp_scale = icp_scale;
  if (use_rgb) {
    s.rgb_weight = rgbWeight(solve);
    const double w_weak = config_.rgb_weak_direction_weight;
    if (w_weak > 0.0) {
      Matrix6d H_rgb = Matrix6d::Zero();
      Vector6d b_rgb = Vector6d::Zero();
      rgb.unpack(area, &H_rgb, &b_rgb);
      const EigenAnalysis ea = analyseSystem(s.H_icp, config_.weak_eigenvalue_ratio);
      Matrix6d P = Matrix6d::Zero();  // projector onto ICP's weak directions
      for (int i = 0; i < ea.weak_count && i < 6; ++i) P += ea.eigenvectors.col(i) * ea.eigenvectors.col(i).transpose();
      if (ea.weak_count >= 6) P.setIdentity();
      // w everywhere, raised to w_weak on the weak block: H_rgb' = w H_rgb +
      // (w_weak - w) P H_rgb P (b alike), which is W H_rgb for the block-
      // diagonal part (W = w on the constrained, w_weak on the weak directions)
      // and stays positive semi-definite when w_weak > w.
      const double extra = std::max(0.0, w_weak - s.rgb_weight);
      s.H += s.rgb_weight * H_rgb + extra * (P * H_rgb * P);
      s.b += s.rgb_weight * b_rgb + extra * (P * b_rgb);
    } else {
      rgb.unpack(area * s.rgb_weight, &s.H, &s.b);
    }
  }
  s.n_icp = icp.n;
  s.n_rgb = rgb.n;
  s.rho_icp = icp.rho;
  s.rho_rgb = rgb.rho;
  s.sq_icp = icp.sq;
  s.sq_rgb = rgb.sq;
  s.stride = stride;
  return s;
}

namespace {

// Why `reference` and `frame` cannot be tracked with `levels` levels ("" when
// they can).
std::string levelMismatch(const TrackingFrame& frame, const std::vector<PredictionLevel>& reference,
                          int levels) {
  if (static_cast<int>(reference.size()) < levels ||
      static_cast<int>(frame.vertices.size()) < levels) {
    return "reference has " + std::to_string(reference.size()) + " levels and frame " +
           std::to_string(frame.vertices.size()) + ", tracker needs " + std::to_string(levels);
  }
  for (int l = 0; l < levels; ++l) {
    // The reference level may be the frame's level or coarser by a power of
    // two (a prediction rendered at half resolution serves the finest level).
    const cv::Size rs = reference[l].vertices.size(), fs = frame.vertices[l].size();
    bool ok = rs == fs;
    for (int f = 2; !ok && f <= 8; f *= 2) ok = rs.width * f == fs.width && rs.height * f == fs.height;
    if (!ok || rs.area() == 0) {
      return "reference level " + std::to_string(l) + " is " + std::to_string(rs.width) + "x" +
             std::to_string(rs.height) + ", the frame's " + std::to_string(fs.width) + "x" +
             std::to_string(fs.height) + " (must be the same or coarser by 2, 4 or 8)";
    }
    if (reference[l].camera.width != rs.width || reference[l].camera.height != rs.height) {
      return "reference level " + std::to_string(l) + "'s camera is not its images' size";
    }
  }
  return "";
}

// The photometric records of each level (derived when the caller built the
// levels by hand). False, with the reason in *error, for a level they cannot
// be derived from.
bool photometricRecords(const std::vector<PredictionLevel>& reference, int levels,
                        std::vector<cv::Mat>* photo, std::string* error) {
  for (int l = 0; l < levels; ++l) {
    const cv::Mat& p = reference[l].photometric;
    if (p.type() == CV_32FC4 && p.size() == reference[l].vertices.size()) {
      (*photo)[l] = p;
      continue;
    }
    try {
      (*photo)[l] = packPhotometric(reference[l]);
    } catch (const std::invalid_argument& e) {
      *error = "reference level " + std::to_string(l) + ": " + e.what();
      return false;
    }
  }
  return true;
}

// The status and message of a finished run: degenerate (`solved` false), too
// few inliers, a step from the initial guess beyond the motion bounds (a
// correct estimate of a large motion that the guess predicted, frames dropped
// during a turn, is not a divergence), or ok.
void classifyResult(const DenseTrackerConfig& config, const SE3& T_R_C_guess, bool solved,
                    TrackingResult* result) {
  const TrackingHealth& h = result->health;
  std::ostringstream msg;
  const SE3 step = T_R_C_guess.inverse() * result->T_R_C;
  const double dt = step.translation().norm(), dr = step.angle();
  if (!solved) {
    result->status = TrackingStatus::kDegenerate;
    msg << "normal equations could not be solved at level 0 (" << h.icp_inliers << " ICP inliers, "
        << h.rgb_inliers << " photometric)";
  } else if (h.icp_inliers < config.min_inliers || h.icp_inlier_ratio < config.min_inlier_ratio) {
    result->status = TrackingStatus::kTooFewInliers;
    msg << h.icp_inliers << " ICP inliers (ratio " << h.icp_inlier_ratio << "), need "
        << config.min_inliers << " and ratio " << config.min_inlier_ratio;
  } else if (dt > config.max_motion_translation_m || dr > config.max_motion_rotation_rad) {
    result->status = TrackingStatus::kExcessiveMotion;
    msg << "step of " << dt << " m / " << dr << " rad from the initial guess exceeds "
        << config.max_motion_translation_m << " m / " << config.max_motion_rotation_rad << " rad";
  } else {
    result->status = TrackingStatus::kOk;
    msg << "ok";
  }
  result->message = msg.str();
}

}  // namespace

TrackingResult DenseTracker::track(const TrackingFrame& frame,
                                   const std::vector<PredictionLevel>& reference, const SE3& T_W_R,
                                   const SE3& T_W_C_guess, TrackingHook* hook) const {
  TrackingResult result;
  result.T_W_C = T_W_C_guess;
  result.T_R_C = T_W_R.inverse() * T_W_C_guess;
  const SE3 T_R_C_guess = result.T_R_C;
  const int levels = config_.num_levels;
  result.message = levelMismatch(frame, reference, levels);
  if (!result.message.empty()) {
    result.status = TrackingStatus::kNoPrediction;
    return result;
  }
  const bool use_rgb = config_.w_rgb > 0.0;
  std::vector<cv::Mat> photo(levels);
  if (use_rgb && !photometricRecords(reference, levels, &photo, &result.message)) {
    result.status = TrackingStatus::kNoPrediction;
    return result;
  }
  Solve solve;
  solve.T_R_C = result.T_R_C;
  solve.info.T_W_R = T_W_R;
  solve.info.T_R_C_initial = solve.T_R_C;
  const std::vector<cv::Mat> masks = use_rgb ? photometricMasks(frame, levels) : std::vector<cv::Mat>(levels);
  for (int level = levels - 1; level >= 0; --level) {
    const auto start = std::chrono::steady_clock::now();
    solveLevel(frame, reference[level], photo[level], masks[level], level, use_rgb, hook, &solve,
               &result.health);
    result.health.level_ms[level] =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  solve.T_R_C.normalize();
  result.T_R_C = solve.T_R_C;
  result.T_W_C = T_W_R * solve.T_R_C;
  result.health.total_iterations = solve.global_it;
  if (solve.have_last) finalHealth(frame, solve.last, &result.health);
  result.health.rgb_gain = solve.gain;
  result.health.rgb_bias = solve.bias;
  result.health.rgb_consistency_chi2 = solve.consistency_chi2;
  result.health.rgb_consistency_factor = solve.consistency_factor;
  classifyResult(config_, T_R_C_guess, !solve.degenerate && solve.have_last, &result);
  return result;
}

void DenseTracker::solveLevel(const TrackingFrame& frame, const PredictionLevel& ref,
                              const cv::Mat& photo, const cv::Mat& mask, int level, bool use_rgb,
                              TrackingHook* hook, Solve* solve, TrackingHealth* health) const {
  const int max_it = config_.iterations_per_level[level];
  SE3& T_R_C = solve->T_R_C;
  TrackingIteration& info = solve->info;
  int it = 0;
  health->converged = false;
  // Level 0 with a stride: the last iteration (the max_it-th, or the one
  // after a strided step met the convergence test) is at full resolution
  // when level0_final_full is set.
  const bool strided = level == 0 && config_.level0_stride > 1;
  const bool final_full = strided && config_.level0_final_full;
  bool final_pass = false;
  System level_last;
  bool have_level_last = false;
  for (; it < max_it; ++it) {
    if (final_full && it == max_it - 1) final_pass = true;
    const int stride = strided && !final_pass ? config_.level0_stride
                       : level == 1           ? config_.level1_stride
                                              : 1;
    System s = buildSystem(frame, ref, photo, mask, level, T_R_C, use_rgb, stride, *solve);
    if (use_rgb) updatePhotometricState(s, solve);
    level_last = s;
    have_level_last = true;
    if (level == 0) {
      solve->last = s;
      solve->have_last = true;
    }
    if (s.n_icp + s.n_rgb < 6) {
      solve->degenerate = level == 0;
      break;
    }
    info.level = level;
    info.iteration = it;
    info.global_iteration = solve->global_it;
    info.stride = stride;
    info.icp_inliers = s.n_icp;
    info.rgb_inliers = s.n_rgb;
    info.error = (s.rho_icp + s.rgb_weight * s.rho_rgb) / (s.n_icp + s.n_rgb);
    info.H = s.H;
    info.b = s.b;
    info.xi.setZero();
    Matrix6d H = s.H;
    Vector6d b = s.b;
    if (hook) hook->augmentSystem(info, T_R_C, &H, &b);
    const Eigen::LDLT<Matrix6d> ldlt(H);
    Vector6d xi = ldlt.solve(b);
    if (ldlt.info() != Eigen::Success || !xi.allFinite()) {
      solve->degenerate = level == 0;
      break;
    }
    T_R_C = SE3::exp(xi) * T_R_C;
    info.xi = xi;
    if (hook) T_R_C = hook->afterUpdate(info, T_R_C);
    ++solve->global_it;
    const double scale = std::pow(config_.convergence_level_scale, level);
    const bool small_step = xi.head<3>().norm() < scale * config_.convergence_translation_m &&
                            xi.tail<3>().norm() < scale * config_.convergence_rotation_rad;
    if (final_pass) {
      ++it;
      health->converged = small_step;
      break;
    }
    if (small_step) {
      if (final_full) {
        final_pass = true;  // one more iteration, at full resolution
        continue;
      }
      ++it;
      health->converged = true;
      break;
    }
  }
  health->iterations[level] = it;
  // Levels above the finest: how far the photometric term pulled the
  // estimate from the geometry sets its weight on the finer levels.
  if (use_rgb && level > 0 && have_level_last) checkConsistency(level_last, solve);
}

void DenseTracker::finalHealth(const TrackingFrame& frame, const System& last,
                               TrackingHealth* health) const {
  TrackingHealth& h = *health;
  h.icp_inliers = last.n_icp;
  h.rgb_inliers = last.n_rgb;
  const int evaluated = evaluatedValidPixels(frame, last.stride);
  h.icp_inlier_ratio = evaluated > 0 ? double(last.n_icp) / evaluated : 0.0;
  h.icp_rmse_m = last.n_icp > 0 ? std::sqrt(last.sq_icp / last.n_icp) : 0.0;
  h.rgb_rmse = last.n_rgb > 0 ? std::sqrt(last.sq_rgb / last.n_rgb) : 0.0;
  const int n = last.n_icp + last.n_rgb;
  h.final_error = n > 0 ? (last.rho_icp + last.rgb_weight * last.rho_rgb) / n : 0.0;
  h.rgb_weight = last.rgb_weight;
  const EigenAnalysis ea = analyseSystem(last.H, config_.weak_eigenvalue_ratio);
  h.eigenvalues = ea.eigenvalues;
  h.eigenvectors = ea.eigenvectors;
  h.min_eigenvalue = h.eigenvalues(0);
  const double max_ev = h.eigenvalues(5);
  h.condition_number = h.min_eigenvalue > 0.0 ? max_ev / h.min_eigenvalue
                                              : std::numeric_limits<double>::infinity();
  for (int i = 0; i < ea.weak_count; ++i) {
    const Vector6d dir = h.eigenvectors.col(i);
    h.weak_directions.push_back(dir);
    for (int a = 0; a < 6; ++a) {
      if (std::fabs(dir(a)) > 0.5) h.weak_axes_mask |= 1 << a;
    }
  }
}

}  // namespace groundfusion
