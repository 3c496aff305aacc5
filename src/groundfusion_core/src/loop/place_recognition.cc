// Place recognition: ORB features with depth, a global image descriptor, and
// RANSAC verification of 3D-3D correspondences. See place_recognition.h.
#include "groundfusion_core/loop/place_recognition.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <string>

namespace groundfusion {

namespace {

void require(bool condition, const char* field, const char* rule) {
  if (!condition) {
    throw std::invalid_argument(std::string("PlaceRecognitionConfig: ") + field + " " + rule);
  }
}

std::string matTypeName(const cv::Mat& m) {
  if (m.empty()) return "an empty matrix";
  static const char* const kDepths[] = {"CV_8U", "CV_8S", "CV_16U", "CV_16S",
                                        "CV_32S", "CV_32F", "CV_64F", "CV_16F"};
  return std::string(kDepths[m.depth()]) + "C" + std::to_string(m.channels());
}

std::string sizeName(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

bool isValidDepth(float d) { return std::isfinite(d) && d > 0.0f; }

// Depth at pixel (u, v) from the 3x3 window around it (see the config's
// comment); NaN when there is none.
float keypointDepth(const cv::Mat& depth_m, float u, float v, const PlaceRecognitionConfig& c) {
  const int cu = static_cast<int>(std::lround(u));
  const int cv_ = static_cast<int>(std::lround(v));
  float samples[9];
  int n = 0;
  for (int y = std::max(cv_ - 1, 0); y <= std::min(cv_ + 1, depth_m.rows - 1); ++y) {
    const float* row = depth_m.ptr<float>(y);
    for (int x = std::max(cu - 1, 0); x <= std::min(cu + 1, depth_m.cols - 1); ++x) {
      if (isValidDepth(row[x])) samples[n++] = row[x];
    }
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (n == 0) return nan;
  // Insertion sort: at most 9 values.
  for (int i = 1; i < n; ++i) {
    const float x = samples[i];
    int j = i;
    for (; j > 0 && samples[j - 1] > x; --j) samples[j] = samples[j - 1];
    samples[j] = x;
  }
  const float median = (n % 2 == 1) ? samples[n / 2] : 0.5f * (samples[n / 2 - 1] + samples[n / 2]);
  if (median - samples[0] > c.depth_agreement_m || samples[n - 1] - median > c.depth_agreement_m) {
    return nan;
  }
  if (median < c.min_depth_m || median > c.max_depth_m) return nan;
  return median;
}

// Zero-mean, unit-norm, blurred thumbnail of the grey image (area averaging
// first, so the blur is applied at thumbnail resolution).
std::vector<float> globalDescriptor(const cv::Mat& grey, const PlaceRecognitionConfig& c) {
  cv::Mat grey_f, small;
  grey.convertTo(grey_f, CV_32F, 1.0 / 255.0);
  cv::resize(grey_f, small, cv::Size(c.descriptor_width, c.descriptor_height), 0, 0,
             cv::INTER_AREA);
  if (c.descriptor_blur_px > 0.0) {
    cv::GaussianBlur(small, small, cv::Size(0, 0), c.descriptor_blur_px, c.descriptor_blur_px,
                     cv::BORDER_REPLICATE);
  }
  std::vector<float> out(static_cast<size_t>(c.descriptor_width) * c.descriptor_height);
  double sum = 0.0;
  for (int y = 0; y < small.rows; ++y) {
    const float* row = small.ptr<float>(y);
    for (int x = 0; x < small.cols; ++x) sum += row[x];
  }
  const double mean = sum / static_cast<double>(out.size());
  double sq = 0.0;
  size_t k = 0;
  for (int y = 0; y < small.rows; ++y) {
    const float* row = small.ptr<float>(y);
    for (int x = 0; x < small.cols; ++x, ++k) {
      const double d = row[x] - mean;
      out[k] = static_cast<float>(d);
      sq += d * d;
    }
  }
  const double norm = std::sqrt(sq);
  // A constant image has no pattern to compare: all zeros (similarity 0).
  const float scale = norm > 1e-9 ? static_cast<float>(1.0 / norm) : 0.0f;
  for (float& x : out) x *= scale;
  return out;
}

void checkFeatures(const PlaceFeatures& f, const char* name) {
  if (f.points.size() != f.keypoints.size() ||
      (!f.descriptors.empty() && static_cast<size_t>(f.descriptors.rows) != f.keypoints.size())) {
    throw std::invalid_argument(std::string("matchPlaces: features ") + name + " have " +
                                std::to_string(f.keypoints.size()) + " keypoints, " +
                                std::to_string(f.descriptors.rows) + " descriptors and " +
                                std::to_string(f.points.size()) + " points");
  }
  if (!f.descriptors.empty() && f.descriptors.type() != CV_8UC1) {
    throw std::invalid_argument(std::string("matchPlaces: descriptors of ") + name +
                                " must be CV_8UC1, got " + matTypeName(f.descriptors));
  }
}

bool finitePoint(const Eigen::Vector3f& p) { return p.allFinite(); }

// Kabsch on the correspondences src[i] -> dst[i] for i in idx.
bool fitRigidIndexed(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                     const std::vector<int>& idx, SE3* T) {
  if (idx.size() < 3) return false;
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cd = Eigen::Vector3d::Zero();
  for (int i : idx) {
    cs += src[i];
    cd += dst[i];
  }
  cs /= static_cast<double>(idx.size());
  cd /= static_cast<double>(idx.size());
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (int i : idx) H += (src[i] - cs) * (dst[i] - cd).transpose();
  if (!H.allFinite()) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  // Rank below 2 (coincident or collinear points on either side) leaves the
  // rotation about the line undetermined.
  if (!(s(0) > 0.0) || s(1) <= 1e-10 * s(0)) return false;
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((V * U.transpose()).determinant() < 0.0) D(2, 2) = -1.0;
  const Eigen::Matrix3d R = V * D * U.transpose();
  *T = SE3(R, cd - R * cs);
  return true;
}

}  // namespace

void PlaceRecognitionConfig::validate() const {
  require(orb_features > 0, "orb_features", "must be > 0");
  require(std::isfinite(orb_scale_factor) && orb_scale_factor > 1.0, "orb_scale_factor",
          "must be > 1");
  require(orb_levels > 0, "orb_levels", "must be > 0");
  require(orb_fast_threshold > 0, "orb_fast_threshold", "must be > 0");
  require(ratio_test > 0.0 && ratio_test <= 1.0, "ratio_test", "must be in (0, 1]");
  require(ransac_iterations > 0, "ransac_iterations", "must be > 0");
  require(std::isfinite(ransac_inlier_m) && ransac_inlier_m > 0.0, "ransac_inlier_m",
          "must be > 0");
  require(std::isfinite(ransac_inlier_per_m) && ransac_inlier_per_m >= 0.0,
          "ransac_inlier_per_m", "must be >= 0");
  require(min_inliers >= 3, "min_inliers", "must be >= 3 (a rigid fit needs 3 points)");
  require(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0, "min_inlier_ratio",
          "must be in [0, 1]");
  require(std::isfinite(min_spread_m) && min_spread_m >= 0.0, "min_spread_m", "must be >= 0");
  require(descriptor_width > 0, "descriptor_width", "must be > 0");
  require(descriptor_height > 0, "descriptor_height", "must be > 0");
  require(std::isfinite(descriptor_blur_px) && descriptor_blur_px >= 0.0, "descriptor_blur_px",
          "must be >= 0");
  require(std::isfinite(min_depth_m) && min_depth_m >= 0.0f, "min_depth_m", "must be >= 0");
  require(std::isfinite(max_depth_m) && max_depth_m > min_depth_m, "max_depth_m",
          "must be > min_depth_m");
  require(std::isfinite(depth_agreement_m) && depth_agreement_m >= 0.0f, "depth_agreement_m",
          "must be >= 0");
}

int PlaceFeatures::pointCount() const {
  int n = 0;
  for (const Eigen::Vector3f& p : points) n += finitePoint(p) ? 1 : 0;
  return n;
}

size_t PlaceFeatures::bytes() const {
  return sizeof(*this) + keypoints.capacity() * sizeof(cv::KeyPoint) +
         (descriptors.empty() ? 0 : descriptors.total() * descriptors.elemSize()) +
         points.capacity() * sizeof(Eigen::Vector3f) + global.capacity() * sizeof(float);
}

PlaceFeatures extractPlaceFeatures(const cv::Mat& rgb, const cv::Mat& depth_m,
                                   const PinholeCamera& camera,
                                   const PlaceRecognitionConfig& config) {
  config.validate();
  camera.validate();
  if (rgb.type() != CV_8UC3 || rgb.empty()) {
    throw std::invalid_argument("extractPlaceFeatures: rgb must be CV_8UC3, got " +
                                matTypeName(rgb));
  }
  if (depth_m.type() != CV_32FC1 || depth_m.empty()) {
    throw std::invalid_argument("extractPlaceFeatures: depth must be CV_32FC1 (metres), got " +
                                matTypeName(depth_m));
  }
  if (rgb.cols != camera.width || rgb.rows != camera.height || depth_m.cols != camera.width ||
      depth_m.rows != camera.height) {
    throw std::invalid_argument("extractPlaceFeatures: rgb " + sizeName(rgb.cols, rgb.rows) +
                                " and depth " + sizeName(depth_m.cols, depth_m.rows) +
                                " must both be the camera's " +
                                sizeName(camera.width, camera.height));
  }

  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);

  PlaceFeatures f;
  cv::Ptr<cv::ORB> orb = cv::ORB::create(config.orb_features,
                                         static_cast<float>(config.orb_scale_factor),
                                         config.orb_levels, /*edgeThreshold=*/31,
                                         /*firstLevel=*/0, /*WTA_K=*/2, cv::ORB::HARRIS_SCORE,
                                         /*patchSize=*/31, config.orb_fast_threshold);
  orb->detectAndCompute(grey, cv::noArray(), f.keypoints, f.descriptors);
  if (f.descriptors.empty()) f.keypoints.clear();

  f.points.resize(f.keypoints.size());
  for (size_t i = 0; i < f.keypoints.size(); ++i) {
    const cv::Point2f& pt = f.keypoints[i].pt;
    const float z = keypointDepth(depth_m, pt.x, pt.y, config);
    if (std::isfinite(z)) {
      f.points[i] = camera.backProject(pt.x, pt.y, z).cast<float>();
    } else {
      f.points[i].setConstant(std::numeric_limits<float>::quiet_NaN());
    }
  }
  f.global = globalDescriptor(grey, config);
  return f;
}

float globalSimilarity(const PlaceFeatures& a, const PlaceFeatures& b) {
  if (a.global.empty() || a.global.size() != b.global.size()) return -1.0f;
  const size_t n = a.global.size();
  double ma = 0.0, mb = 0.0;
  for (size_t i = 0; i < n; ++i) {
    ma += a.global[i];
    mb += b.global[i];
  }
  ma /= static_cast<double>(n);
  mb /= static_cast<double>(n);
  double ab = 0.0, aa = 0.0, bb = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double da = a.global[i] - ma, db = b.global[i] - mb;
    ab += da * db;
    aa += da * da;
    bb += db * db;
  }
  if (!(aa > 0.0) || !(bb > 0.0)) return 0.0f;
  return static_cast<float>(std::clamp(ab / std::sqrt(aa * bb), -1.0, 1.0));
}

bool fitRigid(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
              SE3* T_dst_src) {
  if (src.size() != dst.size() || src.size() < 3 || T_dst_src == nullptr) return false;
  std::vector<int> idx(src.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  return fitRigidIndexed(src, dst, idx, T_dst_src);
}

std::vector<std::pair<int, int>> mutualMatches(const PlaceFeatures& a, const PlaceFeatures& b,
                                               const PlaceRecognitionConfig& config) {
  std::vector<std::pair<int, int>> out;
  if (a.descriptors.empty() || b.descriptors.empty() || a.descriptors.cols != b.descriptors.cols) return out;
  cv::BFMatcher matcher(cv::NORM_HAMMING, false);
  std::vector<std::vector<cv::DMatch>> knn_ba;
  matcher.knnMatch(b.descriptors, a.descriptors, knn_ba, 2);
  std::vector<cv::DMatch> best_ab;
  matcher.match(a.descriptors, b.descriptors, best_ab);
  for (size_t ib = 0; ib < knn_ba.size(); ++ib) {
    const std::vector<cv::DMatch>& k = knn_ba[ib];
    if (k.empty()) continue;
    if (k.size() >= 2 && !(k[0].distance < config.ratio_test * k[1].distance)) continue;
    const int ia = k[0].trainIdx;
    if (best_ab[ia].trainIdx != static_cast<int>(ib)) continue;
    out.push_back({ia, static_cast<int>(ib)});
  }
  return out;
}

bool rotationFromFarMatches(const PlaceFeatures& a, const PlaceFeatures& b, const PinholeCamera& camera,
                            const PlaceRecognitionConfig& config, Eigen::Matrix3d* R_a_b, int* inliers) {
  *inliers = 0;
  const std::vector<std::pair<int, int>> m = mutualMatches(a, b, config);
  if (static_cast<int>(m.size()) < config.min_inliers) return false;
  std::vector<cv::Point2f> pa, pb;
  for (const auto& [ia, ib] : m) {
    pa.push_back(a.keypoints[ia].pt);
    pb.push_back(b.keypoints[ib].pt);
  }
  cv::Mat mask;
  const cv::Mat H = cv::findHomography(pb, pa, cv::RANSAC, 2.0, mask, 2000, 0.999);
  if (H.empty()) return false;
  *inliers = cv::countNonZero(mask);
  if (*inliers < config.min_inliers) return false;
  Eigen::Matrix3d He, K = Eigen::Matrix3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) He(r, c) = H.at<double>(r, c);
  }
  K(0, 0) = camera.fx;
  K(1, 1) = camera.fy;
  K(0, 2) = camera.cx;
  K(1, 2) = camera.cy;
  // The infinite homography H = K R_a_b K^-1 up to scale.
  Eigen::Matrix3d R = K.inverse() * He * K;
  const double det = R.determinant();
  if (!(std::abs(det) > 1e-12)) return false;
  R /= std::cbrt(det);
  const Eigen::Matrix3d Ro = orthonormalize(R);
  // A homography of a near plane is not a rotation: refuse what is far from one.
  if ((Ro - R).norm() > 0.05) return false;
  *R_a_b = Ro;
  return true;
}

PlaceMatch matchPlaces(const PlaceFeatures& a, const PlaceFeatures& b,
                       const PlaceRecognitionConfig& config, uint32_t seed) {
  config.validate();
  checkFeatures(a, "a");
  checkFeatures(b, "b");
  PlaceMatch result;
  if (a.descriptors.empty() || b.descriptors.empty()) {
    result.message = "no descriptors (a: " + std::to_string(a.descriptors.rows) +
                     ", b: " + std::to_string(b.descriptors.rows) + ")";
    return result;
  }
  if (a.descriptors.cols != b.descriptors.cols) {
    throw std::invalid_argument("matchPlaces: descriptor widths differ (" +
                                std::to_string(a.descriptors.cols) + " and " +
                                std::to_string(b.descriptors.cols) + " bytes)");
  }

  // Descriptor matching over all keypoints (those without depth still act as
  // distractors in the ratio test), then keep the pairs with 3D on both sides.
  std::vector<Eigen::Vector3d> pa, pb;  // dst (a) and src (b) of each correspondence
  std::vector<double> thr2;             // squared inlier threshold per correspondence
  for (const auto& [ia, ib] : mutualMatches(a, b, config)) {
    const Eigen::Vector3f& qa = a.points[ia];
    const Eigen::Vector3f& qb = b.points[ib];
    if (!finitePoint(qa) || !finitePoint(qb)) continue;
    pa.push_back(qa.cast<double>());
    pb.push_back(qb.cast<double>());
    const double thr = config.ransac_inlier_m +
                       config.ransac_inlier_per_m * std::max<double>(qa.z(), qb.z());
    thr2.push_back(thr * thr);
  }
  const int n = static_cast<int>(pa.size());
  result.matches = n;
  if (n < config.min_inliers) {
    result.message = "too few matches with depth (" + std::to_string(n) + " < min_inliers " +
                     std::to_string(config.min_inliers) + ")";
    return result;
  }

  auto residual2 = [&](const SE3& T, int i) { return (pa[i] - T * pb[i]).squaredNorm(); };
  auto inliersOf = [&](const SE3& T) {
    std::vector<int> in;
    for (int i = 0; i < n; ++i) {
      if (residual2(T, i) <= thr2[i]) in.push_back(i);
    }
    return in;
  };

  // RANSAC with the MSAC score (truncated, threshold-normalised residuals):
  // among models with similar support it prefers the tighter one.
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  const double min_cross = 4.0 * config.ransac_inlier_m * config.ransac_inlier_m;
  SE3 best_T;
  double best_cost = std::numeric_limits<double>::infinity();
  bool have_model = false;
  std::vector<int> sample(3);
  for (int it = 0; it < config.ransac_iterations; ++it) {
    sample[0] = pick(rng);
    do sample[1] = pick(rng); while (sample[1] == sample[0]);
    do sample[2] = pick(rng); while (sample[2] == sample[0] || sample[2] == sample[1]);
    // A rigid motion preserves distances: reject inconsistent triples early.
    bool consistent = true;
    for (int p = 0; p < 3 && consistent; ++p) {
      const int i = sample[p], j = sample[(p + 1) % 3];
      const double da = (pa[i] - pa[j]).norm(), db = (pb[i] - pb[j]).norm();
      consistent = std::fabs(da - db) <= std::sqrt(thr2[i]) + std::sqrt(thr2[j]);
    }
    if (!consistent) continue;
    // Near-collinear triples fix the rotation about their line poorly.
    const double cross =
        (pb[sample[1]] - pb[sample[0]]).cross(pb[sample[2]] - pb[sample[0]]).norm();
    if (cross < min_cross) continue;
    SE3 T;
    if (!fitRigidIndexed(pb, pa, sample, &T)) continue;
    double cost = 0.0;
    for (int i = 0; i < n && cost < best_cost; ++i) {
      cost += std::min(residual2(T, i) / thr2[i], 1.0);
    }
    if (cost < best_cost) {
      best_cost = cost;
      best_T = T;
      have_model = true;
    }
  }
  if (!have_model) {
    result.message = "no consistent, non-degenerate 3-point sample among " + std::to_string(n) +
                     " matches";
    return result;
  }

  // Least-squares refit on the inliers, then re-classify; repeated until the
  // inlier set is stable (at most a few passes).
  SE3 T = best_T;
  std::vector<int> inliers = inliersOf(T);
  for (int pass = 0; pass < 4; ++pass) {
    SE3 refit;
    if (!fitRigidIndexed(pb, pa, inliers, &refit)) break;
    T = refit;
    std::vector<int> next = inliersOf(T);
    const bool stable = next == inliers;
    inliers.swap(next);
    if (stable) break;
  }

  result.T_a_b = T;
  result.inliers = static_cast<int>(inliers.size());
  result.inlier_ratio = static_cast<double>(result.inliers) / n;
  double sq = 0.0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (int i : inliers) {
    sq += residual2(T, i);
    lo = lo.cwiseMin(pa[i]);
    hi = hi.cwiseMax(pa[i]);
  }
  result.rmse_m = inliers.empty() ? 0.0 : std::sqrt(sq / inliers.size());
  result.spread_m = inliers.empty() ? 0.0 : (hi - lo).maxCoeff();

  if (result.inliers < config.min_inliers) {
    result.message = "too few inliers (" + std::to_string(result.inliers) + " < min_inliers " +
                     std::to_string(config.min_inliers) + ")";
  } else if (result.inlier_ratio < config.min_inlier_ratio) {
    result.message = "low inlier ratio (" + std::to_string(result.inlier_ratio) +
                     " < min_inlier_ratio " + std::to_string(config.min_inlier_ratio) + ")";
  } else if (result.spread_m < config.min_spread_m) {
    result.message = "degenerate spread (" + std::to_string(result.spread_m) +
                     " m < min_spread_m " + std::to_string(config.min_spread_m) + ")";
  } else {
    result.ok = true;
  }
  return result;
}

}  // namespace groundfusion
