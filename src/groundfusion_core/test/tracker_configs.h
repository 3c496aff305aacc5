// Tracker configurations and inputs shared by the core tests.
#pragma once

#include <opencv2/core.hpp>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/camera/rgbd_frame.h"
#include "groundfusion_core/prediction/model_prediction.h"
#include "groundfusion_core/tracking/dense_tracker.h"

namespace groundfusion {
namespace test {

/// The photometric term as a fixed-weight sum (w_rgb 0.1) with none of the
/// refinements: no noise ratio, affine brightness, gradient weights, edge
/// band, consistency check or weak-direction weight.
inline DenseTrackerConfig plainPhotometricTracker(DenseTrackerConfig c = DenseTrackerConfig()) {
  c.w_rgb = 0.1;
  c.rgb_weighting = RgbWeighting::kFixed;
  c.rgb_affine = false;
  c.rgb_gradient_scale = 0.0;
  c.rgb_edge_band_px = 0;
  c.rgb_consistency_chi2 = 0.0;
  c.rgb_weak_direction_weight = 0.0;
  return c;
}

/// A prediction taken straight from an exact rendering of frame f at T_W_C
/// (no map involved).
inline ModelPrediction exactPrediction(const RgbdFrame& f, const PinholeCamera& cam, const SE3& T_W_C) {
  ModelPrediction p;
  p.camera = cam;
  p.T_W_C = T_W_C;
  p.depth = f.depth.clone();
  p.vertices = depthToVertexMap(f.depth, cam);
  p.normals = vertexToNormalMap(p.vertices, 0.05f);
  p.intensity = f.intensity.clone();
  p.index = cv::Mat(f.depth.size(), CV_32SC1, cv::Scalar(-1));
  p.valid_pixels = cv::countNonZero(f.depth > 0.0f);
  return p;
}

}  // namespace test
}  // namespace groundfusion
