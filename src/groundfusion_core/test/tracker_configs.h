// Tracker configurations shared by the core tests.
#pragma once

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

}  // namespace test
}  // namespace groundfusion
