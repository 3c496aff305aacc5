// Kinect depth model: Nguyen's sigma, the disparity quantisation step, and the
// measured noise of many simulated measurements against the formula.
#include "groundfusion_sim/kinect_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "groundfusion_sim/noise_hash.h"

namespace groundfusion {
namespace sim {
namespace {

double nguyen(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

TEST(KinectModelTest, SigmaAndStepFollowTheFormulas) {
  DepthNoiseConfig c;
  for (double z : {0.5, 1.0, 2.0, 3.0, 4.5}) {
    EXPECT_NEAR(axialSigma(c, z, 0.0), nguyen(z), 1e-12);
    EXPECT_NEAR(quantizationStep(c, z), z * z / (8 * 580 * 0.075), 1e-12);
  }
  // The angle term only adds, and grows towards grazing incidence.
  EXPECT_GT(axialSigma(c, 2.0, 1.2), axialSigma(c, 2.0, 0.6));
  EXPECT_GT(axialSigma(c, 2.0, 0.6), axialSigma(c, 2.0, 0.0));
  c.angle_term = false;
  EXPECT_DOUBLE_EQ(axialSigma(c, 2.0, 1.2), nguyen(2.0));
}

TEST(KinectModelTest, QuantizedDepthsAreOnTheDisparityGrid) {
  DepthNoiseConfig c;
  const double k = 580.0 * 0.075 * 8;
  for (double z = 0.5; z < 4.5; z += 0.0137) {
    const double q = quantizeDepth(c, z);
    const double d = k / q;
    EXPECT_NEAR(d, std::round(d), 1e-6);  // an integer number of 1/8 px steps
    EXPECT_LE(std::abs(q - z), 0.5 * quantizationStep(c, z) * 1.01);
  }
}

// Measured standard deviation of measureDepth() over many samples around z,
// with the true depth spread over several quantisation steps.
double measuredSigma(const DepthNoiseConfig& c, double z, int n, double* mean_error) {
  double s = 0, s2 = 0;
  int valid = 0;
  const double spread = 4.0 * quantizationStep(c, z);
  for (int i = 0; i < n; ++i) {
    const double zt = z + spread * (uniform01(hashKey(11, 1, i)) - 0.5);
    const double g = gaussianFromHash(hashKey(11, 2, i));
    const double m = measureDepth(c, zt, 0.0, g);
    if (m <= 0.0) continue;
    const double e = m - zt;
    s += e;
    s2 += e * e;
    ++valid;
  }
  *mean_error = s / valid;
  return std::sqrt(s2 / valid - (s / valid) * (s / valid));
}

TEST(KinectModelTest, MeasuredSigmaMatchesNguyenWithin10Percent) {
  DepthNoiseConfig c;
  c.angle_term = false;
  for (double z : {1.0, 2.0, 3.0}) {
    SCOPED_TRACE(z);
    double bias = 0.0;
    const double s = measuredSigma(c, z, 200000, &bias);
    // Noise + quantisation together have Nguyen's sigma (kinect_model.h).
    EXPECT_NEAR(s / nguyen(z), 1.0, 0.10) << "measured " << s << " formula " << nguyen(z);
    EXPECT_LT(std::abs(bias), 0.1 * nguyen(z));
    // Without quantisation the Gaussian alone has Nguyen's sigma.
    DepthNoiseConfig nq = c;
    nq.quantization = false;
    const double s_nq = measuredSigma(nq, z, 200000, &bias);
    EXPECT_NEAR(s_nq / nguyen(z), 1.0, 0.10) << "measured " << s_nq;
  }
}

TEST(KinectModelTest, RangeLimitsInvalidate) {
  DepthNoiseConfig c;
  EXPECT_EQ(measureDepth(c, 0.3, 0.0, 0.0), 0.0);
  EXPECT_EQ(measureDepth(c, 5.0, 0.0, 0.0), 0.0);
  EXPECT_GT(measureDepth(c, 2.0, 0.0, 0.0), 0.0);
  c.enabled = false;
  EXPECT_DOUBLE_EQ(measureDepth(c, 2.0, 0.0, 3.0), 2.0);  // exact when disabled
}

TEST(KinectModelTest, TableGaussianHasUnitVariance) {
  double s = 0, s2 = 0;
  const int n = 400000;
  for (int i = 0; i < n; ++i) {
    const double g = tableGaussian21(static_cast<std::uint32_t>(hashKey(5, i)) & 0x1fffffu);
    s += g;
    s2 += g * g;
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(std::sqrt(s2 / n), 1.0, 0.01);
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
