#include "groundfusion_sim/kinect_model.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "groundfusion_sim/noise_hash.h"

namespace groundfusion {
namespace sim {

const float* normalQuantileTable() {
  static const std::vector<float> table = [] {
    std::vector<float> t(kNormalTableSize);
    for (int i = 0; i < kNormalTableSize; ++i) {
      const double p = (i + 0.5) / kNormalTableSize;
      // Solve Phi(x) = p by bisection, Phi(x) = erfc(-x / sqrt(2)) / 2.
      double lo = -10.0, hi = 10.0;
      for (int k = 0; k < 100; ++k) {
        const double mid = 0.5 * (lo + hi);
        if (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p) lo = mid; else hi = mid;
      }
      t[i] = static_cast<float>(0.5 * (lo + hi));
    }
    return t;
  }();
  return table.data();
}

double axialSigma(const DepthNoiseConfig& c, double z, double theta) {
  double s = c.sigma_a_m + c.sigma_b_per_m * (z - c.sigma_z0_m) * (z - c.sigma_z0_m);
  if (c.angle_term && theta > 0.0) {
    const double t = std::min(theta, M_PI / 2 - 0.05);
    s += 0.0001 / std::sqrt(std::max(z, 1e-3)) * t * t / ((M_PI / 2 - t) * (M_PI / 2 - t));
  }
  return s;
}

double quantizationStep(const DepthNoiseConfig& c, double z) {
  return z * z / (c.disparity_subpixel * c.disparity_focal_px * c.baseline_m);
}

double quantizeDepth(const DepthNoiseConfig& c, double z) {
  if (z <= 0.0) return 0.0;
  const double k = c.disparity_focal_px * c.baseline_m * c.disparity_subpixel;  // z * d_steps
  const double d = std::round(k / z);
  return d > 0.0 ? k / d : 0.0;
}

double preQuantizationSigma(const DepthNoiseConfig& c, double z, double theta) {
  const double s = axialSigma(c, z, theta);
  if (!c.quantization) return s;
  const double q = quantizationStep(c, z);
  // Never below half the total (only matters for unusual settings).
  return std::sqrt(std::max(s * s - q * q / 12.0, 0.25 * s * s));
}

double measureDepth(const DepthNoiseConfig& c, double z, double theta, double gaussian) {
  if (z <= 0.0) return 0.0;
  double m = z;
  if (c.enabled) {
    m = z + preQuantizationSigma(c, z, theta) * gaussian;
    if (c.quantization) m = quantizeDepth(c, m);
  }
  if (m < c.min_range_m || m > c.max_range_m) return 0.0;
  return m;
}

}  // namespace sim
}  // namespace groundfusion
