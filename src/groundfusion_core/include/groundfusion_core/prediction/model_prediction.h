// What the map predicts a camera sees: per-pixel vertices, normals, colour
// intensity and depth rendered from the active surfels at a given pose, and the
// image pyramid of that prediction that the tracker aligns against. Produced
// by mapping (SurfelMap::predict) and read by tracking (DenseTracker), it is a
// module of its own so that neither of the two depends on the other.
//
// Units and image types follow pinhole_camera.h: vertices and normals are in
// the coordinates of the predicted camera (T_W_C below), metres; invalid
// pixels hold NaN vertices/normals, depth 0, intensity 0 and index -1.
// Plain data; a const ModelPrediction may be read from any number of threads.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {

/// One level of a predicted (reference) image pyramid.
struct PredictionLevel {
  PinholeCamera camera;
  cv::Mat vertices;   // CV_32FC3, reference camera coordinates, NaN = none
  cv::Mat normals;    // CV_32FC3, unit, facing the camera, NaN = none
  cv::Mat intensity;  // CV_32FC1 in [0, 1]; meaningful where vertices are valid
  cv::Mat grad_x;     // CV_32FC1 d(intensity)/du per pixel, 0 where unknown
  cv::Mat grad_y;     // CV_32FC1 d(intensity)/dv per pixel, 0 where unknown
  /// CV_32FC4 (intensity, grad_x, grad_y, q) per pixel, the photometric
  /// term's bilinear footprint in one record: q = 1 when this pixel and its
  /// right, lower and lower-right neighbours all have a vertex, else 0 (0 in
  /// the last row and column). Filled by buildPredictionPyramid; when empty
  /// (a hand-made level) the tracker derives it with packPhotometric().
  cv::Mat photometric;
};

/// The `photometric` record image of a level from its intensity, gradients
/// and vertices (see PredictionLevel). Throws std::invalid_argument on
/// missing or mismatched images.
cv::Mat packPhotometric(const PredictionLevel& level);

struct ModelPrediction {
  PinholeCamera camera;   // full-resolution camera the prediction was rendered for
  SE3 T_W_C;              // pose of that camera in the world
  int frame_index = -1;   // frame after whose fusion it was rendered
  /// Map generation the index image refers to (SurfelMap::generation()); the
  /// surfel indices are valid only while the map is still at this generation.
  uint64_t map_generation = 0;
  /// Pyramid level of `camera` that the surface images (vertices, normals,
  /// intensity, depth) were rendered at: 0 = full resolution, 1 = half
  /// (renderCamera()). The index image is always at `camera`'s resolution.
  int render_level = 0;
  cv::Mat vertices;       // CV_32FC3, renderCamera()'s size
  cv::Mat normals;        // CV_32FC3, renderCamera()'s size
  cv::Mat intensity;      // CV_32FC1 [0, 1], renderCamera()'s size
  cv::Mat depth;          // CV_32FC1 metres, 0 = no surface, renderCamera()'s size
  /// CV_32SC1 at `camera`'s resolution: active-surfel index of the surfel
  /// whose centre projects to the pixel (point rendering, for fusion's data
  /// association; of several on the nearest surface the most confident),
  /// -1 = none.
  cv::Mat index;
  int valid_pixels = 0;   // pixels of the surface images with a predicted surface
  /// Surfels the renderer considered: those of the map's blocks in the view
  /// frustum (the cost of the prediction follows it, not the map's size).
  size_t candidates = 0;

  bool empty() const { return vertices.empty() || valid_pixels == 0; }
  /// The camera of the surface images: camera.level(render_level).
  PinholeCamera renderCamera() const { return camera.level(render_level); }
  /// Fraction of the surface images' pixels with a predicted surface.
  double validFraction() const {
    return vertices.empty() ? 0.0 : static_cast<double>(valid_pixels) / vertices.total();
  }
};

/// Builds `levels` reference levels (level l for the frame's pyramid level l,
/// 0 = full resolution) from a prediction: depth is downsampled edge-aware,
/// normals averaged over valid 2x2 blocks and renormalised, intensity
/// averaged over valid pixels, and the intensity gradients are central
/// differences where both neighbours are valid. The levels finer than the
/// prediction's render_level are the rendered level itself (the same images,
/// its camera): the tracker aligns the frame's finer level against it.
/// Throws std::invalid_argument if the prediction images are malformed.
std::vector<PredictionLevel> buildPredictionPyramid(const ModelPrediction& prediction,
                                                    int levels);

}  // namespace groundfusion
