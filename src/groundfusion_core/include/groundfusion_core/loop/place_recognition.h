// Place recognition and geometric verification for loop closure and
// relocalisation.
//
// A keyframe keeps the PlaceFeatures of its RGB-D image: ORB keypoints and
// descriptors, the 3D point of each keypoint (from the depth image), and a
// small global descriptor of the whole image. A new frame is compared with a
// candidate keyframe in two stages:
//  1. globalSimilarity(): normalised cross-correlation of the global
//     descriptors, a cheap score for ranking or pre-filtering candidates;
//  2. matchPlaces(): ORB matching (Lowe's ratio test and mutual best match),
//     then RANSAC over 3D-3D correspondences with minimal 3-point rigid fits,
//     a least-squares refit on the inliers and the acceptance tests of
//     PlaceRecognitionConfig. Because both images have depth the result is a
//     full metric pose, T_a_b.
//
// Image types follow pinhole_camera.h / rgbd_frame.h: colour CV_8UC3 in RGB
// order, depth CV_32FC1 in metres (0 or NaN invalid). Units: metres, radians,
// pixels. All functions are pure and thread-safe (each call builds its own
// detector and matcher; OpenCV may use its own worker threads inside a call).
// matchPlaces() is deterministic for a given seed.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {

struct PlaceRecognitionConfig {
  // ORB detector (cv::ORB): features kept, pyramid scale and levels, FAST threshold.
  int orb_features = 600;
  double orb_scale_factor = 1.2;
  int orb_levels = 6;
  int orb_fast_threshold = 12;

  /// Lowe's ratio on Hamming distances: best < ratio_test * second best. The
  /// match must also be the mutual best (b's best in a is a's best in b).
  double ratio_test = 0.8;

  int ransac_iterations = 400;
  /// Inlier threshold on the 3D residual |p_a - T_a_b p_b| after the fit:
  /// ransac_inlier_m + ransac_inlier_per_m * z, with z the larger of the
  /// two depths of the correspondence (depth noise grows with range).
  double ransac_inlier_m = 0.03;
  double ransac_inlier_per_m = 0.01;

  /// Acceptance: at least min_inliers inliers, at least min_inlier_ratio of
  /// the matches (with depth on both sides), and inliers (in a's frame)
  /// whose axis-aligned bounding box has a largest extent of at least
  /// min_spread_m (a tight cluster pins the rotation poorly).
  int min_inliers = 25;
  double min_inlier_ratio = 0.25;
  double min_spread_m = 0.3;

  /// Global descriptor: the grey image resized (area averaging) to
  /// descriptor_width x descriptor_height, blurred with a Gaussian of
  /// descriptor_blur_px (sigma, in thumbnail pixels; 0: no blur), then made
  /// zero-mean and unit-norm. The correlation of two thumbnails falls off as
  /// the image shifts by more than about sigma thumbnail pixels: at the
  /// defaults and a Kinect's 58 degree field of view, sigma = 3 is about
  /// 5 degrees of rotation. Less blur discriminates finer but tolerates less
  /// viewpoint change.
  int descriptor_width = 32;
  int descriptor_height = 24;
  double descriptor_blur_px = 3.0;

  /// Keypoint depth: the median of the valid depths of the 3x3 window
  /// around the keypoint, kept only if every one of them lies within
  /// depth_agreement_m of the median (else the keypoint is on a depth edge)
  /// and the median lies in [min_depth_m, max_depth_m].
  float min_depth_m = 0.3f;
  float max_depth_m = 4.0f;
  float depth_agreement_m = 0.03f;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

struct PlaceFeatures {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;                  // CV_8U, one 32-byte ORB row per keypoint
  std::vector<Eigen::Vector3f> points;  // per keypoint, camera frame (metres); NaN when no depth
  std::vector<float> global;            // descriptor_width * descriptor_height floats, row-major

  /// Number of keypoints with a 3D point.
  int pointCount() const;
  /// Heap and object memory held, in bytes.
  size_t bytes() const;
};

/// Features of an RGB-D image: rgb CV_8UC3 (RGB order), depth_m CV_32FC1
/// metres (0 or NaN invalid), both of the size of `camera`. Throws
/// std::invalid_argument on wrong types or sizes, an invalid camera or an
/// invalid config.
PlaceFeatures extractPlaceFeatures(const cv::Mat& rgb, const cv::Mat& depth_m,
                                   const PinholeCamera& camera,
                                   const PlaceRecognitionConfig& config);

/// Normalised cross-correlation of the global descriptors, in [-1, 1]; -1 if
/// either is empty or their sizes differ, 0 if either is constant.
float globalSimilarity(const PlaceFeatures& a, const PlaceFeatures& b);

struct PlaceMatch {
  bool ok = false;
  std::string message;  // why not ok; empty when ok
  SE3 T_a_b;            // pose of b's camera in a's camera frame (p_a = T_a_b * p_b)
  int matches = 0;      // ratio-test + mutual matches with 3D points on both sides
  int inliers = 0;
  double inlier_ratio = 0;  // inliers / matches
  double rmse_m = 0;        // RMS 3D residual of the inliers after the final fit
  double spread_m = 0;      // largest extent of the inliers' bounding box in a's frame
};

/// Matches b against a: descriptor matching, RANSAC with 3-point minimal
/// rigid fits (samples drawn by std::mt19937 seeded with `seed`), then a
/// least-squares refit on all inliers, a second inlier pass and a final
/// refit. T_a_b and the statistics are filled whenever RANSAC found a
/// model, even if the acceptance tests fail (ok == false, message says
/// which). Throws std::invalid_argument for an invalid config.
PlaceMatch matchPlaces(const PlaceFeatures& a, const PlaceFeatures& b,
                       const PlaceRecognitionConfig& config, uint32_t seed = 1);

/// The mutual, ratio-tested descriptor matches (index in a, index in b).
std::vector<std::pair<int, int>> mutualMatches(const PlaceFeatures& a, const PlaceFeatures& b,
                                               const PlaceRecognitionConfig& config);

/// The rotation of b's camera in a's from the keypoints alone, with or
/// without depth: a homography fitted to the matches (RANSAC, 2 px) is the
/// infinite homography K R K^-1 when the matched points are far (a textured
/// wall beyond the depth range), whatever the small translation. False when
/// fewer than min_inliers agree or the homography is not close to a rotation
/// (a near plane).
bool rotationFromFarMatches(const PlaceFeatures& a, const PlaceFeatures& b, const PinholeCamera& camera,
                            const PlaceRecognitionConfig& config, Eigen::Matrix3d* R_a_b, int* inliers);

/// Best rigid transform (no scale) minimising sum_i |dst_i - T src_i|^2
/// (Kabsch, with the determinant fix so that the result is a rotation, never
/// a reflection). False, leaving *T_dst_src unchanged, when the sizes differ,
/// there are fewer than 3 points, or the points are degenerate (collinear or
/// coincident: the rotation about their line is undetermined).
bool fitRigid(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
              SE3* T_dst_src);

}  // namespace groundfusion
