#include "groundfusion_core/mapping/surfel_map.h"


#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <tuple>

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
constexpr int32_t kNoiseTail = -4;
constexpr int32_t kUnknown = -5;  // runner-up not searched

template <typename T>
void compactVector(std::vector<T>& v, const std::vector<uint8_t>& keep) {
  size_t j = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    if (keep[i]) v[j++] = v[i];
  }
  v.resize(j);
}

// Compacts array number a (0..15) of s.
constexpr int kSurfelArrayFields = 16;
void compactField(SurfelArray& s, int a, const std::vector<uint8_t>& keep) {
  switch (a) {
    case 0: compactVector(s.px, keep); break;
    case 1: compactVector(s.py, keep); break;
    case 2: compactVector(s.pz, keep); break;
    case 3: compactVector(s.nx, keep); break;
    case 4: compactVector(s.ny, keep); break;
    case 5: compactVector(s.nz, keep); break;
    case 6: compactVector(s.red, keep); break;
    case 7: compactVector(s.green, keep); break;
    case 8: compactVector(s.blue, keep); break;
    case 9: compactVector(s.radius_m, keep); break;
    case 10: compactVector(s.confidence, keep); break;
    case 11: compactVector(s.first_seen_s, keep); break;
    case 12: compactVector(s.last_seen_s, keep); break;
    case 13: compactVector(s.first_frame, keep); break;
    case 14: compactVector(s.last_frame, keep); break;
    default: compactVector(s.anchor_frame, keep); break;
  }
}

template <typename T>
void eraseFrontVector(std::vector<T>& v, size_t n) {
  v.erase(v.begin(), v.begin() + std::min(n, v.size()));
}

template <typename T>
size_t capacityBytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

// fuse()'s argument checks: std::invalid_argument naming the first bad one.
void checkFuseInputs(const cv::Mat& vertices, const cv::Mat& normals, const cv::Mat& rgb,
                     const PinholeCamera& camera, int frame_index, int last_frame_index,
                     float confidence_scale) {
  if (!(confidence_scale > 0.0f && confidence_scale <= 1.0f)) {
    throw std::invalid_argument("SurfelMap::fuse: confidence_scale must be in (0, 1], got " +
                                std::to_string(confidence_scale));
  }
  if (vertices.type() != CV_32FC3 || normals.type() != CV_32FC3 || rgb.type() != CV_8UC3) {
    throw std::invalid_argument(
        "SurfelMap::fuse: vertices and normals must be CV_32FC3 and rgb CV_8UC3");
  }
  if (vertices.size() != normals.size() || vertices.size() != rgb.size() ||
      vertices.cols != camera.width || vertices.rows != camera.height) {
    throw std::invalid_argument("SurfelMap::fuse: vertices, normals, rgb and camera sizes differ");
  }
  if (frame_index <= last_frame_index) {
    throw std::invalid_argument("SurfelMap::fuse: frame index " + std::to_string(frame_index) +
                                " is not after the last fused frame " +
                                std::to_string(last_frame_index));
  }
}

// The config's block size once the whole config is validated (for the
// constructor's initialiser list).
float validatedBlockSize(const SurfelMapConfig& config) {
  config.validate();
  return config.block_size_m;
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
  if (hole_fill_half_px < 0 || hole_fill_half_px > 8) fail("hole_fill_half_px must be in [0, 8]");
  if (!(render_surface_sigmas >= 0.0f)) fail("render_surface_sigmas must be >= 0");
  if (!(noise_tail_sigmas >= 0.0f)) fail("noise_tail_sigmas must be >= 0");
  if (!(association_centre_accept_score >= 0.0f)) {
    fail("association_centre_accept_score must be >= 0");
  }
  if (!(min_splat_radius_px >= 0.0f)) fail("min_splat_radius_px must be >= 0");
  if (!(block_size_m >= 0.05f && block_size_m <= 100.0f)) fail("block_size_m must be in [0.05, 100]");
  if (!(render_max_depth_m >= 0.0f)) fail("render_max_depth_m must be >= 0 (0: no limit)");
  if (inactive_correction_chunk < 1) fail("inactive_correction_chunk must be >= 1");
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
  // The arrays are independent: compact them on all threads.
#pragma omp parallel for schedule(dynamic, 1)
  for (int a = 0; a < kSurfelArrayFields; ++a) compactField(*this, a, keep);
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

void SurfelArray::moveEntry(size_t from, size_t to) {
  px[to] = px[from];
  py[to] = py[from];
  pz[to] = pz[from];
  nx[to] = nx[from];
  ny[to] = ny[from];
  nz[to] = nz[from];
  red[to] = red[from];
  green[to] = green[from];
  blue[to] = blue[from];
  radius_m[to] = radius_m[from];
  confidence[to] = confidence[from];
  first_seen_s[to] = first_seen_s[from];
  last_seen_s[to] = last_seen_s[from];
  first_frame[to] = first_frame[from];
  last_frame[to] = last_frame[from];
  anchor_frame[to] = anchor_frame[from];
}

namespace {
template <typename T>
void gatherVector(std::vector<T>& dst, const std::vector<T>& src, const std::vector<int32_t>& order) {
  dst.resize(order.size());
  for (size_t k = 0; k < order.size(); ++k) dst[k] = src[order[k]];
}
}  // namespace

void SurfelArray::gather(const SurfelArray& src, const std::vector<int32_t>& order) {
#pragma omp parallel for schedule(dynamic, 1)
  for (int a = 0; a < kSurfelArrayFields; ++a) {
    switch (a) {
      case 0: gatherVector(px, src.px, order); break;
      case 1: gatherVector(py, src.py, order); break;
      case 2: gatherVector(pz, src.pz, order); break;
      case 3: gatherVector(nx, src.nx, order); break;
      case 4: gatherVector(ny, src.ny, order); break;
      case 5: gatherVector(nz, src.nz, order); break;
      case 6: gatherVector(red, src.red, order); break;
      case 7: gatherVector(green, src.green, order); break;
      case 8: gatherVector(blue, src.blue, order); break;
      case 9: gatherVector(radius_m, src.radius_m, order); break;
      case 10: gatherVector(confidence, src.confidence, order); break;
      case 11: gatherVector(first_seen_s, src.first_seen_s, order); break;
      case 12: gatherVector(last_seen_s, src.last_seen_s, order); break;
      case 13: gatherVector(first_frame, src.first_frame, order); break;
      case 14: gatherVector(last_frame, src.last_frame, order); break;
      default: gatherVector(anchor_frame, src.anchor_frame, order); break;
    }
  }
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

namespace {
template <typename T>
void reserveVector(std::vector<T>& v, size_t n) {
  if (v.capacity() < n) v.reserve(n);
}
template <typename T>
void fitVector(std::vector<T>& v) {
  std::vector<T> fitted;
  fitted.reserve(v.size() + v.size() / 4);
  fitted.assign(v.begin(), v.end());
  v.swap(fitted);
}
template <typename T>
bool oversized(const std::vector<T>& v) {
  return v.capacity() > 2 * v.size() + 4096;
}
}  // namespace

void SurfelArray::reserveFor(size_t n) {
  if (n <= capacity()) return;
  const size_t target = std::max(n, size() + size() / 4);
  for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &red, &green, &blue, &radius_m, &confidence}) {
    reserveVector(*v, target);
  }
  reserveVector(first_seen_s, target);
  reserveVector(last_seen_s, target);
  reserveVector(first_frame, target);
  reserveVector(last_frame, target);
  reserveVector(anchor_frame, target);
}

void SurfelArray::fitCapacity() {
  if (!oversized(px)) return;
  for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &red, &green, &blue, &radius_m, &confidence}) fitVector(*v);
  fitVector(first_seen_s);
  fitVector(last_seen_s);
  fitVector(first_frame);
  fitVector(last_frame);
  fitVector(anchor_frame);
}

size_t SurfelArray::bytesUsed() const {
  size_t b = 0;
  for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &red, &green, &blue, &radius_m, &confidence}) {
    b += capacityBytes(*v);
  }
  return b + capacityBytes(first_seen_s) + capacityBytes(last_seen_s) +
         capacityBytes(first_frame) + capacityBytes(last_frame) + capacityBytes(anchor_frame);
}

SurfelMap::SurfelMap(const SurfelMapConfig& config)
    : config_(config),
      // Blocks padded for the drift of fused surfels and a disc's radius.
      blocks_(validatedBlockSize(config), 0.05f + config.max_radius_m) {}

void SurfelMap::clear() {
  active_.clear();
  inactive_.clear();
  frame_poses_.clear();
  claims_.clear();
  hot_.clear();
  taken_.clear();
  blocks_.clear();
  stable_active_ = 0;
  scattered_ = 0;
  pending_ = PendingCorrection();
  ++generation_;
  last_frame_index_ = -1;
  recent_fused_frames_.clear();
}

SurfelMapStats SurfelMap::stats() const {
  SurfelMapStats s;
  s.active = active_.size();
  s.inactive = inactive_.size();
  s.stable_active = stable_active_;
  s.active_blocks = blocks_.blockCount();
  s.memory_bytes = active_.bytesUsed() + inactive_.bytesUsed() + blocks_.bytesUsed() +
                   claims_.capacity() * sizeof(uint64_t) + hot_.capacity() * sizeof(HotSurfel) +
                   taken_.capacity() * sizeof(uint32_t) +
                   frame_poses_.size() * (sizeof(SE3) + sizeof(int) + 32);
  s.max_surfels = static_cast<size_t>(config_.max_surfels);
  return s;
}

// The inputs and derived quantities of one fuse() call: the frame, its pose
// relative to the prediction it is associated with, the association gates,
// and pointers into the map's per-pixel and per-surfel scratch (sized for
// this frame by the constructor).
struct SurfelMap::FuseFrame {
  FuseFrame(SurfelMap& map, const cv::Mat& vertices, const cv::Mat& normals, const cv::Mat& rgb,
            const PinholeCamera& camera, const SE3& T_W_C, double timestamp_s, int frame_index,
            const ModelPrediction* association, float confidence_scale);

  // Best surfel for pixel `pix` among the index map's 3x3 neighbourhood of
  // (ur, vr): compatible normal, within the noise along the normal, and
  // nearest to the pixel's ray; with `check_taken`, surfels taken in round 1
  // are skipped. Returns kCovered if no surfel qualifies but one passes the
  // normal and lateral tests within noise_tail_sigmas along the normal: the
  // measurement is then the tail of the depth noise about that surfel.
  // With second_out (round 1), the runner-up is also returned (kNoSurfel:
  // none; kUnknown: the centre was accepted without searching the 3x3).
  // (search and claim are forced inline into the per-pixel loops of rounds 1
  // and 2, as the code was written there, specialised for each.)
  [[gnu::always_inline]] inline int32_t search(int pix, int ur, int vr, bool check_taken,
                                               float* score_out, int32_t* second_out,
                                               float* second_score_out) const;
  // Claims surfel s for pixel pix: the lowest (score, pixel) wins, whatever
  // the thread order.
  [[gnu::always_inline]] inline void claim(int pix, int32_t si, float score) const;

  const SurfelMap& map;
  const cv::Mat& vertices;
  const cv::Mat& normals;
  cv::Mat rgb_c;           // rgb, continuous
  const uint8_t* colour;   // rgb_c's pixels
  const PinholeCamera& camera;
  double timestamp_s;
  int frame_index;
  float confidence_scale;
  int w, h, npix;
  const ModelPrediction* association;
  bool assoc_ok;           // the prediction's index map is usable
  PinholeCamera rcam;      // the prediction's camera (this frame's without association)
  int rw, rh;
  size_t n_active;         // active surfels before this frame's new ones
  Eigen::Matrix3f Rwc, Rrc;  // this camera in the world and in the prediction's camera
  Eigen::Vector3f twc, trc;
  // The normal angle gate: cos / sin of association_max_angle_deg, the cosine
  // of its 1.4 rad cap, and the x = tan(1.4 - gate) from which it is capped.
  float cos_gate, sin_gate, cos_clamp, x_clamp;
  float f_mean;            // mean focal length, pixels
  float near_miss_sigmas;  // noise_tail_sigmas
  float centre_accept;     // association_centre_accept_score
  // Per pixel (FuseScratch).
  int32_t* assoc;
  Measurement* meas;
  int32_t* ref_px;
  float* best_score;
  int32_t* second;
  float* second_score;
  // Per active surfel.
  uint64_t* claims;
  uint32_t* taken;
  uint32_t stamp;          // taken[s] == stamp: taken in this frame
  const HotSurfel* hot;
};

SurfelMap::FuseFrame::FuseFrame(SurfelMap& m, const cv::Mat& vertices_in,
                                const cv::Mat& normals_in, const cv::Mat& rgb,
                                const PinholeCamera& camera_in, const SE3& T_W_C,
                                double timestamp_s_in, int frame_index_in,
                                const ModelPrediction* association_in, float confidence_scale_in)
    : map(m),
      vertices(vertices_in),
      normals(normals_in),
      rgb_c(rgb.isContinuous() ? rgb : rgb.clone()),
      colour(rgb_c.ptr<uint8_t>(0)),
      camera(camera_in),
      timestamp_s(timestamp_s_in),
      frame_index(frame_index_in),
      confidence_scale(confidence_scale_in),
      w(vertices_in.cols),
      h(vertices_in.rows),
      npix(vertices_in.cols * vertices_in.rows),
      association(association_in) {
  assoc_ok = association != nullptr && !association->index.empty() &&
             association->map_generation == m.generation_ &&
             association->index.type() == CV_32SC1;
  const SE3 T_R_C = assoc_ok ? association->T_W_C.inverse() * T_W_C : SE3();
  rcam = assoc_ok ? association->camera : camera;
  Rwc = T_W_C.rotation().cast<float>();
  twc = T_W_C.translation().cast<float>();
  Rrc = T_R_C.rotation().cast<float>();
  trc = T_R_C.translation().cast<float>();
  const float cos_gate_rad = m.config_.association_max_angle_deg * float(M_PI) / 180.0f;
  // The widened gate min(1.4, gate + atan(x)) reaches its cap 1.4 rad from
  // x >= tan(1.4 - gate) (x >= 0 always; a gate above 1.4 is always capped).
  cos_gate = std::cos(cos_gate_rad);
  sin_gate = std::sin(cos_gate_rad);
  cos_clamp = std::cos(1.4f);
  x_clamp = cos_gate_rad < 1.4f ? std::tan(1.4f - cos_gate_rad) : 0.0f;
  f_mean = 0.5f * float(std::fabs(camera.fx) + std::fabs(camera.fy));

  // The per-pixel scratch is kept between frames; every entry that is read
  // is written first.
  FuseScratch& fs = m.fuse_scratch_;
  fs.assoc.resize(npix);
  fs.meas.resize(static_cast<size_t>(npix));
  fs.ref_px.resize(npix);
  fs.best_score.resize(npix);
  assoc = fs.assoc.data();
  meas = fs.meas.data();
  ref_px = fs.ref_px.data();
  best_score = fs.best_score.data();
  fs.second.resize(npix);
  fs.second_score.resize(npix);
  second = fs.second.data();
  second_score = fs.second_score.data();
  if (m.claims_.size() < m.active_.size()) m.claims_.resize(m.active_.size(), ~uint64_t(0));
  if (m.taken_.size() < m.active_.size()) m.taken_.resize(m.active_.size(), 0);
  claims = m.claims_.data();
  stamp = ++m.taken_stamp_;
  taken = m.taken_.data();
  hot = m.hot_.data();
  rw = rcam.width;
  rh = rcam.height;
  n_active = m.active_.size();
  near_miss_sigmas = m.config_.noise_tail_sigmas;
  centre_accept = m.config_.association_centre_accept_score;
}

int32_t SurfelMap::FuseFrame::search(int pix, int ur, int vr, bool check_taken,
                                     float* score_out, int32_t* second_out,
                                     float* second_score_out) const {
  const SurfelMapConfig& config = map.config_;
  const Measurement& m = meas[pix];
  const float zm = m.depth_m;
  const float sig = map.depthSigma(zm);
  const float max_dn = std::max(config.association_min_distance_m,
                                config.association_sigmas * sig);
  const float max_dn_tail = std::max(max_dn, near_miss_sigmas * sig);
  // Normals of far, noisy depth are noisy: widen the angle gate by the
  // angle of the depth noise over a 4-pixel baseline.
  // cos(min(1.4, gate + atan(x))) without libm calls:
  // cos(gate + atan(x)) = (cos(gate) - x sin(gate)) / sqrt(1 + x^2).
  const float xg = sig * f_mean / (4.0f * zm);
  const float cos_assoc =
      xg >= x_clamp ? cos_clamp : (cos_gate - xg * sin_gate) / std::sqrt(1.0f + xg * xg);
  // Gates of surfel si: 0 fails, 1 noise tail (beyond the association
  // gate, within noise_tail_sigmas), 2 passes with *score set to the
  // lateral distance to the ray over the radius, squared (ranking by the
  // distance along the normal would let noisy surfels attract like-signed
  // noise).
  auto gate = [&](int32_t si, float* score) -> int {
    const HotSurfel& hs = hot[si];
    if (hs.n[0] * m.n[0] + hs.n[1] * m.n[1] + hs.n[2] * m.n[2] < cos_assoc) return 0;
    const float dx = m.p[0] - hs.p[0], dy = m.p[1] - hs.p[1], dz = m.p[2] - hs.p[2];
    const float dn = hs.n[0] * dx + hs.n[1] * dy + hs.n[2] * dz;
    const float adn = std::fabs(dn);
    if (adn > max_dn_tail) return 0;
    const float lat2 = dx * dx + dy * dy + dz * dz - dn * dn;
    const float rs = std::max(hs.radius_m, m.radius_m);
    if (lat2 > 4.0f * rs * rs) return 0;
    if (adn > max_dn) return 1;
    *score = lat2 / (rs * rs);
    return 2;
  };
  if (second_out != nullptr && centre_accept > 0.0f) {
    // Most pixels move < 1 px between frames: a surfel at the pixel
    // itself that passes every gate close to the ray is taken as is.
    const int32_t si = association->index.ptr<int32_t>(vr)[ur];
    float score;
    if (si >= 0 && si < static_cast<int32_t>(n_active) && gate(si, &score) == 2 &&
        score < centre_accept) {
      *score_out = score;
      *second_out = kUnknown;
      return si;
    }
  }
  float best_score_local = std::numeric_limits<float>::max();
  float second_score_local = std::numeric_limits<float>::max();
  int32_t best = kNoSurfel, second = kNoSurfel;
  bool near_miss = false;
  for (int yy = vr - 1; yy <= vr + 1; ++yy) {
    if (yy < 0 || yy >= rh) continue;
    const int32_t* idx = association->index.ptr<int32_t>(yy);
    for (int xx = ur - 1; xx <= ur + 1; ++xx) {
      if (xx < 0 || xx >= rw) continue;
      const int32_t si = idx[xx];
      if (si < 0 || si >= static_cast<int32_t>(n_active)) continue;
      if (check_taken && taken[si] == stamp) continue;
      float score;
      const int g = gate(si, &score);
      if (g == 0) continue;
      if (g == 1) {
        near_miss = true;
        continue;
      }
      if (score < best_score_local) {
        second_score_local = best_score_local;
        second = best;
        best_score_local = score;
        best = si;
      } else if (score < second_score_local) {
        second_score_local = score;
        second = si;
      }
    }
  }
  *score_out = best_score_local;
  if (second_out != nullptr) {
    *second_out = second;
    *second_score_out = second_score_local;
  }
  return best < 0 && near_miss ? kCovered : best;
}

void SurfelMap::FuseFrame::claim(int pix, int32_t si, float score) const {
  const uint32_t qscore = static_cast<uint32_t>(std::min(score, 1e4f) * 1e5f);
  const uint64_t key = (static_cast<uint64_t>(qscore) << 32) | static_cast<uint32_t>(pix);
  uint64_t* slot = &claims[si];
  uint64_t cur = __atomic_load_n(slot, __ATOMIC_RELAXED);
  while (key < cur && !__atomic_compare_exchange_n(slot, &cur, key, true, __ATOMIC_RELAXED,
                                                   __ATOMIC_RELAXED)) {
  }
}

FusionStats SurfelMap::fuse(const cv::Mat& vertices, const cv::Mat& normals, const cv::Mat& rgb,
                            const PinholeCamera& camera, const SE3& T_W_C, double timestamp_s,
                            int frame_index, const ModelPrediction* association,
                            float confidence_scale) {
  checkFuseInputs(vertices, normals, rgb, camera, frame_index, last_frame_index_,
                  confidence_scale);
  FusionStats stats;
  if (correctionPending() > 0) advanceCorrection(static_cast<size_t>(config_.inactive_correction_chunk));
  updateWeightLut(camera);
  const FuseFrame f(*this, vertices, normals, rgb, camera, T_W_C, timestamp_s, frame_index,
                    association, confidence_scale);
  stats.associated = f.assoc_ok;
  stats.measurements = measureAndAssociate(f);
  if (f.assoc_ok) resolveClaims(f);
  fuseWinners(f, &stats);
  createSurfels(f, &stats);
  frame_poses_[frame_index] = T_W_C;
  last_frame_index_ = frame_index;
  recent_fused_frames_.push_back(frame_index);
  const size_t keep_fused =
      static_cast<size_t>(std::max(config_.unstable_timeout_frames, config_.active_window_frames)) + 1;
  while (recent_fused_frames_.size() > keep_fused) recent_fused_frames_.pop_front();
  maintain(vertices, camera, T_W_C, frame_index, &stats);
  ++generation_;
  return stats;
}

// Radial measurement weights exp(-gamma^2 / 2 sigma^2), gamma the distance
// from the principal point normalised by its distance to the corner; kept
// while the camera's size and principal point stay the same.
void SurfelMap::updateWeightLut(const PinholeCamera& camera) {
  const int w = camera.width, h = camera.height;
  const int npix = w * h;
  const PinholeCamera& lc = weight_lut_camera_;
  if (weight_lut_.size() == static_cast<size_t>(npix) && lc.width == camera.width &&
      lc.height == camera.height && lc.cx == camera.cx && lc.cy == camera.cy) {
    return;
  }
  const float inv_norm = 1.0f / std::sqrt(float(camera.cx * camera.cx + camera.cy * camera.cy));
  const float inv_2s2 = 1.0f / (2.0f * config_.weight_sigma * config_.weight_sigma);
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

// Pass 1: each pixel's measurement in the world frame (Measurement) and,
// with an association, its best surfel near where it projects into the
// prediction (round 1: the claims). Returns the pixels with a measurement.
int SurfelMap::measureAndAssociate(const FuseFrame& f) {
  const int w = f.w, h = f.h;
  const bool assoc_ok = f.assoc_ok;
  const PinholeCamera& rcam = f.rcam;
  const int rw = f.rw, rh = f.rh;
  const Eigen::Matrix3f& Rwc = f.Rwc;
  const Eigen::Vector3f& twc = f.twc;
  const Eigen::Matrix3f& Rrc = f.Rrc;
  const Eigen::Vector3f& trc = f.trc;
  const float f_mean = f.f_mean;
  const float confidence_scale = f.confidence_scale;
  int32_t* assoc = f.assoc;
  Measurement* meas = f.meas;
  int32_t* ref_px = f.ref_px;
  float* best_score = f.best_score;
  int32_t* second = f.second;
  float* second_score = f.second_score;
  int measurements = 0;
  // (Dynamic schedules: the work per row or surfel depends on the scene;
  // every result below is independent of the order.)
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : measurements)
  for (int y = 0; y < h; ++y) {
    const cv::Vec3f* V = f.vertices.ptr<cv::Vec3f>(y);
    const cv::Vec3f* N = f.normals.ptr<cv::Vec3f>(y);
    for (int x = 0; x < w; ++x) {
      const int pix = y * w + x;
      assoc[pix] = kSkip;
      ref_px[pix] = -1;
      const cv::Vec3f& vc = V[x];
      const cv::Vec3f& nc = N[x];
      if (std::isnan(vc[2]) || std::isnan(nc[2])) continue;
      const float z = vc[2];
      if (z < config_.min_depth_m || z > config_.max_depth_m) continue;
      const Eigen::Vector3f v(vc[0], vc[1], vc[2]);
      const Eigen::Vector3f n(nc[0], nc[1], nc[2]);
      const float view_cos = std::fabs(n.dot(v)) / v.norm();
      if (view_cos < config_.min_view_cosine) continue;
      const float weight = weight_lut_[pix] * confidence_scale;
      const float radius =
          std::min(config_.max_radius_m, config_.radius_scale * z / f_mean / view_cos);
      const Eigen::Vector3f pw = Rwc * v + twc;
      const Eigen::Vector3f nw = Rwc * n;
      Measurement& m = meas[pix];
      m.p[0] = pw.x(); m.p[1] = pw.y(); m.p[2] = pw.z();
      m.n[0] = nw.x(); m.n[1] = nw.y(); m.n[2] = nw.z();
      m.weight = weight;
      m.radius_m = radius;
      m.depth_m = z;
      ++measurements;
      assoc[pix] = kNoSurfel;
      if (!assoc_ok) continue;
      const Eigen::Vector3f pr = Rrc * v + trc;
      if (pr.z() <= 1e-3f) continue;
      const int ur = static_cast<int>(fastRound(rcam.fx * pr.x() / pr.z() + rcam.cx));
      const int vr = static_cast<int>(fastRound(rcam.fy * pr.y() / pr.z() + rcam.cy));
      if (ur < 0 || vr < 0 || ur >= rw || vr >= rh) continue;
      const int32_t best =
          f.search(pix, ur, vr, false, &best_score[pix], &second[pix], &second_score[pix]);
      if (best == kCovered) {
        assoc[pix] = kNoiseTail;
        continue;
      }
      ref_px[pix] = static_cast<int32_t>(vr * rw + ur);
      if (best < 0) continue;
      assoc[pix] = best;
      f.claim(pix, best, best_score[pix]);
    }
  }
  return measurements;
}

// Resolves round 1 (a surfel claimed by several pixels is taken by the
// best, the others are covered), then (association_second_round) lets its
// losers claim untaken neighbours (round 2), so that more measurements are
// fused where surfels and pixels do not pair up one-to-one.
void SurfelMap::resolveClaims(const FuseFrame& f) {
  const int npix = f.npix, rw = f.rw;
  const uint32_t stamp = f.stamp;
  uint32_t* taken = f.taken;
  int32_t* assoc = f.assoc;
  int32_t* ref_px = f.ref_px;
  float* best_score = f.best_score;
  const int32_t* second = f.second;
  const float* second_score = f.second_score;
#pragma omp parallel for schedule(static)
  for (int pix = 0; pix < npix; ++pix) {
    const int32_t si = assoc[pix];
    if (si < 0) continue;
    if (static_cast<uint32_t>(claims_[si] & 0xffffffffu) == static_cast<uint32_t>(pix)) {
      taken[si] = stamp;
    } else {
      assoc[pix] = kCovered;
    }
  }
  if (!config_.association_second_round) return;
#pragma omp parallel for schedule(static)
  for (int pix = 0; pix < npix; ++pix) {
    if (assoc[pix] != kCovered) continue;
    // Round 2 finds the best untaken candidate of the same gates: none if
    // round 1 had no runner-up, the runner-up itself if it is untaken
    // (the round-1 candidate is taken); otherwise search again.
    const int32_t runner_up = second[pix];
    int32_t best;
    if (runner_up == kNoSurfel) {
      best = kNoSurfel;
    } else if (runner_up >= 0 && taken[runner_up] != stamp) {
      best = runner_up;
      best_score[pix] = second_score[pix];
    } else {
      const int ur = ref_px[pix] % rw, vr = ref_px[pix] / rw;
      best = f.search(pix, ur, vr, true, &best_score[pix], nullptr, nullptr);
    }
    ref_px[pix] = -1;
    if (best < 0) continue;
    ref_px[pix] = -2 - best;  // remember the round-2 candidate
    f.claim(pix, best, best_score[pix]);
  }
}

// Pass 2: resolves round 2 and fuses the winners (each surfel is written by
// exactly one pixel), resetting the claims of this frame: a winner resets
// its own surfel's claim after reading it; a round-2 loser of the same
// surfel reads either the winner's key or the reset value, neither its own.
void SurfelMap::fuseWinners(const FuseFrame& f, FusionStats* stats) {
  const int npix = f.npix;
  const double timestamp_s = f.timestamp_s;
  const int frame_index = f.frame_index;
  int32_t* assoc = f.assoc;
  const int32_t* ref_px = f.ref_px;
  const Measurement* meas = f.meas;
  const uint8_t* colour = f.colour;
  const float ratio = config_.max_fuse_radius_ratio;
  int fused = 0, covered = 0, noise_tail = 0, became_stable = 0;
  const float c_stable = config_.confidence_stable;
  HotSurfel* hotw = hot_.data();
#pragma omp parallel for schedule(dynamic, 2048) \
    reduction(+ : fused, covered, noise_tail, became_stable)
  for (int pix = 0; pix < npix; ++pix) {
    int32_t si = assoc[pix];
    if (si == kCovered && ref_px[pix] < -1) {
      const int32_t cand = -2 - ref_px[pix];
      const uint64_t key = __atomic_load_n(&claims_[cand], __ATOMIC_RELAXED);
      if (static_cast<uint32_t>(key & 0xffffffffu) == static_cast<uint32_t>(pix)) {
        si = cand;
        assoc[pix] = si;
      }
    }
    if (si == kCovered) ++covered;
    if (si == kNoiseTail) ++noise_tail;
    if (si < 0) continue;
    __atomic_store_n(&claims_[si], ~uint64_t(0), __ATOMIC_RELAXED);
    const Measurement& m = meas[pix];
    HotSurfel& hs = hotw[si];
    const float c = hs.confidence, a = m.weight;
    if (m.radius_m <= ratio * hs.radius_m) {
      const float inv = 1.0f / (c + a);
      for (int k = 0; k < 3; ++k) hs.p[k] = (c * hs.p[k] + a * m.p[k]) * inv;
      const float nx = c * hs.n[0] + a * m.n[0], ny = c * hs.n[1] + a * m.n[1],
                  nz = c * hs.n[2] + a * m.n[2];
      const float len = std::sqrt(nx * nx + ny * ny + nz * nz);
      if (len > 1e-6f) {
        hs.n[0] = nx / len;
        hs.n[1] = ny / len;
        hs.n[2] = nz / len;
      }
      hs.radius_m = (c * hs.radius_m + a * m.radius_m) * inv;
      // Position, normal, radius and confidence reach active_ in
      // maintain()'s sequential pass (random writes to 8 arrays avoided).
      const uint8_t* col = colour + static_cast<size_t>(pix) * 3;
      active_.red[si] = (c * active_.red[si] + a * col[0]) * inv;
      active_.green[si] = (c * active_.green[si] + a * col[1]) * inv;
      active_.blue[si] = (c * active_.blue[si] + a * col[2]) * inv;
    }
    hs.confidence = c + a;
    became_stable += c < c_stable && c + a >= c_stable;
    active_.last_seen_s[si] = timestamp_s;
    active_.last_frame[si] = frame_index;
    blocks_.touch(si);
    ++fused;
  }
  stable_active_ += became_stable;
  stats->fused = fused;
  stats->covered = covered;
  stats->noise_tail = noise_tail;
}

// Pass 3: new surfels for the unmatched pixels, in pixel order, within
// max_surfels (the oldest inactive surfels are dropped first, then new
// surfels are refused).
void SurfelMap::createSurfels(const FuseFrame& f, FusionStats* stats) {
  const int w = f.w, h = f.h;
  const double timestamp_s = f.timestamp_s;
  const int frame_index = f.frame_index;
  const int32_t* assoc = f.assoc;
  const Measurement* meas = f.meas;
  const uint8_t* colour = f.colour;
  std::vector<int32_t> row_count(h + 1, 0);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    int cnt = 0;
    for (int x = 0; x < w; ++x) cnt += assoc[y * w + x] == kNoSurfel;
    row_count[y + 1] = cnt;
  }
  for (int y = 0; y < h; ++y) row_count[y + 1] += row_count[y];
  int wanted = row_count[h];
  const size_t cap = static_cast<size_t>(config_.max_surfels);
  size_t total = active_.size() + inactive_.size();
  if (total + wanted > cap && inactive_.size() > 0) {
    // Inactive storage is in the order surfels left the window: drop the
    // oldest, a 32nd of the storage at least, so that a full map does not
    // shift the whole inactive storage every frame (which cost hundreds of
    // milliseconds a frame at 4 M surfels).
    const size_t drop = std::min(inactive_.size(), std::max(total + wanted - cap, inactive_.size() / 32));
    finishCorrection();  // the pending range is in today's indices
    inactive_.eraseFront(drop);
    stats->dropped_inactive = static_cast<int>(drop);
    total -= drop;
  }
  const int allowed = static_cast<int>(std::min<size_t>(wanted, cap > total ? cap - total : 0));
  stats->refused = wanted - allowed;
  stats->created = allowed;
  const size_t base = active_.size();
  active_.resize(base + allowed);
  hot_.resize(base + allowed);
  HotSurfel* hotw = hot_.data();
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    int k = row_count[y];
    for (int x = 0; x < w && k < allowed; ++x) {
      const int pix = y * w + x;
      if (assoc[pix] != kNoSurfel) continue;
      const size_t si = base + k++;
      const Measurement& m = meas[pix];
      const uint8_t* col = colour + static_cast<size_t>(pix) * 3;
      HotSurfel& hs = hotw[si];
      for (int j = 0; j < 3; ++j) {
        hs.p[j] = m.p[j];
        hs.n[j] = m.n[j];
      }
      hs.radius_m = m.radius_m;
      hs.confidence = m.weight;
      // Position, normal, radius and confidence reach active_ in maintain(),
      // which copies hot_ of every surfel fused or created in this frame.
      active_.red[si] = col[0];
      active_.green[si] = col[1];
      active_.blue[si] = col[2];
      active_.first_seen_s[si] = timestamp_s;
      active_.last_seen_s[si] = timestamp_s;
      active_.first_frame[si] = frame_index;
      active_.last_frame[si] = frame_index;
      active_.anchor_frame[si] = frame_index;
    }
  }
  if (taken_.size() < active_.size()) taken_.resize(active_.size(), 0);
  claims_.resize(active_.size(), ~uint64_t(0));
  // The new surfels join the blocks of their centres.
  for (size_t si = base; si < base + allowed; ++si) {
    const HotSurfel& hs = hotw[si];
    const int32_t b = blocks_.add(static_cast<int32_t>(si), hs.p[0], hs.p[1], hs.p[2]);
    SurfelBlockIndex::Block& blk = blocks_.block(b);
    blk.touched = 1;
    if (hs.confidence < config_.confidence_stable) {
      blk.has_unstable = true;
    } else {
      ++stable_active_;
    }
  }
}

void SurfelMap::removeActive(const std::vector<int32_t>& indices) {
  if (indices.empty()) return;
  size_t n = active_.size();
  for (const int32_t i : indices) {
    blocks_.detach(i);
    const size_t last = n - 1;
    if (static_cast<size_t>(i) != last) {
      active_.moveEntry(last, static_cast<size_t>(i));
      hot_[i] = hot_[last];
      taken_[i] = taken_[last];
      blocks_.renumber(static_cast<int32_t>(last), i);
      ++scattered_;
    }
    --n;
  }
  active_.resize(n);
  hot_.resize(n);
  blocks_.truncate(n);
}

void SurfelMap::rebuildIndex() {
  blocks_.clear();
  stable_active_ = 0;
  for (size_t i = 0; i < active_.size(); ++i) {
    const int32_t b = blocks_.add(static_cast<int32_t>(i), active_.px[i], active_.py[i], active_.pz[i]);
    SurfelBlockIndex::Block& blk = blocks_.block(b);
    blk.last_frame = std::max(blk.last_frame, active_.last_frame[i]);
    if (active_.confidence[i] < config_.confidence_stable) {
      blk.has_unstable = true;
    } else {
      ++stable_active_;
    }
  }
}

void SurfelMap::reorderByBlock() {
  std::vector<int32_t> ids = blocks_.blockIds();
  std::sort(ids.begin(), ids.end(), [&](int32_t a, int32_t b) {
    const Eigen::Vector3i &ka = blocks_.block(a).key, &kb = blocks_.block(b).key;
    return std::tie(ka.z(), ka.y(), ka.x()) < std::tie(kb.z(), kb.y(), kb.x());
  });
  std::vector<int32_t> order;
  order.reserve(active_.size());
  for (const int32_t b : ids) {
    const size_t begin = order.size();
    const std::vector<int32_t>& m = blocks_.block(b).members;
    order.insert(order.end(), m.begin(), m.end());
    std::sort(order.begin() + begin, order.end());
  }
  SurfelArray sorted;
  sorted.gather(active_, order);
  std::swap(active_, sorted);
  std::vector<HotSurfel> hot(order.size());
  for (size_t k = 0; k < order.size(); ++k) hot[k] = hot_[order[k]];
  hot_.swap(hot);
  // Stamps of earlier frames only: none equals the next frame's.
  std::fill(taken_.begin(), taken_.end(), 0u);
  rebuildIndex();
  scattered_ = 0;
}

void SurfelMap::maintain(const cv::Mat& vertices, const PinholeCamera& camera, const SE3& T_W_C,
                         int frame_index, FusionStats* stats) {
  const SE3 T_C_W = T_W_C.inverse();
  const Eigen::Matrix3f R = T_C_W.rotation().cast<float>();
  const Eigen::Vector3f t = T_C_W.translation().cast<float>();
  const int w = vertices.cols, h = vertices.rows;
  const float fx = float(camera.fx), fy = float(camera.fy), cx = float(camera.cx),
              cy = float(camera.cy);
  const float c_stable = config_.confidence_stable;
  // Ages in fused frames: "more than T fused frames ago" is "before the
  // frame index of the fused frame T back" (surfels are created and seen
  // only in fused frames); with every frame fused this is frame_index - f > T.
  auto before_fused = [&](int T) {
    const size_t k = recent_fused_frames_.size();
    return static_cast<size_t>(T) < k ? recent_fused_frames_[k - 1 - T]
                                      : std::numeric_limits<int>::min();
  };
  const int unstable_cut = before_fused(config_.unstable_timeout_frames);
  const int window_cut = before_fused(config_.active_window_frames);

  // The blocks to visit: fused into or created in now (touched), in view
  // (free-space violations), or holding unstable surfels (their timeout);
  // blocks unseen for the active window leave the active map.
  const ViewFrustum view = ViewFrustum::of(camera, T_W_C, config_.min_depth_m, 0.0f);
  std::vector<int32_t> expired;
  maintain_blocks_.clear();
  for (const int32_t b : blocks_.blockIds()) {
    SurfelBlockIndex::Block& blk = blocks_.block(b);
    if (blk.touched) {
      blk.last_frame = frame_index;
      blk.touched = 0;
      maintain_blocks_.push_back(b);
      continue;
    }
    if (blk.last_frame < window_cut) {
      expired.push_back(b);
      continue;
    }
    Eigen::Vector3f lo, hi;
    blocks_.bounds(b, &lo, &hi);
    if (blk.has_unstable || view.mayIntersect(lo, hi)) maintain_blocks_.push_back(b);
  }
  maintain_begin_.assign(1, 0);
  maintain_list_.clear();
  for (const int32_t b : maintain_blocks_) {
    const std::vector<int32_t>& m = blocks_.block(b).members;
    maintain_list_.insert(maintain_list_.end(), m.begin(), m.end());
    maintain_begin_.push_back(static_cast<int32_t>(maintain_list_.size()));
  }

  enum : uint8_t { kKeep = 1, kOutlier = 0, kFreeSpace = 2 };
  const int nlist = static_cast<int>(maintain_list_.size());
  std::vector<uint8_t> action(nlist, kKeep);
  const int nblocks = static_cast<int>(maintain_blocks_.size());
  int outliers = 0, free_space = 0, lost_stable = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : outliers, free_space, lost_stable)
  for (int bi = 0; bi < nblocks; ++bi) {
    bool has_unstable = false;
    for (int k = maintain_begin_[bi]; k < maintain_begin_[bi + 1]; ++k) {
      const int32_t i = maintain_list_[k];
      if (active_.last_frame[i] == frame_index) {
        // Fused or created now: copy the geometry fuse() wrote to hot_ only.
        const HotSurfel& hs = hot_[i];
        active_.px[i] = hs.p[0];
        active_.py[i] = hs.p[1];
        active_.pz[i] = hs.p[2];
        active_.nx[i] = hs.n[0];
        active_.ny[i] = hs.n[1];
        active_.nz[i] = hs.n[2];
        active_.radius_m[i] = hs.radius_m;
        active_.confidence[i] = hs.confidence;
      }
      const bool stable = active_.confidence[i] >= c_stable;
      if (!stable && active_.first_frame[i] < unstable_cut) {
        action[k] = kOutlier;
        ++outliers;
        continue;
      }
      has_unstable |= !stable;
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
          action[k] = kFreeSpace;
          ++free_space;
        } else {
          active_.confidence[i] -= config_.free_space_penalty;
          hot_[i].confidence = active_.confidence[i];
          if (active_.confidence[i] < c_stable) {
            ++lost_stable;
            has_unstable = true;
          }
          if (active_.confidence[i] <= 0.0f) {
            action[k] = kFreeSpace;
            ++free_space;
          }
        }
      }
    }
    blocks_.block(maintain_blocks_[bi]).has_unstable = has_unstable;
  }
  stable_active_ -= static_cast<size_t>(lost_stable);

  // Expired blocks: their unconfirmed surfels are outliers, the rest move
  // to inactive storage (in block order, then the block's order).
  std::vector<int32_t> removed;
  int inactive = 0;
  for (const int32_t b : expired) {
    for (const int32_t i : blocks_.block(b).members) {
      removed.push_back(i);
      if (active_.confidence[i] < c_stable && active_.first_frame[i] < unstable_cut) {
        ++outliers;
        continue;
      }
      ++inactive;
    }
  }
  stats->removed_outliers = outliers;
  stats->removed_free_space = free_space;
  stats->moved_inactive = inactive;
  if (removed.empty() && outliers + free_space == 0) return;
  inactive_.reserveFor(inactive_.size() + inactive);
  for (const int32_t i : removed) {
    if (active_.confidence[i] < c_stable && active_.first_frame[i] < unstable_cut) continue;
    inactive_.append(active_, i);
  }
  for (int k = 0; k < nlist; ++k) {
    if (action[k] != kKeep) removed.push_back(maintain_list_[k]);
  }
  for (const int32_t i : removed) stable_active_ -= active_.confidence[i] >= c_stable;
  std::sort(removed.begin(), removed.end(), std::greater<int32_t>());
  removeActive(removed);
  // Once a fifth of the surfels sit in removed ones' places (their blocks'
  // surfels scattered over the arrays, every access a cache miss), lay the
  // arrays out by block again: amortised, a few moves per removal.
  if (scattered_ > active_.size() / 5 + 4096) reorderByBlock();
  // fuse() resets every claim it made: all entries are unclaimed.
  claims_.resize(active_.size());
  // Surfels that left the active set give their memory back (the inactive
  // arrays grow by a quarter at a time), so the map's memory follows the
  // surfels it holds rather than the most it ever had active.
  active_.fitCapacity();
  if (oversized(hot_)) fitVector(hot_);
  if (oversized(claims_)) fitVector(claims_);
  if (oversized(taken_)) fitVector(taken_);
}

void SurfelMap::correctPoses(const std::map<int, SE3>& corrected_T_W_C, bool defer_inactive) {
  if (corrected_T_W_C.empty()) return;
  finishCorrection();
  std::map<int, SE3> delta;
  for (const auto& kv : corrected_T_W_C) {
    auto it = frame_poses_.find(kv.first);
    if (it == frame_poses_.end()) continue;
    delta[kv.first] = kv.second * it->second.inverse();
    it->second = kv.second;
  }
  if (delta.empty()) return;
  PendingCorrection c;
  c.lo = delta.begin()->first;
  const int hi = delta.rbegin()->first;
  c.Rs.assign(hi - c.lo + 1, Eigen::Matrix3f::Identity());
  c.ts.assign(hi - c.lo + 1, Eigen::Vector3f::Zero());
  c.has.assign(hi - c.lo + 1, 0);
  for (const auto& kv : delta) {
    c.Rs[kv.first - c.lo] = kv.second.rotation().cast<float>();
    c.ts[kv.first - c.lo] = kv.second.translation().cast<float>();
    c.has[kv.first - c.lo] = 1;
  }
  const size_t n = active_.size();
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; ++i) {
    const int f = active_.anchor_frame[i];
    if (!c.applies(f)) continue;
    const Eigen::Matrix3f& R = c.Rs[f - c.lo];
    const Eigen::Vector3f p = R * Eigen::Vector3f(active_.px[i], active_.py[i], active_.pz[i]) + c.ts[f - c.lo];
    const Eigen::Vector3f nn = R * Eigen::Vector3f(active_.nx[i], active_.ny[i], active_.nz[i]);
    active_.px[i] = p.x(); active_.py[i] = p.y(); active_.pz[i] = p.z();
    active_.nx[i] = nn.x(); active_.ny[i] = nn.y(); active_.nz[i] = nn.z();
    HotSurfel& hs = hot_[i];
    hs.p[0] = p.x(); hs.p[1] = p.y(); hs.p[2] = p.z();
    hs.n[0] = nn.x(); hs.n[1] = nn.y(); hs.n[2] = nn.z();
  }
  c.next = 0;
  c.end = inactive_.size();
  pending_ = std::move(c);
  if (!defer_inactive) finishCorrection();
  // Surfels moved out of their blocks: index them again.
  rebuildIndex();
  ++generation_;
}

void SurfelMap::advanceCorrection(size_t count) {
  const PendingCorrection& c = pending_;
  const size_t begin = c.next, end = std::min(c.end, c.next + count);
#pragma omp parallel for schedule(static)
  for (size_t i = begin; i < end; ++i) {
    const int f = inactive_.anchor_frame[i];
    if (!c.applies(f)) continue;
    const Eigen::Matrix3f& R = c.Rs[f - c.lo];
    const Eigen::Vector3f p = R * Eigen::Vector3f(inactive_.px[i], inactive_.py[i], inactive_.pz[i]) + c.ts[f - c.lo];
    const Eigen::Vector3f nn = R * Eigen::Vector3f(inactive_.nx[i], inactive_.ny[i], inactive_.nz[i]);
    inactive_.px[i] = p.x(); inactive_.py[i] = p.y(); inactive_.pz[i] = p.z();
    inactive_.nx[i] = nn.x(); inactive_.ny[i] = nn.y(); inactive_.nz[i] = nn.z();
  }
  pending_.next = end;
  if (pending_.next >= pending_.end) pending_ = PendingCorrection();
}

void SurfelMap::finishCorrection() {
  if (correctionPending() > 0) advanceCorrection(correctionPending());
}

void SurfelMap::inactiveSurfel(size_t i, Eigen::Vector3f* p, Eigen::Vector3f* n) const {
  *p = Eigen::Vector3f(inactive_.px[i], inactive_.py[i], inactive_.pz[i]);
  *n = Eigen::Vector3f(inactive_.nx[i], inactive_.ny[i], inactive_.nz[i]);
  const int f = inactive_.anchor_frame[i];
  if (i >= pending_.next && i < pending_.end && pending_.applies(f)) {
    const Eigen::Matrix3f& R = pending_.Rs[f - pending_.lo];
    *p = R * *p + pending_.ts[f - pending_.lo];
    *n = R * *n;
  }
}

size_t SurfelMap::reactivate(const PinholeCamera& camera, const SE3& T_W_C) {
  finishCorrection();
  const size_t n = inactive_.size();
  if (n == 0) return 0;
  const SE3 T_C_W = T_W_C.inverse();
  const Eigen::Matrix3f R = T_C_W.rotation().cast<float>();
  const Eigen::Vector3f t = T_C_W.translation().cast<float>();
  const Eigen::Vector3f c = T_W_C.translation().cast<float>();
  const float fx = float(camera.fx), fy = float(camera.fy), cx = float(camera.cx), cy = float(camera.cy);
  const float w = float(camera.width), h = float(camera.height);
  std::vector<uint8_t> keep(n, 1);
  size_t moved = 0;
#pragma omp parallel for schedule(static) reduction(+ : moved)
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f p(inactive_.px[i], inactive_.py[i], inactive_.pz[i]);
    const Eigen::Vector3f q = R * p + t;
    if (!(q.z() >= config_.min_depth_m && q.z() <= config_.max_depth_m)) continue;
    const float u = fx * q.x() / q.z() + cx, v = fy * q.y() / q.z() + cy;
    if (!(u >= 0.0f && u < w && v >= 0.0f && v < h)) continue;
    const Eigen::Vector3f nn(inactive_.nx[i], inactive_.ny[i], inactive_.nz[i]);
    if (nn.dot(p - c) >= 0.0f) continue;
    keep[i] = 0;
    ++moved;
  }
  if (moved == 0) return 0;
  const size_t base = active_.size();
  active_.reserveFor(base + moved);
  for (size_t i = 0; i < n; ++i) {
    if (!keep[i]) active_.append(inactive_, i);
  }
  // Out of the inactive storage: from the back, the last surfel takes each
  // moved one's place (no copy of the whole storage).
  size_t size = n;
  for (size_t i = n; i-- > 0;) {
    if (keep[i]) continue;
    if (i != size - 1) inactive_.moveEntry(size - 1, i);
    --size;
  }
  inactive_.resize(n - moved);
  hot_.resize(active_.size());
  for (size_t i = base; i < active_.size(); ++i) {
    HotSurfel& hs = hot_[i];
    hs.p[0] = active_.px[i]; hs.p[1] = active_.py[i]; hs.p[2] = active_.pz[i];
    hs.n[0] = active_.nx[i]; hs.n[1] = active_.ny[i]; hs.n[2] = active_.nz[i];
    hs.radius_m = active_.radius_m[i];
    hs.confidence = active_.confidence[i];
    // Counted as seen now, so that the active window (and a rebuild of the
    // index, which takes the blocks' ages from their surfels) keeps it.
    active_.last_frame[i] = std::max(active_.last_frame[i], last_frame_index_);
    const int32_t b = blocks_.add(static_cast<int32_t>(i), hs.p[0], hs.p[1], hs.p[2]);
    SurfelBlockIndex::Block& blk = blocks_.block(b);
    blk.last_frame = std::max(blk.last_frame, last_frame_index_);
    if (hs.confidence < config_.confidence_stable) {
      blk.has_unstable = true;
    } else {
      ++stable_active_;
    }
  }
  if (taken_.size() < active_.size()) taken_.resize(active_.size(), 0);
  claims_.resize(active_.size(), ~uint64_t(0));
  inactive_.fitCapacity();
  ++generation_;
  return moved;
}

}  // namespace groundfusion
