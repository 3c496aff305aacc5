#include "groundfusion_core/loop/loop_closer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/camera/rgbd_frame.h"
#include "groundfusion_core/config/config_reader.h"
#include "groundfusion_core/prediction/model_prediction.h"

namespace groundfusion {

namespace {

constexpr double kDeg = M_PI / 180.0;

// Angle between the optical axes of two camera poses (radians).
double axisAngle(const SE3& a, const SE3& b) {
  const double c = a.rotation().col(2).dot(b.rotation().col(2));
  return std::acos(std::max(-1.0, std::min(1.0, c)));
}

Matrix6d diagonalInformation(double sigma_t, double sigma_r) {
  Matrix6d info = Matrix6d::Zero();
  for (int i = 0; i < 3; ++i) {
    info(i, i) = 1.0 / (sigma_t * sigma_t);
    info(i + 3, i + 3) = 1.0 / (sigma_r * sigma_r);
  }
  return info;
}

}  // namespace

void LoopClosureConfig::validate() const {
  auto fail = [](const std::string& w) { throw std::invalid_argument("LoopClosureConfig: " + w); };
  auto positive = [&](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) fail(std::string(name) + " must be > 0, got " + std::to_string(v));
  };
  auto nonneg = [&](double v, const char* name) {
    if (!(v >= 0.0) || !std::isfinite(v)) fail(std::string(name) + " must be >= 0, got " + std::to_string(v));
  };
  nonneg(keyframe_distance_m, "keyframe_distance_m");
  nonneg(keyframe_angle_deg, "keyframe_angle_deg");
  if (keyframe_distance_m == 0.0 && keyframe_angle_deg == 0.0) {
    fail("keyframe_distance_m and keyframe_angle_deg are both 0 (every frame a keyframe)");
  }
  if (max_keyframes < 1) fail("max_keyframes must be >= 1");
  nonneg(redundant_distance_m, "redundant_distance_m");
  nonneg(redundant_angle_deg, "redundant_angle_deg");
  nonneg(min_travel_m, "min_travel_m");
  positive(gate_radius_m, "gate_radius_m");
  nonneg(gate_drift, "gate_drift");
  if (!(gate_angle_deg > 0.0 && gate_angle_deg <= 180.0)) fail("gate_angle_deg must be in (0, 180]");
  if (max_candidates < 1) fail("max_candidates must be >= 1");
  if (min_keyframes_between_loops < 0) fail("min_keyframes_between_loops must be >= 0");
  positive(dense_max_rmse_m, "dense_max_rmse_m");
  if (!(dense_min_inlier_ratio >= 0.0 && dense_min_inlier_ratio <= 1.0)) {
    fail("dense_min_inlier_ratio must be in [0, 1]");
  }
  positive(dense_max_shift_m, "dense_max_shift_m");
  positive(dense_max_shift_deg, "dense_max_shift_deg");
  nonneg(dense_restart_m, "dense_restart_m");
  nonneg(dense_restart_deg, "dense_restart_deg");
  if (dense_restart_m == 0.0 && dense_restart_deg == 0.0) fail("dense_restart_m and dense_restart_deg are both 0");
  positive(dense_agree_m, "dense_agree_m");
  positive(dense_agree_deg, "dense_agree_deg");
  positive(edge_sigma_m, "edge_sigma_m");
  nonneg(edge_drift, "edge_drift");
  positive(edge_sigma_deg, "edge_sigma_deg");
  nonneg(edge_drift_per_rad, "edge_drift_per_rad");
  nonneg(edge_drift_deg_per_m, "edge_drift_deg_per_m");
  positive(loop_sigma_m, "loop_sigma_m");
  positive(loop_sigma_deg, "loop_sigma_deg");
  if (relocalise_candidates < 1) fail("relocalise_candidates must be >= 1");
  if (!(relocalise_min_similarity >= -1.0 && relocalise_min_similarity <= 1.0)) {
    fail("relocalise_min_similarity must be in [-1, 1]");
  }
  place.validate();
  graph.validate();
}

void readLoopClosureConfig(ConfigReader& r, LoopClosureConfig* c) {
  r.get("enabled", &c->enabled);
  r.get("background", &c->background);
  r.get("keyframe_distance_m", &c->keyframe_distance_m);
  r.get("keyframe_angle_deg", &c->keyframe_angle_deg);
  r.get("max_keyframes", &c->max_keyframes);
  r.get("redundant_distance_m", &c->redundant_distance_m);
  r.get("redundant_angle_deg", &c->redundant_angle_deg);
  r.get("min_travel_m", &c->min_travel_m);
  r.get("gate_radius_m", &c->gate_radius_m);
  r.get("gate_drift", &c->gate_drift);
  r.get("gate_angle_deg", &c->gate_angle_deg);
  r.get("max_candidates", &c->max_candidates);
  r.get("min_keyframes_between_loops", &c->min_keyframes_between_loops);
  r.get("dense_max_rmse_m", &c->dense_max_rmse_m);
  r.get("dense_min_inlier_ratio", &c->dense_min_inlier_ratio);
  r.get("dense_max_shift_m", &c->dense_max_shift_m);
  r.get("dense_max_shift_deg", &c->dense_max_shift_deg);
  r.get("dense_without_features", &c->dense_without_features);
  r.get("dense_restart_m", &c->dense_restart_m);
  r.get("dense_restart_deg", &c->dense_restart_deg);
  r.get("dense_agree_m", &c->dense_agree_m);
  r.get("dense_agree_deg", &c->dense_agree_deg);
  r.get("edge_sigma_m", &c->edge_sigma_m);
  r.get("edge_drift", &c->edge_drift);
  r.get("edge_sigma_deg", &c->edge_sigma_deg);
  r.get("edge_drift_per_rad", &c->edge_drift_per_rad);
  r.get("edge_drift_deg_per_m", &c->edge_drift_deg_per_m);
  r.get("loop_sigma_m", &c->loop_sigma_m);
  r.get("loop_sigma_deg", &c->loop_sigma_deg);
  r.get("planar_prior", &c->planar_prior);
  r.get("relocalise_candidates", &c->relocalise_candidates);
  r.get("relocalise_min_similarity", &c->relocalise_min_similarity);
  r.get("orb_features", &c->place.orb_features);
  r.get("min_inliers", &c->place.min_inliers);
  r.get("min_inlier_ratio", &c->place.min_inlier_ratio);
  r.get("ransac_inlier_m", &c->place.ransac_inlier_m);
  r.get("loop_loss_scale", &c->graph.loop_loss_scale);
  r.get("outlier_chi2", &c->graph.outlier_chi2);
  r.check([&] { c->validate(); });
}

// A node of the graph and, while within max_keyframes, what recognising and
// verifying its place needs.
struct LoopCloser::Keyframe {
  int node = -1;
  int frame_index = -1;
  double timestamp_s = 0.0;
  double travel_m = 0.0;      // camera path length when it was made
  bool has_features = false;
  PlaceFeatures features;
  // Half resolution, stored compactly: depth in millimetres (CV_16UC1, 0 =
  // none), intensity in 1/255 (CV_8UC1); depthHalf() / intensityHalf() give
  // the metres and [0, 1] images the tracker takes.
  cv::Mat depth_half_mm;
  cv::Mat intensity_half_u8;
  void setImages(const cv::Mat& depth_half_m, const cv::Mat& intensity_half) {
    depth_half_m.convertTo(depth_half_mm, CV_16UC1, 1000.0);
    intensity_half.convertTo(intensity_half_u8, CV_8UC1, 255.0);
  }
  cv::Mat depthHalf() const {
    cv::Mat d;
    depth_half_mm.convertTo(d, CV_32FC1, 0.001);
    return d;
  }
  cv::Mat intensityHalf() const {
    cv::Mat i;
    intensity_half_u8.convertTo(i, CV_32FC1, 1.0 / 255.0);
    return i;
  }
  std::string error;          // why it has no features although it had images
  void dropImages() {
    features = PlaceFeatures();
    depth_half_mm.release();
    intensity_half_u8.release();
    has_features = false;
  }
  size_t bytes() const {
    return features.bytes() + depth_half_mm.total() * depth_half_mm.elemSize() +
           intensity_half_u8.total() * intensity_half_u8.elemSize();
  }
};

struct LoopCloser::Job {
  int node = -1;
  int frame_index = -1;
  double timestamp_s = 0.0;
  double travel_m = 0.0;
  SE3 T_prev_node;            // motion from the previous node (identity for the first)
  SE3 T_W_C;                  // the caller's pose (used for the first node)
  cv::Mat rgb, depth;         // full resolution (empty: node without features)
  bool has_normal = false;
  Eigen::Vector3d normal_W = Eigen::Vector3d::Zero();
};

LoopCloser::LoopCloser(const LoopClosureConfig& config, const PinholeCamera& camera,
                       const DenseTrackerConfig& tracker)
    : config_(config), camera_(camera), refine_config_(tracker), graph_(config.graph) {
  config_.validate();
  // Dense refinement on half-resolution keyframes: every pixel, from a
  // RANSAC estimate that may be some centimetres and degrees off.
  refine_config_.level0_stride = 1;
  refine_config_.level1_stride = 1;
  refine_config_.level0_final_full = false;
  refine_config_.max_motion_translation_m = 1.0;
  refine_config_.max_motion_rotation_rad = 1.0;
  refine_config_.min_inliers = 300;
  refine_config_.validate();
  if (config_.background) worker_ = std::thread([this] { workerLoop(); });
}

LoopCloser::~LoopCloser() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

int LoopCloser::nodeOf(int frame_index) const {
  auto it = std::upper_bound(node_first_frame_.begin(), node_first_frame_.end(), frame_index);
  if (it == node_first_frame_.begin()) return -1;
  return static_cast<int>(it - node_first_frame_.begin()) - 1;
}

LoopFrameInfo LoopCloser::addFrame(int frame_index, double timestamp_s, const SE3& T_W_C, const cv::Mat& rgb,
                                   const cv::Mat& depth_m, const Eigen::Vector3d* floor_normal_W) {
  LoopFrameInfo info;
  if (has_last_frame_) travel_m_ += translationDistance(last_frame_pose_, T_W_C);
  last_frame_pose_ = T_W_C;
  has_last_frame_ = true;
  const bool first = node_first_frame_.empty();
  if (!first) {
    const bool far = translationDistance(last_node_pose_, T_W_C) >= config_.keyframe_distance_m;
    const bool turned = rotationDistance(last_node_pose_, T_W_C) >= config_.keyframe_angle_deg * kDeg;
    if ((!far || config_.keyframe_distance_m == 0.0) && (!turned || config_.keyframe_angle_deg == 0.0)) {
      info.node = static_cast<int>(node_first_frame_.size()) - 1;
      return info;
    }
  }
  Job job;
  job.node = static_cast<int>(node_first_frame_.size());
  job.frame_index = frame_index;
  job.timestamp_s = timestamp_s;
  job.travel_m = travel_m_;
  if (!first) {
    job.T_prev_node = last_node_pose_.inverse() * T_W_C;
    job.T_prev_node.normalize();
  }
  job.T_W_C = T_W_C;
  job.rgb = rgb.clone();
  job.depth = depth_m.clone();
  if (floor_normal_W != nullptr) {
    job.has_normal = true;
    job.normal_W = *floor_normal_W;
  }
  node_first_frame_.push_back(frame_index);
  last_node_pose_ = T_W_C;
  info.keyframe = true;
  info.node = job.node;
  if (config_.background) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.push_back(std::move(job));
    }
    cv_.notify_one();
  } else {
    processJob(job);
  }
  return info;
}

void LoopCloser::workerLoop() {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
      if (stop_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
      busy_ = true;
    }
    processJob(job);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      busy_ = false;
    }
    idle_cv_.notify_all();
  }
}

void LoopCloser::waitIdle() {
  if (!config_.background) return;
  std::unique_lock<std::mutex> lock(mutex_);
  idle_cv_.wait(lock, [&] { return jobs_.empty() && !busy_; });
}

std::shared_ptr<LoopCloser::Keyframe> LoopCloser::makeKeyframe(const Job& job) const {
  auto kf = std::make_shared<Keyframe>();
  kf->node = job.node;
  kf->frame_index = job.frame_index;
  kf->timestamp_s = job.timestamp_s;
  kf->travel_m = job.travel_m;
  if (!job.rgb.empty()) {
    // The frame passed the front end's checks; should features still fail,
    // the node is kept without them (the graph's ids follow the caller's).
    try {
      kf->features = extractPlaceFeatures(job.rgb, job.depth, camera_, config_.place);
      kf->setImages(downsampleDepth(job.depth), downsampleIntensity(rgbToIntensity(job.rgb)));
      kf->has_features = true;
    } catch (const std::exception& e) {
      kf->dropImages();
      kf->error = std::string("keyframe features: ") + e.what();
    }
  }
  return kf;
}

// Runs on the worker (or inline): the keyframe's features outside the lock,
// then the graph, the search and the solve.
void LoopCloser::processJob(Job& job) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stats_.keyframes_with_features >= config_.max_keyframes) job.rgb.release();  // a node without images
  }
  std::shared_ptr<Keyframe> kf = makeKeyframe(job);
  job.rgb.release();
  job.depth.release();
  std::lock_guard<std::mutex> data_lock(data_mutex_);
  const int k = job.node;
  if (k == 0) {
    graph_.addNode(job.T_W_C);
    published_pose_.push_back(job.T_W_C);
  } else {
    // Composed poses are kept orthonormal: a correction is computed with
    // their inverse, which is the transpose only for a rotation.
    SE3 T = published_pose_[k - 1] * job.T_prev_node;
    T.normalize();
    graph_.addNode(T);
    published_pose_.push_back(T);
    const double d = job.T_prev_node.translation().norm();
    const double sigma_t = config_.edge_sigma_m + config_.edge_drift * d;
    const double sigma_r = (config_.edge_sigma_deg + config_.edge_drift_deg_per_m * d) * kDeg +
                           config_.edge_drift_per_rad * job.T_prev_node.angle();
    graph_.addEdge(k - 1, k, job.T_prev_node, diagonalInformation(sigma_t, sigma_r), EdgeKind::kSequential);
  }
  if (job.has_normal && config_.planar_prior && !has_normal_) {
    graph_.setPlanarPrior(job.normal_W.normalized(), 0);
    has_normal_ = true;
  }
  keyframes_.push_back(kf);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.keyframes;
    if (kf->has_features) {
      ++stats_.keyframes_with_features;
      stats_.memory_bytes += kf->bytes();
    }
  }
  if (!kf->error.empty()) {
    LoopDetection d;
    d.query_node = k;
    d.query_frame = kf->frame_index;
    d.query_time_s = kf->timestamp_s;
    d.reason = kf->error;
    detections_.push_back(d);
  }
  if (kf->has_features && k - last_loop_node_ >= config_.min_keyframes_between_loops) {
    try {
      searchLoop(k);
    } catch (const std::exception& e) {
      // A failed search or solve costs this loop, never the worker (or the
      // caller's frame, inline): the graph goes back to the published poses.
      for (size_t i = 0; i < published_pose_.size(); ++i) graph_.setPose(static_cast<int>(i), published_pose_[i]);
      LoopDetection d;
      d.query_node = k;
      d.query_frame = kf->frame_index;
      d.query_time_s = kf->timestamp_s;
      d.reason = std::string("loop search failed: ") + e.what();
      detections_.push_back(d);
    }
  }
  // A keyframe whose place an older one already holds (a later pass over the
  // same path) keeps its node but gives its images back, once searched: the
  // keyframes' memory follows the space mapped, not the distance driven.
  if (kf->has_features) {
    const SE3 T_k = graph_.pose(k);
    for (int j = 0; j + 1 < k; ++j) {
      const Keyframe& o = *keyframes_[j];
      if (!o.has_features || kf->travel_m - o.travel_m < config_.min_travel_m) continue;
      const SE3 T_j = graph_.pose(j);
      if (translationDistance(T_j, T_k) < config_.redundant_distance_m &&
          axisAngle(T_j, T_k) < config_.redundant_angle_deg * kDeg) {
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.memory_bytes -= kf->bytes();
        --stats_.keyframes_with_features;
        ++stats_.keyframes_redundant;
        kf->dropImages();
        break;
      }
    }
  }
}

bool LoopCloser::refine(const Keyframe& q, const Keyframe& m, const SE3& init, SE3* T_m_q,
                        LoopDetection* d) const {
  // The query's half-resolution frame tracked against the match keyframe's
  // depth and intensity (its camera = the world here).
  const PinholeCamera cam = camera_.level(1);
  const int levels = refine_config_.num_levels;
  ModelPrediction ref;
  ref.camera = cam;
  ref.depth = m.depthHalf();
  ref.vertices = depthToVertexMap(ref.depth, cam);
  ref.normals = vertexToNormalMap(ref.vertices);
  ref.intensity = m.intensityHalf();
  ref.valid_pixels = cv::countNonZero(ref.depth > 0.0f);
  if (ref.valid_pixels == 0) {
    d->reason = "dense: the match keyframe has no depth";
    return false;
  }
  std::vector<PredictionLevel> pyramid;
  try {
    pyramid = buildPredictionPyramid(ref, levels);
  } catch (const std::exception& e) {
    d->reason = std::string("dense: ") + e.what();
    return false;
  }
  const TrackingFrame frame = buildTrackingFrame(q.depthHalf(), q.intensityHalf(), cam, levels);
  const DenseTracker tracker(refine_config_);
  const TrackingResult tr = tracker.track(frame, pyramid, SE3(), init);
  d->dense_rmse_m = tr.health.icp_rmse_m;
  if (!tr.ok()) {
    d->reason = "dense: " + tr.message;
    return false;
  }
  std::ostringstream why;
  why.precision(3);
  if (tr.health.icp_rmse_m > config_.dense_max_rmse_m) {
    why << "dense: residual " << tr.health.icp_rmse_m << " m above " << config_.dense_max_rmse_m;
  } else if (tr.health.icp_inlier_ratio < config_.dense_min_inlier_ratio) {
    why << "dense: " << tr.health.icp_inlier_ratio << " of the pixels agree, below "
        << config_.dense_min_inlier_ratio;
  }
  if (!why.str().empty()) {
    d->reason = why.str();
    return false;
  }
  *T_m_q = tr.T_W_C;
  return true;
}

bool LoopCloser::verify(const Keyframe& q, const Keyframe& m, const SE3* prior, LoopDetection* d) const {
  const PlaceMatch pm = matchPlaces(m.features, q.features, config_.place, 1u + q.node * 7919u + m.node);
  d->inliers = pm.inliers;
  if (pm.ok) {
    SE3 T;
    if (!refine(q, m, pm.T_a_b, &T, d)) return false;
    if (translationDistance(T, pm.T_a_b) > config_.dense_max_shift_m ||
        rotationDistance(T, pm.T_a_b) > config_.dense_max_shift_deg * kDeg) {
      std::ostringstream why;
      why.precision(3);
      why << "dense: moved " << translationDistance(T, pm.T_a_b) << " m / "
          << rotationDistance(T, pm.T_a_b) / kDeg << " deg from the features' estimate";
      d->reason = why.str();
      return false;
    }
    d->T_match_query = T;
    return true;
  }
  if (prior == nullptr || !config_.dense_without_features) {
    d->reason = "features: " + pm.message;
    return false;
  }
  // Too few features with depth: dense from the graph's estimate (its
  // rotation replaced by the far keypoints' when they give one: drift is
  // mostly heading), and again from a start moved off it; both must pass and
  // agree.
  d->dense_only = true;
  SE3 start = *prior;
  Eigen::Matrix3d R_m_q;
  int rot_inliers = 0;
  if (rotationFromFarMatches(m.features, q.features, camera_, config_.place, &R_m_q, &rot_inliers)) {
    start = SE3(R_m_q, prior->translation());
    d->inliers = rot_inliers;
  }
  SE3 a, b;
  if (!refine(q, m, start, &a, d)) {
    d->reason = "features: " + pm.message + "; " + d->reason;
    return false;
  }
  const SE3 moved = start * SE3(so3Exp(Eigen::Vector3d(0.0, config_.dense_restart_deg * kDeg, 0.0)),
                                    Eigen::Vector3d(config_.dense_restart_m, 0.0, 0.0));
  if (!refine(q, m, moved, &b, d)) {
    d->reason = "features: " + pm.message + "; second dense start: " + d->reason;
    return false;
  }
  if (translationDistance(a, b) > config_.dense_agree_m || rotationDistance(a, b) > config_.dense_agree_deg * kDeg) {
    std::ostringstream why;
    why.precision(3);
    why << "features: " << pm.message << "; the two dense starts ended " << translationDistance(a, b) << " m / "
        << rotationDistance(a, b) / kDeg << " deg apart";
    d->reason = why.str();
    return false;
  }
  d->T_match_query = a;
  return true;
}

bool LoopCloser::searchLoop(int q) {
  const Keyframe& query = *keyframes_[q];
  const SE3 T_q = graph_.pose(q);
  struct Candidate {
    int node;
    float similarity;
  };
  std::vector<Candidate> cands;
  for (int j = 0; j < q; ++j) {
    const Keyframe& kj = *keyframes_[j];
    if (!kj.has_features) continue;
    const double travel = query.travel_m - kj.travel_m;
    if (travel < config_.min_travel_m) continue;
    const SE3 T_j = graph_.pose(j);
    if (translationDistance(T_j, T_q) > config_.gate_radius_m + config_.gate_drift * travel) continue;
    if (axisAngle(T_j, T_q) > config_.gate_angle_deg * kDeg) continue;
    cands.push_back({j, globalSimilarity(kj.features, query.features)});
  }
  std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
    return a.similarity > b.similarity || (a.similarity == b.similarity && a.node < b.node);
  });
  if (cands.size() > static_cast<size_t>(config_.max_candidates)) cands.resize(config_.max_candidates);
  for (const Candidate& c : cands) {
    const Keyframe& m = *keyframes_[c.node];
    LoopDetection d;
    d.query_node = q;
    d.match_node = c.node;
    d.query_frame = query.frame_index;
    d.match_frame = m.frame_index;
    d.query_time_s = query.timestamp_s;
    d.match_time_s = m.timestamp_s;
    d.similarity = c.similarity;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.candidates_verified;
    }
    const SE3 estimated = graph_.pose(c.node).inverse() * T_q;
    const bool ok = verify(query, m, &estimated, &d);
    if (ok) {
      d.correction_m = translationDistance(estimated, d.T_match_query);
      const double travel = query.travel_m - m.travel_m;
      if (d.correction_m > config_.gate_radius_m + config_.gate_drift * travel) {
        d.reason = "the correction exceeds the drift gate";
        detections_.push_back(d);
        continue;
      }
      const size_t edge = graph_.edges().size();
      graph_.addEdge(c.node, q, d.T_match_query,
                     diagonalInformation(config_.loop_sigma_m, config_.loop_sigma_deg * kDeg), EdgeKind::kLoop);
      const PoseGraphSummary s = graph_.optimize();
      const bool kept = s.ok && graph_.edges()[edge].enabled;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.last_optimise_ms = s.solve_ms;
        ++(kept ? stats_.loops_accepted : stats_.loops_rejected_by_graph);
      }
      if (kept) {
        d.accepted = true;
        last_loop_node_ = q;
        detections_.push_back(d);
        publish(s);
        return true;
      }
      d.rejected_by_graph = true;
      d.reason = s.ok ? "rejected by the pose graph's outlier test" : "pose graph: " + s.message;
      detections_.push_back(d);
      // Back to the poses the caller has (the solve without the edge may
      // still have moved them by rounding).
      for (size_t i = 0; i < published_pose_.size(); ++i) graph_.setPose(static_cast<int>(i), published_pose_[i]);
      return false;
    }
    detections_.push_back(d);
  }
  return false;
}

void LoopCloser::publish(const PoseGraphSummary& summary) {
  LoopCorrection c;
  c.summary = summary;
  const size_t n = graph_.numNodes();
  c.delta.resize(n);
  c.before = published_pose_;
  for (size_t i = 0; i < n; ++i) {
    const SE3 T = graph_.pose(static_cast<int>(i));
    c.delta[i] = T * published_pose_[i].inverse();
    c.delta[i].normalize();
    c.max_shift_m = std::max(c.max_shift_m, translationDistance(T, published_pose_[i]));
    published_pose_[i] = T;
  }
  for (const auto& e : graph_.edges()) c.loop_edges += e.kind == EdgeKind::kLoop && e.enabled;
  std::lock_guard<std::mutex> lock(mutex_);
  c.version = ++published_version_;
  ready_.push_back(std::move(c));
}

bool LoopCloser::takeCorrection(LoopCorrection* out) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (ready_.empty()) return false;
  *out = std::move(ready_.front());
  ready_.pop_front();
  taken_version_ = out->version;
  ++stats_.corrections;
  // The caller's last node moves with its correction.
  const SE3 d = frameDelta(*out, node_first_frame_.empty() ? 0 : node_first_frame_.back());
  last_node_pose_ = d * last_node_pose_;
  last_node_pose_.normalize();
  last_frame_pose_ = d * last_frame_pose_;
  return true;
}

SE3 LoopCloser::frameDelta(const LoopCorrection& c, int frame_index) const {
  if (c.delta.empty()) return SE3();
  const int node = nodeOf(frame_index);
  if (node < 0) return c.delta.front();
  if (static_cast<size_t>(node) >= c.delta.size()) return c.delta.back();
  return c.delta[node];
}

bool LoopCloser::relocalise(const cv::Mat& rgb, const cv::Mat& depth_m, double timestamp_s, SE3* T_W_C,
                            LoopDetection* detection) {
  Keyframe q;
  q.timestamp_s = timestamp_s;
  q.features = extractPlaceFeatures(rgb, depth_m, camera_, config_.place);
  q.setImages(downsampleDepth(depth_m), downsampleIntensity(rgbToIntensity(rgb)));
  q.has_features = true;
  LoopDetection best;
  best.query_time_s = timestamp_s;
  best.reason = "no keyframe is similar enough";
  std::lock_guard<std::mutex> data_lock(data_mutex_);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.relocalisation_attempts;
    if (!ready_.empty()) {
      best.reason = "a correction is waiting to be taken";
      if (detection) *detection = best;
      return false;
    }
  }
  std::vector<std::pair<float, int>> ranked;
  for (size_t j = 0; j < keyframes_.size(); ++j) {
    if (!keyframes_[j]->has_features) continue;
    const float s = globalSimilarity(keyframes_[j]->features, q.features);
    if (s >= config_.relocalise_min_similarity) ranked.push_back({s, static_cast<int>(j)});
  }
  std::sort(ranked.begin(), ranked.end(),
            [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
  if (ranked.size() > static_cast<size_t>(config_.relocalise_candidates)) ranked.resize(config_.relocalise_candidates);
  for (const auto& r : ranked) {
    const Keyframe& m = *keyframes_[r.second];
    LoopDetection d;
    d.match_node = m.node;
    d.match_frame = m.frame_index;
    d.match_time_s = m.timestamp_s;
    d.query_time_s = timestamp_s;
    d.similarity = r.first;
    if (verify(q, m, nullptr, &d)) {
      d.accepted = true;
      *T_W_C = graph_.pose(m.node) * d.T_match_query;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++stats_.relocalisations;
      }
      detections_.push_back(d);
      if (detection) *detection = d;
      return true;
    }
    best = d;
  }
  if (detection) *detection = best;
  return false;
}

LoopClosureStats LoopCloser::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

std::vector<LoopDetection> LoopCloser::detections() const {
  std::lock_guard<std::mutex> data_lock(data_mutex_);
  return detections_;
}

std::vector<std::pair<int, SE3>> LoopCloser::nodePoses() const {
  std::lock_guard<std::mutex> data_lock(data_mutex_);
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::pair<int, SE3>> out;
  // The poses the caller has: those of the corrections it took.
  std::vector<SE3> poses = published_pose_;
  for (size_t v = ready_.size(); v-- > 0;) {
    const LoopCorrection& c = ready_[v];
    for (size_t i = 0; i < poses.size(); ++i) {
      const SE3& d = i < c.delta.size() ? c.delta[i] : c.delta.back();
      poses[i] = d.inverse() * poses[i];
    }
  }
  for (size_t i = 0; i < poses.size() && i < keyframes_.size(); ++i) {
    out.push_back({keyframes_[i]->frame_index, poses[i]});
  }
  return out;
}

}  // namespace groundfusion
