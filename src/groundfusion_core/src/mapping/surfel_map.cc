#include "groundfusion_core/mapping/surfel_map.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <stdexcept>

namespace groundfusion {
namespace {

// Round to nearest (faster than std::lround; |x| far below the int range).
inline int fastRound(float x) {
  const float y = x + 0.5f;
  const int i = static_cast<int>(y);
  return i - (y < static_cast<float>(i));  // floor(y) without a libm call
}

constexpr int32_t kNoSurfel = -1;
constexpr int32_t kSkip = -2;
constexpr int32_t kCovered = -3;

template <typename T>
void compactVector(std::vector<T>& v, const std::vector<uint8_t>& keep) {
  size_t j = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    if (keep[i]) v[j++] = v[i];
  }
  v.resize(j);
}

template <typename T>
void eraseFrontVector(std::vector<T>& v, size_t n) {
  v.erase(v.begin(), v.begin() + std::min(n, v.size()));
}

template <typename T>
size_t capacityBytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

}  // namespace

void SurfelMapConfig::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("SurfelMapConfig: " + what);
  };
  if (max_surfels < 1) fail("max_surfels must be >= 1");
  if (!(confidence_stable > 0.0f)) fail("confidence_stable must be > 0");
  if (unstable_timeout_frames < 1) fail("unstable_timeout_frames must be >= 1");
  if (active_window_frames < 1) fail("active_window_frames must be >= 1");
  if (!(min_depth_m >= 0.0f) || !(max_depth_m > min_depth_m)) {
    fail("need 0 <= min_depth_m < max_depth_m");
  }
  if (!(weight_sigma > 0.0f)) fail("weight_sigma must be > 0");
  if (!(radius_scale > 0.0f)) fail("radius_scale must be > 0");
  if (!(max_radius_m > 0.0f)) fail("max_radius_m must be > 0");
  if (!(min_view_cosine > 0.0f && min_view_cosine <= 1.0f)) fail("min_view_cosine must be in (0, 1]");
  if (!(depth_noise_a_m > 0.0f) || !(depth_noise_b_per_m >= 0.0f)) {
    fail("depth_noise_a_m must be > 0 and depth_noise_b_per_m >= 0");
  }
  if (!(association_sigmas > 0.0f)) fail("association_sigmas must be > 0");
  if (!(association_min_distance_m >= 0.0f)) fail("association_min_distance_m must be >= 0");
  if (!(association_max_angle_deg > 0.0f && association_max_angle_deg <= 180.0f)) {
    fail("association_max_angle_deg must be in (0, 180]");
  }
  if (!(max_fuse_radius_ratio >= 1.0f)) fail("max_fuse_radius_ratio must be >= 1");
  if (!(free_space_sigmas > 0.0f)) fail("free_space_sigmas must be > 0");
  if (!(free_space_min_margin_m >= 0.0f)) fail("free_space_min_margin_m must be >= 0");
  if (!(free_space_penalty >= 0.0f)) fail("free_space_penalty must be >= 0");
  if (max_splat_half_px < 0 || max_splat_half_px > 8) fail("max_splat_half_px must be in [0, 8]");
}

void SurfelArray::resize(size_t n) {
  for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &red, &green, &blue, &radius_m, &confidence}) {
    v->resize(n);
  }
  first_seen_s.resize(n);
  last_seen_s.resize(n);
  first_frame.resize(n);
  last_frame.resize(n);
  anchor_frame.resize(n);
}

void SurfelArray::compact(const std::vector<uint8_t>& keep) {
  for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &red, &green, &blue, &radius_m, &confidence}) {
    compactVector(*v, keep);
  }
  compactVector(first_seen_s, keep);
  compactVector(last_seen_s, keep);
  compactVector(first_frame, keep);
  compactVector(last_frame, keep);
  compactVector(anchor_frame, keep);
}

void SurfelArray::append(const SurfelArray& o, size_t i) {
  px.push_back(o.px[i]);
  py.push_back(o.py[i]);
  pz.push_back(o.pz[i]);
  nx.push_back(o.nx[i]);
  ny.push_back(o.ny[i]);
  nz.push_back(o.nz[i]);
  red.push_back(o.red[i]);
  green.push_back(o.green[i]);
  blue.push_back(o.blue[i]);
  radius_m.push_back(o.radius_m[i]);
  confidence.push_back(o.confidence[i]);
  first_seen_s.push_back(o.first_seen_s[i]);
  last_seen_s.push_back(o.last_seen_s[i]);
  first_frame.push_back(o.first_frame[i]);
  last_frame.push_back(o.last_frame[i]);
  anchor_frame.push_back(o.anchor_frame[i]);
}

void SurfelArray::eraseFront(size_t n) {
  for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &red, &green, &blue, &radius_m, &confidence}) {
    eraseFrontVector(*v, n);
  }
  eraseFrontVector(first_seen_s, n);
  eraseFrontVector(last_seen_s, n);
  eraseFrontVector(first_frame, n);
  eraseFrontVector(last_frame, n);
  eraseFrontVector(anchor_frame, n);
}

size_t SurfelArray::bytesUsed() const {
  size_t b = 0;
  for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &red, &green, &blue, &radius_m, &confidence}) {
    b += capacityBytes(*v);
  }
  return b + capacityBytes(first_seen_s) + capacityBytes(last_seen_s) +
         capacityBytes(first_frame) + capacityBytes(last_frame) + capacityBytes(anchor_frame);
}

SurfelMap::SurfelMap(const SurfelMapConfig& config) : config_(config) { config_.validate(); }

void SurfelMap::clear() {
  active_.clear();
  inactive_.clear();
  frame_poses_.clear();
  claims_.clear();
  ++generation_;
  last_frame_index_ = -1;
}

SurfelMapStats SurfelMap::stats() const {
  SurfelMapStats s;
  s.active = active_.size();
  s.inactive = inactive_.size();
  for (size_t i = 0; i < active_.size(); ++i) {
    if (active_.confidence[i] >= config_.confidence_stable) ++s.stable_active;
  }
  s.memory_bytes = active_.bytesUsed() + inactive_.bytesUsed() +
                   claims_.capacity() * sizeof(uint64_t) +
                   frame_poses_.size() * (sizeof(SE3) + sizeof(int) + 32);
  s.max_surfels = static_cast<size_t>(config_.max_surfels);
  return s;
}

FusionStats SurfelMap::fuse(const cv::Mat& vertices, const cv::Mat& normals, const cv::Mat& rgb,
                            const PinholeCamera& camera, const SE3& T_W_C, double timestamp_s,
                            int frame_index, const ModelPrediction* association) {
  if (vertices.type() != CV_32FC3 || normals.type() != CV_32FC3 || rgb.type() != CV_8UC3) {
    throw std::invalid_argument(
        "SurfelMap::fuse: vertices and normals must be CV_32FC3 and rgb CV_8UC3");
  }
  if (vertices.size() != normals.size() || vertices.size() != rgb.size() ||
      vertices.cols != camera.width || vertices.rows != camera.height) {
    throw std::invalid_argument("SurfelMap::fuse: vertices, normals, rgb and camera sizes differ");
  }
  if (frame_index <= last_frame_index_) {
    throw std::invalid_argument("SurfelMap::fuse: frame index " + std::to_string(frame_index) +
                                " is not after the last fused frame " +
                                std::to_string(last_frame_index_));
  }
  FusionStats stats;
  const int w = vertices.cols, h = vertices.rows;
  const int npix = w * h;
  const bool assoc_ok = association != nullptr && !association->index.empty() &&
                        association->map_generation == generation_ &&
                        association->index.type() == CV_32SC1;
  stats.associated = assoc_ok;
  const SE3 T_R_C = assoc_ok ? association->T_W_C.inverse() * T_W_C : SE3();
  const PinholeCamera rcam = assoc_ok ? association->camera : camera;
  const Eigen::Matrix3f Rwc = T_W_C.rotation().cast<float>();
  const Eigen::Vector3f twc = T_W_C.translation().cast<float>();
  const Eigen::Matrix3f Rrc = T_R_C.rotation().cast<float>();
  const Eigen::Vector3f trc = T_R_C.translation().cast<float>();
  const float cos_gate_rad = config_.association_max_angle_deg * float(M_PI) / 180.0f;
  // The widened gate min(1.4, gate + atan(x)) reaches its cap 1.4 rad from
  // x >= tan(1.4 - gate) (x >= 0 always; a gate above 1.4 is always capped).
  const float cos_gate = std::cos(cos_gate_rad), sin_gate = std::sin(cos_gate_rad);
  const float cos_clamp = std::cos(1.4f);
  const float x_clamp = cos_gate_rad < 1.4f ? std::tan(1.4f - cos_gate_rad) : 0.0f;
  const float inv_norm = 1.0f / std::sqrt(float(camera.cx * camera.cx + camera.cy * camera.cy));
  const float inv_2s2 = 1.0f / (2.0f * config_.weight_sigma * config_.weight_sigma);
  const float f_mean = 0.5f * float(std::fabs(camera.fx) + std::fabs(camera.fy));

  // Radial measurement weights exp(-gamma^2 / 2 sigma^2), gamma the distance
  // from the principal point normalised by its distance to the corner.
  const PinholeCamera& lc = weight_lut_camera_;
  if (weight_lut_.size() != static_cast<size_t>(npix) || lc.width != camera.width ||
      lc.height != camera.height || lc.cx != camera.cx || lc.cy != camera.cy) {
    weight_lut_.resize(npix);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const float du = float(x - camera.cx), dv = float(y - camera.cy);
        const float gamma2 = (du * du + dv * dv) * inv_norm * inv_norm;
        weight_lut_[y * w + x] = std::exp(-gamma2 * inv_2s2);
      }
    }
    weight_lut_camera_ = camera;
  }

  // Pass 1: per-pixel measurement and association.
  std::vector<int32_t> assoc(npix, kSkip);
  std::vector<float> meas(static_cast<size_t>(npix) * 8);  // p(3) n(3) weight radius
  std::vector<float> depth_of(npix, 0.0f);                 // camera z of the measurement
  if (claims_.size() < active_.size()) claims_.resize(active_.size(), ~uint64_t(0));
  const int rw = rcam.width, rh = rcam.height;
  std::vector<int32_t> ref_px(npix, -1);
  std::vector<float> best_score(npix, 0.0f);
  const size_t n_active = active_.size();
  // Best surfel for pixel `pix` among the index map's 3x3 neighbourhood of
  // (ur, vr): compatible normal, within the noise along the normal, and
  // nearest to the pixel's ray; surfels with taken[s] set are skipped.
  auto search = [&](int pix, int ur, int vr, const uint8_t* taken, float* score_out) {
    const float* m = &meas[static_cast<size_t>(pix) * 8];
    const Eigen::Vector3f pw(m[0], m[1], m[2]), nw(m[3], m[4], m[5]);
    const float radius = m[7];
    const float zm = depth_of[pix];
    const float max_dn = std::max(config_.association_min_distance_m,
                                  config_.association_sigmas * depthSigma(zm));
    // Normals of far, noisy depth are noisy: widen the angle gate by the
    // angle of the depth noise over a 4-pixel baseline.
    // cos(min(1.4, gate + atan(x))) without libm calls:
    // cos(gate + atan(x)) = (cos(gate) - x sin(gate)) / sqrt(1 + x^2).
    const float xg = depthSigma(zm) * f_mean / (4.0f * zm);
    const float cos_assoc =
        xg >= x_clamp ? cos_clamp : (cos_gate - xg * sin_gate) / std::sqrt(1.0f + xg * xg);
    float best_score_local = std::numeric_limits<float>::max();
    int32_t best = kNoSurfel;
    for (int yy = vr - 1; yy <= vr + 1; ++yy) {
      if (yy < 0 || yy >= rh) continue;
      const int32_t* idx = association->index.ptr<int32_t>(yy);
      for (int xx = ur - 1; xx <= ur + 1; ++xx) {
        if (xx < 0 || xx >= rw) continue;
        const int32_t s = idx[xx];
        if (s < 0 || s >= static_cast<int32_t>(n_active)) continue;
        if (taken && taken[s]) continue;
        const Eigen::Vector3f ps(active_.px[s], active_.py[s], active_.pz[s]);
        const Eigen::Vector3f ns(active_.nx[s], active_.ny[s], active_.nz[s]);
        if (ns.dot(nw) < cos_assoc) continue;
        const Eigen::Vector3f d = pw - ps;
        const float dn = ns.dot(d);
        if (std::fabs(dn) > max_dn) continue;
        const float lat2 = d.squaredNorm() - dn * dn;
        const float rs = std::max(active_.radius_m[s], radius);
        if (lat2 > 4.0f * rs * rs) continue;
        // Lateral distance to the ray only: ranking by the distance along
        // the normal would let noisy surfels attract like-signed noise.
        const float score = lat2 / (rs * rs);
        if (score < best_score_local) {
          best_score_local = score;
          best = s;
        }
      }
    }
    *score_out = best_score_local;
    return best;
  };
  // Claims surfel s for pixel pix: the lowest (score, pixel) wins, whatever
  // the thread order.
  auto claim = [&](int pix, int32_t s, float score) {
    const uint32_t qscore = static_cast<uint32_t>(std::min(score, 1e4f) * 1e5f);
    const uint64_t key = (static_cast<uint64_t>(qscore) << 32) | static_cast<uint32_t>(pix);
    uint64_t* slot = &claims_[s];
    uint64_t cur = __atomic_load_n(slot, __ATOMIC_RELAXED);
    while (key < cur && !__atomic_compare_exchange_n(slot, &cur, key, true, __ATOMIC_RELAXED,
                                                     __ATOMIC_RELAXED)) {
    }
  };
  int measurements = 0;
#pragma omp parallel for schedule(static) reduction(+ : measurements)
  for (int y = 0; y < h; ++y) {
    const cv::Vec3f* V = vertices.ptr<cv::Vec3f>(y);
    const cv::Vec3f* N = normals.ptr<cv::Vec3f>(y);
    for (int x = 0; x < w; ++x) {
      const int pix = y * w + x;
      const cv::Vec3f& vc = V[x];
      const cv::Vec3f& nc = N[x];
      if (std::isnan(vc[2]) || std::isnan(nc[2])) continue;
      const float z = vc[2];
      if (z < config_.min_depth_m || z > config_.max_depth_m) continue;
      const Eigen::Vector3f v(vc[0], vc[1], vc[2]);
      const Eigen::Vector3f n(nc[0], nc[1], nc[2]);
      const float view_cos = std::fabs(n.dot(v)) / v.norm();
      if (view_cos < config_.min_view_cosine) continue;
      const float weight = weight_lut_[pix];
      const float radius =
          std::min(config_.max_radius_m, config_.radius_scale * z / f_mean / view_cos);
      const Eigen::Vector3f pw = Rwc * v + twc;
      const Eigen::Vector3f nw = Rwc * n;
      float* m = &meas[static_cast<size_t>(pix) * 8];
      m[0] = pw.x(); m[1] = pw.y(); m[2] = pw.z();
      m[3] = nw.x(); m[4] = nw.y(); m[5] = nw.z();
      m[6] = weight; m[7] = radius;
      depth_of[pix] = z;
      ++measurements;
      assoc[pix] = kNoSurfel;
      if (!assoc_ok) continue;
      const Eigen::Vector3f pr = Rrc * v + trc;
      if (pr.z() <= 1e-3f) continue;
      const int ur = static_cast<int>(fastRound(rcam.fx * pr.x() / pr.z() + rcam.cx));
      const int vr = static_cast<int>(fastRound(rcam.fy * pr.y() / pr.z() + rcam.cy));
      if (ur < 0 || vr < 0 || ur >= rw || vr >= rh) continue;
      ref_px[pix] = static_cast<int32_t>(vr * rw + ur);
      const int32_t best = search(pix, ur, vr, nullptr, &best_score[pix]);
      if (best < 0) continue;
      assoc[pix] = best;
      claim(pix, best, best_score[pix]);
    }
  }
  stats.measurements = measurements;

  // Resolve round 1, then let its losers claim untaken neighbours (round 2),
  // so that most measurements are fused even where surfels and pixels do not
  // pair up one-to-one.
  if (assoc_ok) {
    std::vector<uint8_t> taken(active_.size(), 0);
#pragma omp parallel for schedule(static)
    for (int pix = 0; pix < npix; ++pix) {
      const int32_t s = assoc[pix];
      if (s < 0) continue;
      if (static_cast<uint32_t>(claims_[s] & 0xffffffffu) == static_cast<uint32_t>(pix)) {
        taken[s] = 1;
      } else {
        assoc[pix] = kCovered;
      }
    }
#pragma omp parallel for schedule(static)
    for (int pix = 0; pix < npix; ++pix) {
      if (assoc[pix] != kCovered) continue;
      const int ur = ref_px[pix] % rw, vr = ref_px[pix] / rw;
      const int32_t best = search(pix, ur, vr, taken.data(), &best_score[pix]);
      if (best < 0) continue;
      ref_px[pix] = -1 - best;  // remember the round-2 candidate
      claim(pix, best, best_score[pix]);
    }
#pragma omp parallel for schedule(static)
    for (int pix = 0; pix < npix; ++pix) {
      if (assoc[pix] != kCovered || ref_px[pix] >= 0) continue;
      const int32_t s = -1 - ref_px[pix];
      if (static_cast<uint32_t>(claims_[s] & 0xffffffffu) == static_cast<uint32_t>(pix)) {
        assoc[pix] = s;
      }
    }
  }


  // Pass 2: fuse the winners (each surfel is written by exactly one pixel).
  const cv::Mat rgb_c = rgb.isContinuous() ? rgb : rgb.clone();
  const uint8_t* colour = rgb_c.ptr<uint8_t>(0);
  const float ratio = config_.max_fuse_radius_ratio;
  int fused = 0, covered = 0;
#pragma omp parallel for schedule(static) reduction(+ : fused, covered)
  for (int pix = 0; pix < npix; ++pix) {
    const int32_t s = assoc[pix];
    if (s == kCovered) ++covered;
    if (s < 0) continue;
    const float* m = &meas[static_cast<size_t>(pix) * 8];
    const float c = active_.confidence[s], a = m[6];
    if (m[7] <= ratio * active_.radius_m[s]) {
      const float inv = 1.0f / (c + a);
      active_.px[s] = (c * active_.px[s] + a * m[0]) * inv;
      active_.py[s] = (c * active_.py[s] + a * m[1]) * inv;
      active_.pz[s] = (c * active_.pz[s] + a * m[2]) * inv;
      float nx = c * active_.nx[s] + a * m[3], ny = c * active_.ny[s] + a * m[4],
            nz = c * active_.nz[s] + a * m[5];
      const float len = std::sqrt(nx * nx + ny * ny + nz * nz);
      if (len > 1e-6f) {
        active_.nx[s] = nx / len;
        active_.ny[s] = ny / len;
        active_.nz[s] = nz / len;
      }
      const uint8_t* col = colour + static_cast<size_t>(pix) * 3;
      active_.red[s] = (c * active_.red[s] + a * col[0]) * inv;
      active_.green[s] = (c * active_.green[s] + a * col[1]) * inv;
      active_.blue[s] = (c * active_.blue[s] + a * col[2]) * inv;
      active_.radius_m[s] = (c * active_.radius_m[s] + a * m[7]) * inv;
    }
    active_.confidence[s] = c + a;
    active_.last_seen_s[s] = timestamp_s;
    active_.last_frame[s] = frame_index;
    ++fused;
  }
  stats.fused = fused;
  stats.covered = covered;
  // Reset the claims of this frame.
#pragma omp parallel for schedule(static)
  for (int pix = 0; pix < npix; ++pix) {
    const int32_t s = assoc[pix];
    if (s >= 0) claims_[s] = ~uint64_t(0);
  }

  // Pass 3: new surfels for unmatched pixels, in pixel order.
  std::vector<int32_t> row_count(h + 1, 0);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    int n = 0;
    for (int x = 0; x < w; ++x) n += assoc[y * w + x] == kNoSurfel;
    row_count[y + 1] = n;
  }
  for (int y = 0; y < h; ++y) row_count[y + 1] += row_count[y];
  int wanted = row_count[h];
  const size_t cap = static_cast<size_t>(config_.max_surfels);
  size_t total = active_.size() + inactive_.size();
  if (total + wanted > cap && inactive_.size() > 0) {
    // Inactive storage is in the order surfels left the window: drop the oldest.
    const size_t drop = std::min(inactive_.size(), total + wanted - cap);
    inactive_.eraseFront(drop);
    stats.dropped_inactive = static_cast<int>(drop);
    total -= drop;
  }
  const int allowed = static_cast<int>(std::min<size_t>(wanted, cap > total ? cap - total : 0));
  stats.refused = wanted - allowed;
  stats.created = allowed;
  const size_t base = active_.size();
  active_.resize(base + allowed);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    int k = row_count[y];
    for (int x = 0; x < w && k < allowed; ++x) {
      const int pix = y * w + x;
      if (assoc[pix] != kNoSurfel) continue;
      const size_t s = base + k++;
      const float* m = &meas[static_cast<size_t>(pix) * 8];
      const uint8_t* col = colour + static_cast<size_t>(pix) * 3;
      active_.px[s] = m[0];
      active_.py[s] = m[1];
      active_.pz[s] = m[2];
      active_.nx[s] = m[3];
      active_.ny[s] = m[4];
      active_.nz[s] = m[5];
      active_.red[s] = col[0];
      active_.green[s] = col[1];
      active_.blue[s] = col[2];
      active_.radius_m[s] = m[7];
      active_.confidence[s] = m[6];
      active_.first_seen_s[s] = timestamp_s;
      active_.last_seen_s[s] = timestamp_s;
      active_.first_frame[s] = frame_index;
      active_.last_frame[s] = frame_index;
      active_.anchor_frame[s] = frame_index;
    }
  }
  claims_.resize(active_.size(), ~uint64_t(0));
  frame_poses_[frame_index] = T_W_C;
  last_frame_index_ = frame_index;
  maintain(vertices, camera, T_W_C, frame_index, &stats);
  ++generation_;
  return stats;
}

void SurfelMap::maintain(const cv::Mat& vertices, const PinholeCamera& camera, const SE3& T_W_C,
                         int frame_index, FusionStats* stats) {
  enum : uint8_t { kKeep = 1, kOutlier = 0, kFreeSpace = 2, kInactive = 3 };
  const size_t n = active_.size();
  std::vector<uint8_t> action(n, kKeep);
  const SE3 T_C_W = T_W_C.inverse();
  const Eigen::Matrix3f R = T_C_W.rotation().cast<float>();
  const Eigen::Vector3f t = T_C_W.translation().cast<float>();
  const int w = vertices.cols, h = vertices.rows;
  const float fx = float(camera.fx), fy = float(camera.fy), cx = float(camera.cx),
              cy = float(camera.cy);
  int outliers = 0, free_space = 0, inactive = 0;
#pragma omp parallel for schedule(static) reduction(+ : outliers, free_space, inactive)
  for (size_t i = 0; i < n; ++i) {
    const bool stable = active_.confidence[i] >= config_.confidence_stable;
    if (!stable && frame_index - active_.first_frame[i] > config_.unstable_timeout_frames) {
      action[i] = kOutlier;
      ++outliers;
      continue;
    }
    if (frame_index - active_.last_frame[i] > config_.active_window_frames) {
      action[i] = kInactive;
      ++inactive;
      continue;
    }
    if (active_.last_frame[i] == frame_index) continue;  // just fused or created
    const Eigen::Vector3f p = R * Eigen::Vector3f(active_.px[i], active_.py[i], active_.pz[i]) + t;
    if (p.z() < config_.min_depth_m) continue;
    const int u = static_cast<int>(fastRound(fx * p.x() / p.z() + cx));
    const int v = static_cast<int>(fastRound(fy * p.y() / p.z() + cy));
    if (u < 1 || v < 1 || u >= w - 1 || v >= h - 1) continue;
    // Seen through: the measured surface around the pixel lies clearly behind it.
    float dmin = std::numeric_limits<float>::max();
    bool all_valid = true;
    for (int dy = -1; dy <= 1 && all_valid; ++dy) {
      const cv::Vec3f* row = vertices.ptr<cv::Vec3f>(v + dy);
      for (int dx = -1; dx <= 1; ++dx) {
        const float z = row[u + dx][2];
        if (std::isnan(z)) {
          all_valid = false;
          break;
        }
        dmin = std::min(dmin, z);
      }
    }
    if (!all_valid) continue;
    const float margin =
        std::max(config_.free_space_min_margin_m, config_.free_space_sigmas * depthSigma(dmin));
    if (p.z() < dmin - margin) {
      if (!stable) {
        action[i] = kFreeSpace;
        ++free_space;
      } else {
        active_.confidence[i] -= config_.free_space_penalty;
        if (active_.confidence[i] <= 0.0f) {
          action[i] = kFreeSpace;
          ++free_space;
        }
      }
    }
  }
  stats->removed_outliers = outliers;
  stats->removed_free_space = free_space;
  stats->moved_inactive = inactive;
  if (outliers + free_space + inactive == 0) return;
  for (size_t i = 0; i < n; ++i) {
    if (action[i] == kInactive) inactive_.append(active_, i);
  }
  std::vector<uint8_t> keep(n);
  for (size_t i = 0; i < n; ++i) keep[i] = action[i] == kKeep;
  active_.compact(keep);
  claims_.assign(active_.size(), ~uint64_t(0));
}

void SurfelMap::correctPoses(const std::map<int, SE3>& corrected_T_W_C) {
  if (corrected_T_W_C.empty()) return;
  std::map<int, SE3> delta;
  for (const auto& kv : corrected_T_W_C) {
    auto it = frame_poses_.find(kv.first);
    if (it == frame_poses_.end()) continue;
    delta[kv.first] = kv.second * it->second.inverse();
    it->second = kv.second;
  }
  if (delta.empty()) return;
  const int lo = delta.begin()->first, hi = delta.rbegin()->first;
  std::vector<Eigen::Matrix3f> Rs(hi - lo + 1, Eigen::Matrix3f::Identity());
  std::vector<Eigen::Vector3f> ts(hi - lo + 1, Eigen::Vector3f::Zero());
  std::vector<uint8_t> has(hi - lo + 1, 0);
  for (const auto& kv : delta) {
    Rs[kv.first - lo] = kv.second.rotation().cast<float>();
    ts[kv.first - lo] = kv.second.translation().cast<float>();
    has[kv.first - lo] = 1;
  }
  for (SurfelArray* a : {&active_, &inactive_}) {
    const size_t n = a->size();
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; ++i) {
      const int f = a->anchor_frame[i];
      if (f < lo || f > hi || !has[f - lo]) continue;
      const Eigen::Matrix3f& R = Rs[f - lo];
      const Eigen::Vector3f p = R * Eigen::Vector3f(a->px[i], a->py[i], a->pz[i]) + ts[f - lo];
      const Eigen::Vector3f nn = R * Eigen::Vector3f(a->nx[i], a->ny[i], a->nz[i]);
      a->px[i] = p.x(); a->py[i] = p.y(); a->pz[i] = p.z();
      a->nx[i] = nn.x(); a->ny[i] = nn.y(); a->nz[i] = nn.z();
    }
  }
  ++generation_;
}

void SurfelMap::exportPly(const std::string& path, bool stable_only) const {
  struct Vertex {
    float x, y, z, nx, ny, nz;
    uint8_t r, g, b;
    float radius, confidence;
  } __attribute__((packed));
  std::vector<Vertex> out;
  out.reserve(active_.size() + inactive_.size());
  for (const SurfelArray* a : {&active_, &inactive_}) {
    for (size_t i = 0; i < a->size(); ++i) {
      if (stable_only && a->confidence[i] < config_.confidence_stable) continue;
      auto q = [](float c) { return static_cast<uint8_t>(fastRound(std::clamp(c, 0.0f, 255.0f))); };
      out.push_back({a->px[i], a->py[i], a->pz[i], a->nx[i], a->ny[i], a->nz[i], q(a->red[i]),
                     q(a->green[i]), q(a->blue[i]), a->radius_m[i], a->confidence[i]});
    }
  }
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw std::runtime_error(path + ": cannot open for writing");
    f << "ply\nformat binary_little_endian 1.0\ncomment groundfusion surfel map\n"
      << "element vertex " << out.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property float nx\nproperty float ny\nproperty float nz\n"
      << "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      << "property float radius\nproperty float confidence\nend_header\n";
    f.write(reinterpret_cast<const char*>(out.data()),
            static_cast<std::streamsize>(out.size() * sizeof(Vertex)));
    if (!f) throw std::runtime_error(path + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename the temporary file into place");
  }
}

}  // namespace groundfusion
