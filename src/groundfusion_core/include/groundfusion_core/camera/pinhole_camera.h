// Pinhole camera model, image pyramids, and vertex/normal maps.
//
// Images are OpenCV matrices with these types everywhere in the stack:
//  - depth:     CV_32FC1, metres; an invalid pixel is 0 (never NaN: loaders and
//               converters map NaN, inf and negative values to 0).
//  - intensity: CV_32FC1, in [0, 1].
//  - vertices:  CV_32FC3, camera coordinates in metres; invalid = (NaN, NaN, NaN).
//  - normals:   CV_32FC3, unit vectors facing the camera; invalid = NaN.
// Pixel (u, v) has its centre at integer coordinates (TUM / OpenCV convention).
// All functions are pure and thread-safe; the heavier ones use OpenMP.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace groundfusion {

struct PinholeCamera {
  int width = 640;
  int height = 480;
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;

  /// Throws std::invalid_argument naming the bad field (size <= 0, f == 0, ...).
  void validate() const;

  /// The camera for pyramid level `level` (0 = full resolution): each level
  /// halves width and height; coarse pixel u' is centred on fine pixel
  /// 2 u' + 0.5, the centre of the 2x2 block that downsampleDepth and
  /// downsampleIntensity average.
  PinholeCamera level(int level) const;

  Eigen::Vector2d project(const Eigen::Vector3d& p_C) const {
    return Eigen::Vector2d(fx * p_C.x() / p_C.z() + cx, fy * p_C.y() / p_C.z() + cy);
  }
  Eigen::Vector3d backProject(double u, double v, double depth) const {
    return Eigen::Vector3d((u - cx) / fx * depth, (v - cy) / fy * depth, depth);
  }
  /// True if (u, v) lies inside the image (pixel centres within [0, size-1]).
  bool inImage(double u, double v) const {
    return u >= 0.0 && v >= 0.0 && u <= width - 1.0 && v <= height - 1.0;
  }
  Eigen::Matrix3d K() const;
  std::string toString() const;
};

/// Depth halved in size: the mean of the valid pixels of each 2x2 block whose
/// depth is within `max_diff_m` of the block's nearest valid sample (so depth
/// edges are not blurred into phantom surfaces); 0 if none is valid.
cv::Mat downsampleDepth(const cv::Mat& depth, float max_diff_m = 0.1f);

/// Intensity (CV_32FC1) halved in size: the mean of each 2x2 block, centred
/// where PinholeCamera::level() and downsampleDepth put the coarse pixel (a
/// cv::pyrDown image is centred half a fine pixel off, on 2 u', so its
/// intensities would not belong to the vertices of the depth at that pixel).
cv::Mat downsampleIntensity(const cv::Mat& intensity);

/// Edge-preserving smoothing of a depth image (CV_32FC1 metres, 0 = no depth):
/// each valid pixel becomes the mean of the valid pixels within a disc of
/// diameter `diameter_px` (odd; the taps cv::bilateralFilter uses), weighted by
/// exp(-r^2 / 2 sigma_space^2) exp(-dz^2 / 2 sigma_depth^2). Invalid pixels stay
/// 0 and weigh nothing (cv::bilateralFilter averages them in, and spreads depth
/// into holes); the image is mirrored at its border (reflect-101, as
/// cv::bilateralFilter's default). The range weight
/// is a polynomial exp (relative error below 1e-5), so the rows vectorise; both
/// cores (OpenMP).
cv::Mat bilateralFilterDepth(const cv::Mat& depth, int diameter_px, float sigma_depth_m,
                             float sigma_space_px);

/// `levels` images, level 0 the input.
std::vector<cv::Mat> buildDepthPyramid(const cv::Mat& depth, int levels,
                                       float max_diff_m = 0.1f);
std::vector<cv::Mat> buildIntensityPyramid(const cv::Mat& intensity, int levels);

/// Back-projects every valid depth pixel; invalid pixels get NaN vertices.
cv::Mat depthToVertexMap(const cv::Mat& depth, const PinholeCamera& camera);

/// Normals from central differences of the vertex map, oriented towards the
/// camera. NaN where a neighbour is missing or the neighbours are farther than
/// `max_neighbour_dist_m` apart (a depth edge).
cv::Mat vertexToNormalMap(const cv::Mat& vertices, float max_neighbour_dist_m = 0.1f);

}  // namespace groundfusion
