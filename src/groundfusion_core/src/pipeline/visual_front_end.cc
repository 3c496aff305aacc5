#include "groundfusion_core/pipeline/visual_front_end.h"

#include <chrono>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace groundfusion {
namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string sizeString(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

}  // namespace

const char* toString(FrameStatus status) {
  switch (status) {
    case FrameStatus::kOk: return "ok";
    case FrameStatus::kTrackingFailed: return "tracking_failed";
    case FrameStatus::kInvalidDepth: return "invalid_depth";
    case FrameStatus::kInvalidColour: return "invalid_colour";
    case FrameStatus::kSizeMismatch: return "size_mismatch";
    case FrameStatus::kTimestampOutOfOrder: return "timestamp_out_of_order";
  }
  return "unknown";
}

void VisualFrontEndConfig::validate() const {
  camera.validate();
  tracker.validate();
  map.validate();
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("VisualFrontEndConfig: " + what);
  };
  if (!(min_depth_m >= 0.0f) || !(max_depth_m > min_depth_m)) {
    fail("need 0 <= min_depth_m < max_depth_m");
  }
  if (bilateral_diameter_px < 1 || bilateral_diameter_px > 15 || bilateral_diameter_px % 2 == 0) {
    fail("bilateral_diameter_px must be odd, in [1, 15], got " + std::to_string(bilateral_diameter_px));
  }
  if (!(bilateral_sigma_depth_m > 0.0f)) fail("bilateral_sigma_depth_m must be > 0");
  if (!(bilateral_sigma_space_px > 0.0f)) fail("bilateral_sigma_space_px must be > 0");
  if (min_valid_pixels < 1) fail("min_valid_pixels must be >= 1");
  if (normal_level < 0 || normal_level >= tracker.num_levels) {
    fail("normal_level must be in [0, num_levels - 1]");
  }
  if (fusion_level < 0 || fusion_level >= tracker.num_levels) {
    fail("fusion_level must be in [0, num_levels - 1]");
  }
  if (prediction_level < 0 || prediction_level >= tracker.num_levels || prediction_level > 3) {
    fail("prediction_level must be in [0, min(num_levels - 1, 3)], got " +
         std::to_string(prediction_level));
  }
  const int coarse = 1 << (tracker.num_levels - 1);
  if (camera.width / coarse < 8 || camera.height / coarse < 8) {
    fail("camera too small for " + std::to_string(tracker.num_levels) + " pyramid levels");
  }
}

VisualFrontEnd::VisualFrontEnd(const VisualFrontEndConfig& config)
    : config_(config), tracker_(config.tracker), map_(config.map) {
  config_.validate();
}

void VisualFrontEnd::reset() {
  map_.clear();
  prediction_ = ModelPrediction();
  reference_.clear();
  trajectory_.clear();
  last_pose_ = SE3();
  last_timestamp_s_ = 0.0;
  next_frame_index_ = 0;
  reactivate_after_correction_ = false;
}

PreprocessedFrame VisualFrontEnd::preprocess(const RgbdFrame& frame,
                                                const VisualFrontEndConfig& config) {
  PreprocessedFrame pre;
  // Range-truncated depth (NaN/inf/negative -> 0).
  cv::Mat depth(frame.depth.size(), CV_32FC1);
  int valid = 0;
  const float dmin = config.min_depth_m, dmax = config.max_depth_m;
#pragma omp parallel for schedule(static) reduction(+ : valid)
  for (int y = 0; y < depth.rows; ++y) {
    const float* in = frame.depth.ptr<float>(y);
    float* out = depth.ptr<float>(y);
    for (int x = 0; x < depth.cols; ++x) {
      const float z = in[x];
      const bool ok = std::isfinite(z) && z >= dmin && z <= dmax;
      out[x] = ok ? z : 0.0f;
      valid += ok;
    }
  }
  pre.depth = depth;
  pre.valid_pixels = valid;
  if (valid < config.min_valid_pixels) return pre;
  cv::Mat intensity = frame.intensity.empty() ? rgbToIntensity(frame.rgb) : frame.intensity;
  cv::Mat filtered;
  if (config.bilateral_filter) {
    // Holes stay holes and weigh nothing.
    filtered = bilateralFilterDepth(depth, config.bilateral_diameter_px,
                                    config.bilateral_sigma_depth_m, config.bilateral_sigma_space_px);
  }
  pre.tracking = buildTrackingFrame(filtered.empty() ? depth : filtered, intensity,
                                    config.camera, config.tracker.num_levels, cv::Mat(),
                                    config.normal_level);
  return pre;
}

VisualFrameResult VisualFrontEnd::process(const RgbdFrame& frame, const SE3* T_W_C_guess,
                                       TrackingHook* hook, const ProcessOptions& options) {
  const auto t_start = Clock::now();
  VisualFrameResult res;
  res.timestamp_s = frame.timestamp_s;
  res.T_W_C = T_W_C_guess ? *T_W_C_guess : last_pose_;
  auto reject = [&](FrameStatus status, const std::string& msg) {
    res.map = map_.stats();
    res.status = status;
    res.message = msg;
    res.times.total_ms = msSince(t_start);
    return res;
  };

  // 1. Checks.
  std::string why;
  const FrameStatus check = checkFrame(frame, &why);
  if (check != FrameStatus::kOk) return reject(check, why);

  // 2. Preprocessing.
  const PreprocessedFrame pre = preprocess(frame, config_);
  if (pre.valid_pixels < config_.min_valid_pixels) {
    return reject(FrameStatus::kInvalidDepth,
                  "only " + std::to_string(pre.valid_pixels) + " valid depth pixels in [" +
                      std::to_string(config_.min_depth_m) + ", " +
                      std::to_string(config_.max_depth_m) + "] m, need " +
                      std::to_string(config_.min_valid_pixels));
  }
  res.times.preprocess_ms = msSince(t_start);

  // 3. Tracking.
  const int frame_index = next_frame_index_;
  SE3 pose = res.T_W_C;
  bool fuse = options.fuse;
  float confidence = 1.0f;
  bool failed = false;
  if (frame_index > 0 && options.track && !trackFrame(pre, hook, &pose, &res)) {
    failed = true;
    res.fused_at_guess = res.reference_coverage < options.fuse_failed_below_coverage;
    fuse = res.fused_at_guess;
    confidence = options.fuse_failed_confidence;
  }
  auto accept = [&](bool tracked_ok) {
    acceptFrame(frame.timestamp_s, pose, tracked_ok, &res);
    res.times.total_ms = msSince(t_start);
    return res;
  };
  if (failed && !fuse) return accept(false);  // not placed: map and reference unchanged

  // 4. Fusion (raw depth vertices, filtered normals) and the next prediction.
  if (fuse) fuseFrame(frame, pre, pose, frame_index, confidence, &res);
  if (fuse && reactivate_after_correction_ && map_.correctionPending() == 0) {
    // A loop-closure correction has reached every surfel: the map seen
    // long ago joins the active map where the camera now looks.
    const auto t0 = Clock::now();
    res.reactivated = map_.reactivate(config_.camera, pose);
    reactivate_after_correction_ = false;
    res.times.fusion_ms += msSince(t0);
  }
  if (fuse || options.render || reference_.empty()) {
    const auto t0 = Clock::now();
    renderPrediction(pose, frame_index);
    res.times.prediction_ms = msSince(t0);
  }
  if (!failed) {
    res.status = FrameStatus::kOk;
    res.message = "ok";
  }
  return accept(!failed);
}

FrameStatus VisualFrontEnd::checkImages(const RgbdFrame& frame, std::string* why) const {
  const PinholeCamera& cam = config_.camera;
  if (frame.depth.empty() || frame.depth.type() != CV_32FC1) {
    *why = frame.depth.empty() ? "depth image is empty"
                               : "depth image must be CV_32FC1 metres, got type " +
                                     std::to_string(frame.depth.type());
    return FrameStatus::kInvalidDepth;
  }
  if (frame.depth.cols != cam.width || frame.depth.rows != cam.height) {
    *why = "depth is " + sizeString(frame.depth) + " but the camera is " +
           std::to_string(cam.width) + "x" + std::to_string(cam.height);
    return FrameStatus::kSizeMismatch;
  }
  if (frame.rgb.empty() || frame.rgb.type() != CV_8UC3) {
    *why = frame.rgb.empty() ? "colour image is empty"
                             : "colour image must be CV_8UC3 RGB, got type " +
                                   std::to_string(frame.rgb.type());
    return FrameStatus::kInvalidColour;
  }
  if (frame.rgb.size() != frame.depth.size()) {
    *why = "colour is " + sizeString(frame.rgb) + " but depth is " + sizeString(frame.depth);
    return FrameStatus::kSizeMismatch;
  }
  if (!frame.intensity.empty() &&
      (frame.intensity.type() != CV_32FC1 || frame.intensity.size() != frame.depth.size())) {
    *why = "intensity must be CV_32FC1 of the depth's size, got " + sizeString(frame.intensity) +
           " type " + std::to_string(frame.intensity.type());
    return FrameStatus::kInvalidColour;
  }
  return FrameStatus::kOk;
}

FrameStatus VisualFrontEnd::checkFrame(const RgbdFrame& frame, std::string* why) const {
  const FrameStatus images = checkImages(frame, why);
  if (images != FrameStatus::kOk) return images;
  if (!std::isfinite(frame.timestamp_s)) {
    *why = "timestamp is not finite";
    return FrameStatus::kTimestampOutOfOrder;
  }
  if (next_frame_index_ > 0 && !(frame.timestamp_s > last_timestamp_s_)) {
    std::ostringstream os;
    os.precision(17);
    os << "timestamp " << frame.timestamp_s << " s is not after the previous frame's "
       << last_timestamp_s_ << " s";
    *why = os.str();
    return FrameStatus::kTimestampOutOfOrder;
  }
  return FrameStatus::kOk;
}

bool VisualFrontEnd::trackFrame(const PreprocessedFrame& pre, TrackingHook* hook, SE3* pose,
                                   VisualFrameResult* res) const {
  const auto t0 = Clock::now();
  res->tracked = true;
  res->reference_coverage =
      reference_.empty() ? 0.0
                         : std::min(1.0, prediction_.validFraction() * config_.camera.width *
                                             config_.camera.height / std::max(1, pre.valid_pixels));
  if (reference_.empty()) {
    res->tracking.status = TrackingStatus::kNoPrediction;
    res->tracking.message = "the map predicts nothing at the reference pose";
  } else {
    res->tracking = tracker_.track(pre.tracking, reference_, prediction_.T_W_C, *pose, hook);
  }
  res->times.tracking_ms = msSince(t0);
  if (!res->tracking.ok()) {
    res->status = FrameStatus::kTrackingFailed;
    res->message = std::string("tracking failed (") + toString(res->tracking.status) +
                   "): " + res->tracking.message;
    return false;
  }
  *pose = res->tracking.T_W_C;
  return true;
}

void VisualFrontEnd::fuseFrame(const RgbdFrame& frame, const PreprocessedFrame& pre,
                                  const SE3& pose, int frame_index, float confidence,
                                  VisualFrameResult* res) {
  const auto t0 = Clock::now();
  const TrackingFrame& tf = pre.tracking;
  // Raw (unfiltered) depth at the fusion level, with the filtered normals
  // and the colour of that level.
  const int fl = config_.fusion_level;
  const PinholeCamera fcam = config_.camera.level(fl);
  cv::Mat raw_vertices = tf.vertices[fl];  // the raw depth's pyramid without the filter
  if (config_.bilateral_filter) {
    cv::Mat fdepth = pre.depth;
    for (int l = 0; l < fl; ++l) fdepth = downsampleDepth(fdepth);
    raw_vertices = depthToVertexMap(fdepth, fcam);
  }
  cv::Mat frgb = frame.rgb;
  if (fl > 0) {
    cv::resize(frame.rgb, frgb, cv::Size(fcam.width, fcam.height), 0, 0, cv::INTER_AREA);
  }
  res->fusion = map_.fuse(raw_vertices, tf.normals[fl], frgb, fcam, pose, frame.timestamp_s,
                          frame_index, frame_index > 0 ? &prediction_ : nullptr, confidence);
  res->times.fusion_ms = msSince(t0);
}

void VisualFrontEnd::renderPrediction(const SE3& T_W_C, int frame_index) {
  prediction_ = map_.predict(config_.camera, T_W_C, config_.prediction_level);
  prediction_.frame_index = frame_index;
  reference_ = prediction_.empty()
                   ? std::vector<PredictionLevel>()
                   : buildPredictionPyramid(prediction_, config_.tracker.num_levels);
}

void VisualFrontEnd::acceptFrame(double timestamp_s, const SE3& pose, bool tracked_ok,
                                    VisualFrameResult* res) {
  res->frame_index = next_frame_index_;
  res->T_W_C = pose;
  res->map = map_.stats();
  last_pose_ = pose;
  last_timestamp_s_ = timestamp_s;
  ++next_frame_index_;
  trajectory_.push_back({timestamp_s, pose, tracked_ok});
}

void VisualFrontEnd::renderReference(const SE3& T_W_C) {
  renderPrediction(T_W_C, prediction_.frame_index);
  last_pose_ = T_W_C;
}

void VisualFrontEnd::applyCorrection(const std::function<SE3(int)>& delta_of_frame) {
  std::map<int, SE3> corrected;
  for (const auto& kv : map_.framePoses()) corrected.emplace_hint(corrected.end(), kv.first, delta_of_frame(kv.first) * kv.second);
  // The active surfels move now, the inactive ones over the next frames.
  map_.correctPoses(corrected, true);
  for (size_t i = 0; i < trajectory_.size(); ++i) {
    trajectory_[i].T_W_C = delta_of_frame(static_cast<int>(i)) * trajectory_[i].T_W_C;
  }
  const int last = next_frame_index_ - 1;
  last_pose_ = delta_of_frame(last) * last_pose_;
  const int ref_frame = prediction_.frame_index >= 0 ? prediction_.frame_index : last;
  // The reference is not rendered again (a render is the largest part of a
  // correction's time): the recent surfels it shows moved with the frames
  // around it, so its images, in its camera's coordinates, still hold; only
  // its pose moves. Correcting the active surfels keeps their indices, so its
  // index map still serves fusion's association.
  prediction_.T_W_C = delta_of_frame(ref_frame) * prediction_.T_W_C;
  prediction_.map_generation = map_.generation();
  reactivate_after_correction_ = true;
}

}  // namespace groundfusion
