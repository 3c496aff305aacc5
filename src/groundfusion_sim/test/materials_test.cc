// Procedural materials: range, real detail at the cm scale, low texture for
// paint, and footprint filtering that keeps the mean brightness.
#include "groundfusion_sim/materials.h"

#include <gtest/gtest.h>

#include <cmath>

namespace groundfusion {
namespace sim {
namespace {

Material make(MaterialType type) {
  Material m;
  m.type = type;
  switch (type) {
    case MaterialType::kPaint:
      m.contrast = 0.01;
      m.scale_m = 0.5;
      break;
    case MaterialType::kWood:
      m.scale_m = 0.006;
      m.element_size_m = {1.2, 0.14};
      m.gap_m = 0.002;
      m.contrast = 0.6;
      break;
    case MaterialType::kBrick:
      m.color = {0.58f, 0.26f, 0.18f};
      m.color2 = {0.78f, 0.76f, 0.72f};
      m.scale_m = 0.004;
      m.contrast = 0.35;
      break;
    case MaterialType::kCarpet:
      m.scale_m = 0.004;
      m.contrast = 0.6;
      break;
    case MaterialType::kTiles:
      m.element_size_m = {0.3, 0.3};
      m.gap_m = 0.004;
      m.scale_m = 0.01;
      m.contrast = 0.25;
      break;
    case MaterialType::kPoster:
      m.element_size_m = {0.6, 0.84};
      m.scale_m = 0.015;
      m.contrast = 1.0;
      m.seed = 3;
      break;
    case MaterialType::kNoise:
      m.scale_m = 0.05;
      m.contrast = 0.7;
      break;
    case MaterialType::kChecker:
      m.color = {0.95f, 0.95f, 0.95f};
      m.color2 = {0.05f, 0.05f, 0.05f};
      m.scale_m = 0.05;
      m.element_size_m = {0.45, 0.35};
      break;
  }
  return m;
}

// Mean and standard deviation of the luminance over a patch.
void stats(const Material& m, float s0, float t0, float size, float step, float fp, double* mean,
           double* sd) {
  double s = 0, s2 = 0;
  int n = 0;
  for (float a = 0; a < size; a += step) {
    for (float b = 0; b < size; b += step) {
      float c[3];
      materialAlbedo(m, s0 + a, t0 + b, fp, c);
      const double l = 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
      for (float v : c) {
        EXPECT_GE(v, 0.0f);
        EXPECT_LE(v, 1.0f);
      }
      s += l;
      s2 += l * l;
      ++n;
    }
  }
  *mean = s / n;
  *sd = std::sqrt(std::max(0.0, s2 / n - *mean * *mean));
}

TEST(MaterialsTest, TexturedMaterialsHaveCentimetreDetail) {
  for (MaterialType t : {MaterialType::kWood, MaterialType::kBrick, MaterialType::kCarpet,
                         MaterialType::kTiles, MaterialType::kPoster, MaterialType::kNoise}) {
    SCOPED_TRACE(static_cast<int>(t));
    double mean, sd;
    // A 20 cm patch at 2 mm steps, seen with a 2 mm footprint (about 1 m away).
    stats(make(t), 0.13f, 0.27f, 0.2f, 0.002f, 0.002f, &mean, &sd);
    EXPECT_GT(sd, 0.025) << "too flat";
  }
  double mean, sd;
  stats(make(MaterialType::kPaint), 0.13f, 0.27f, 0.2f, 0.002f, 0.002f, &mean, &sd);
  EXPECT_LT(sd, 0.005) << "paint should be nearly blank";
}

TEST(MaterialsTest, FilteringKeepsTheMeanBrightness) {
  for (MaterialType t : {MaterialType::kWood, MaterialType::kBrick, MaterialType::kCarpet,
                         MaterialType::kTiles, MaterialType::kChecker}) {
    SCOPED_TRACE(static_cast<int>(t));
    double near_mean, far_mean, sd;
    stats(make(t), 0.0f, 0.0f, 1.2f, 0.002f, 0.001f, &near_mean, &sd);
    stats(make(t), 0.0f, 0.0f, 1.2f, 0.002f, 0.03f, &far_mean, &sd);
    EXPECT_NEAR(far_mean, near_mean, 0.04);
  }
}

TEST(MaterialsTest, FilteredLinesIntegrates) {
  EXPECT_FLOAT_EQ(filteredLines(0.005f, 0.0f, 0.1f, 0.01f), 1.0f);
  EXPECT_FLOAT_EQ(filteredLines(0.05f, 0.0f, 0.1f, 0.01f), 0.0f);
  EXPECT_NEAR(filteredLines(0.37f, 1.0f, 0.1f, 0.01f), 0.1f, 1e-6);  // wide filter: duty cycle
  // A filter exactly one period wide sees the duty cycle anywhere.
  for (float x = 0; x < 0.3f; x += 0.0137f) EXPECT_NEAR(filteredLines(x, 0.1f, 0.1f, 0.02f), 0.2f, 1e-4);
  // Half covered.
  EXPECT_NEAR(filteredLines(0.0f, 0.02f, 0.1f, 0.01f), 0.5f, 1e-5);
}

TEST(MaterialsTest, CheckerSquaresAlternate) {
  const Material m = make(MaterialType::kChecker);
  float a[3], b[3], out[3];
  materialAlbedo(m, 0.025f, 0.025f, 0.0f, a);
  materialAlbedo(m, 0.075f, 0.025f, 0.0f, b);
  materialAlbedo(m, -0.01f, 0.1f, 0.0f, out);  // margin: white
  EXPECT_GT(std::abs(a[0] - b[0]), 0.8f);
  EXPECT_NEAR(out[0], 0.95f, 1e-6);
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
