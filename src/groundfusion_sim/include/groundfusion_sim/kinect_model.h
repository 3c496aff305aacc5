// Kinect v1 depth model: axial noise, disparity quantisation, range limits.
//
// Axial noise (Nguyen, Izadi & Lovell, "Modeling Kinect Sensor Noise for
// Improved 3D Reconstruction and Tracking", 3DIMPVT 2012):
//   sigma(z, theta) = a + b (z - z0)^2 [+ 0.0001 / sqrt(z) * theta^2 / (pi/2 - theta)^2]
// with a = 0.0012 m, b = 0.0019 / m, z0 = 0.4 m, theta the incidence angle.
//
// Quantisation: the Kinect measures disparity d = f_d * b / z in steps of
// 1 / n px (f_d = 580 px, b = 0.075 m, n = 8), so depth comes in steps of
//   dz(z) ~= z^2 / (n * f_d * b)   (2.9 mm at 1 m, 2.6 cm at 3 m, 5.8 cm at 4.5 m).
// Nguyen's sigma was measured on a real, quantising Kinect, so it describes
// the TOTAL error. With quantisation on, the Gaussian added before quantising
// has sigma_n = sqrt(sigma^2 - dz^2 / 12), so that noise plus rounding error
// (uniform over a step for depths spread over several steps) has variance sigma^2.
//
// Pure functions, thread-safe.
#pragma once

#include "groundfusion_sim/scenario.h"

namespace groundfusion {
namespace sim {

/// Nguyen's axial sigma (m) at depth z_m and incidence angle theta_rad.
double axialSigma(const DepthNoiseConfig& c, double z_m, double theta_rad = 0.0);

/// Depth step of the disparity quantisation at z_m (m).
double quantizationStep(const DepthNoiseConfig& c, double z_m);

/// z rounded to the nearest representable depth (nearest disparity step).
double quantizeDepth(const DepthNoiseConfig& c, double z_m);

/// The sigma of the Gaussian added before quantisation (see above); equals
/// axialSigma() when quantisation is off.
double preQuantizationSigma(const DepthNoiseConfig& c, double z_m, double theta_rad = 0.0);

/// One measurement of true depth z_m: noise (standard normal `gaussian`),
/// quantisation, then the range check (0 = invalid). Dropouts are not applied.
double measureDepth(const DepthNoiseConfig& c, double z_m, double theta_rad, double gaussian);

}  // namespace sim
}  // namespace groundfusion
