// The Undistorter: identity for zero distortion, the forward model's pixel
// mapping, depth never blended, unknown models refused; and the acceptance
// test of issue 35: a frame from a camera with k1 = 0.2, rectified, tracks as
// well as the same scene rendered undistorted, while the raw frame does not.
#include "groundfusion_core/camera/undistorter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "groundfusion_core/tracking/dense_tracker.h"
#include "synthetic_scene.h"
#include "tracker_configs.h"

namespace groundfusion {
namespace {

using test::poseFrom;
using test::SyntheticScene;

constexpr double kDeg = M_PI / 180.0;

LensDistortion plumbBob(double k1, double k2 = 0.0, double p1 = 0.0, double p2 = 0.0, double k3 = 0.0) {
  return LensDistortion{"plumb_bob", {k1, k2, p1, p2, k3}};
}

TEST(UndistorterTest, ZeroDistortionIsTheIdentityWithoutACopy) {
  const PinholeCamera cam = test::kinectCamera();
  Undistorter u;
  const std::vector<LensDistortion> zero = {{"plumb_bob", {0, 0, 0, 0, 0}},
                                            {"", {}},
                                            {"plumb_bob", {}},
                                            {"rational_polynomial", std::vector<double>(8, 0.0)}};
  for (const LensDistortion& d : zero) {
    SCOPED_TRACE(d.toString());
    u.setCalibration(cam, d);
    EXPECT_FALSE(u.active());
    cv::Mat rgb(cam.height, cam.width, CV_8UC3, cv::Scalar(10, 20, 30));
    cv::Mat depth(cam.height, cam.width, CV_32FC1, cv::Scalar(1.5f));
    EXPECT_EQ(u.rectifyColour(rgb).data, rgb.data);  // the same pixels: no remap, no copy
    EXPECT_EQ(u.rectifyDepth(depth).data, depth.data);
  }
  EXPECT_EQ(u.tableBuilds(), 0);
  EXPECT_EQ(distortPixel(cam, plumbBob(0.0), {12.25, 400.5}), Eigen::Vector2d(12.25, 400.5));
}

TEST(UndistorterTest, ForwardModelMapsAKnownPoint) {
  const PinholeCamera cam = test::kinectCamera();
  // k1 = 0.2 at x = 0.5 (normalised), y = 0: r^2 = 0.25, x_d = 0.5 (1 + 0.05).
  const Eigen::Vector2d p = distortPixel(cam, plumbBob(0.2), {cam.cx + 0.5 * cam.fx, cam.cy});
  EXPECT_NEAR(p.x(), cam.cx + 0.525 * cam.fx, 1e-9);
  EXPECT_NEAR(p.y(), cam.cy, 1e-9);
  // Tangential p1 = 0.01 at (0.3, 0.4): y_d = y + p1 (r^2 + 2 y^2) = 0.4 + 0.01 (0.25 + 0.32).
  const Eigen::Vector2d q =
      distortPixel(cam, plumbBob(0.0, 0.0, 0.01), {cam.cx + 0.3 * cam.fx, cam.cy + 0.4 * cam.fy});
  EXPECT_NEAR(q.x(), cam.cx + (0.3 + 2 * 0.01 * 0.3 * 0.4) * cam.fx, 1e-9);
  EXPECT_NEAR(q.y(), cam.cy + (0.4 + 0.01 * 0.57) * cam.fy, 1e-9);

  // The rectified image takes each pixel from the raw pixel nearest to where
  // the forward model puts it: a depth image holding each raw pixel's index
  // says which one it took.
  Undistorter u;
  const LensDistortion d = plumbBob(0.2, -0.05, 0.001, -0.002, 0.01);
  u.setCalibration(cam, d);
  ASSERT_TRUE(u.active());
  cv::Mat index(cam.height, cam.width, CV_32FC1);
  for (int v = 0; v < cam.height; ++v) {
    for (int x = 0; x < cam.width; ++x) index.at<float>(v, x) = static_cast<float>(1 + v * cam.width + x);
  }
  const cv::Mat out = u.rectifyDepth(index);
  int checked = 0, outside = 0;
  for (int v = 0; v < cam.height; v += 7) {
    for (int x = 0; x < cam.width; x += 11) {
      const Eigen::Vector2d raw = distortPixel(cam, d, {x, v});
      const long ru = std::lround(raw.x()), rv = std::lround(raw.y());
      // Positions within 0.05 px of a rounding boundary may go either way (the
      // tables are single-precision).
      auto nearHalf = [](double a) { return std::abs(a - std::floor(a) - 0.5) < 0.05; };
      if (nearHalf(raw.x()) || nearHalf(raw.y())) {
        continue;
      }
      const float got = out.at<float>(v, x);
      if (ru < 0 || rv < 0 || ru >= cam.width || rv >= cam.height) {
        EXPECT_EQ(got, 0.0f) << "(" << x << ", " << v << ") maps outside the raw image";
        ++outside;
        continue;
      }
      EXPECT_EQ(got, static_cast<float>(1 + rv * cam.width + ru)) << "pixel (" << x << ", " << v << ")";
      ++checked;
    }
  }
  EXPECT_GT(checked, 2500);
  EXPECT_GT(outside, 10);  // k1 > 0: the raw image sees less than the ideal one's corners
  // The same calibration again builds nothing; another one rebuilds.
  u.setCalibration(cam, d);
  EXPECT_EQ(u.tableBuilds(), 1);
  u.setCalibration(cam, plumbBob(0.1));
  EXPECT_EQ(u.tableBuilds(), 2);
}

TEST(UndistorterTest, DepthIsNeverBlendedAndInvalidStaysInvalid) {
  const PinholeCamera cam = test::kinectCamera();
  Undistorter u;
  u.setCalibration(cam, LensDistortion{"rational_polynomial", {0.25, -0.1, 0.002, 0.001, 0.02, 0.01, 0.0, 0.0}});
  ASSERT_TRUE(u.active());
  // Depth steps (1 m | 3 m), a checkerboard of holes and NaNs.
  cv::Mat depth(cam.height, cam.width, CV_32FC1);
  for (int v = 0; v < cam.height; ++v) {
    for (int x = 0; x < cam.width; ++x) {
      float z = ((x / 13 + v / 17) % 2) ? 1.0f : 3.0f;
      if ((x / 5 + v / 3) % 7 == 0) z = 0.0f;
      if ((x + v) % 31 == 0) z = std::numeric_limits<float>::quiet_NaN();
      depth.at<float>(v, x) = z;
    }
  }
  const cv::Mat out = u.rectifyDepth(depth);
  ASSERT_EQ(out.type(), CV_32FC1);
  std::set<float> values;
  for (int v = 0; v < cam.height; ++v) {
    for (int x = 0; x < cam.width; ++x) values.insert(out.at<float>(v, x));
  }
  EXPECT_EQ(values, (std::set<float>{0.0f, 1.0f, 3.0f}));  // no NaN, nothing in between

  // Colour is interpolated: a smooth ramp stays smooth.
  cv::Mat rgb(cam.height, cam.width, CV_8UC3);
  for (int v = 0; v < cam.height; ++v) {
    for (int x = 0; x < cam.width; ++x) {
      rgb.at<cv::Vec3b>(v, x) = cv::Vec3b(x * 255 / cam.width, 128, v * 255 / cam.height);
    }
  }
  const cv::Mat c = u.rectifyColour(rgb);
  ASSERT_EQ(c.type(), CV_8UC3);
  const Eigen::Vector2d raw = distortPixel(cam, u.distortion(), {400.0, 300.0});
  EXPECT_NEAR(c.at<cv::Vec3b>(300, 400)[0], raw.x() * 255.0 / cam.width, 1.5);
  EXPECT_NEAR(c.at<cv::Vec3b>(300, 400)[2], raw.y() * 255.0 / cam.height, 1.5);

  // Another size than the camera's is refused.
  EXPECT_THROW(u.rectifyDepth(cv::Mat(240, 320, CV_32FC1, cv::Scalar(1.0f))), std::invalid_argument);
  EXPECT_THROW(u.rectifyDepth(cv::Mat(cam.height, cam.width, CV_16UC1, cv::Scalar(1))), std::invalid_argument);
}

TEST(UndistorterTest, UnknownModelsAndBadCoefficientsAreRefusedByName) {
  const PinholeCamera cam = test::kinectCamera();
  auto error = [&](const LensDistortion& d) {
    try {
      Undistorter().setCalibration(cam, d);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  // A fisheye model is not a pinhole camera even with zero coefficients.
  const std::string fisheye = error({"equidistant", {0.1, 0.0, 0.0, 0.0}});
  EXPECT_NE(fisheye.find("'equidistant' is not supported"), std::string::npos) << fisheye;
  EXPECT_NE(error({"equidistant", {0.0, 0.0, 0.0, 0.0}}).find("equidistant"), std::string::npos);
  const std::string four = error({"plumb_bob", {0.2, 0.0, 0.0, 0.0}});
  EXPECT_NE(four.find("4 coefficients, but plumb_bob has 5"), std::string::npos) << four;
  EXPECT_NE(error({"", {0.2, 0, 0, 0, 0}}).find("no distortion_model"), std::string::npos);
  EXPECT_NE(error(plumbBob(std::numeric_limits<double>::quiet_NaN())).find("not finite"), std::string::npos);
  EXPECT_EQ(error(plumbBob(0.2)), "(no error)");
  EXPECT_EQ(LensDistortion().toString(), "none");
  EXPECT_EQ(plumbBob(0.2).toString(), "plumb_bob [0.2, 0, 0, 0, 0]");
}

// ---------------------------------------------------------------------------
// Acceptance: tracking a frame of a distorted camera.

using test::exactPrediction;

struct TrackingError {
  double translation_mm = 0.0, rotation_deg = 0.0;
  int failures = 0;
};

TEST(UndistorterTest, ADistortedFrameRectifiedTracksAsWellAsAnUndistortedOne) {
  const PinholeCamera cam = test::kinectCamera();
  const LensDistortion k1 = plumbBob(0.2);
  const SyntheticScene scene = SyntheticScene::room();
  const SE3 T_W_R = poseFrom({0.1, -0.1, 0.2}, {0.02, -0.05, 0.01});
  const auto reference = buildPredictionPyramid(exactPrediction(scene.render(cam, T_W_R, 0.0), cam, T_W_R), 3);
  const std::vector<SE3> motions = {
      poseFrom({0.04, 0.0, 0.0}, {0.0, 0.0, 0.0}),
      poseFrom({0.0, 0.0, 0.0}, {0.0, 4.0 * kDeg, 0.0}),
      poseFrom({0.02, -0.03, 0.035}, Eigen::Vector3d(1, 2, -1).normalized() * 4.0 * kDeg),
      poseFrom({-0.03, 0.02, -0.03}, Eigen::Vector3d(-2, 1, 3).normalized() * 3.0 * kDeg),
  };
  const DenseTracker tracker{DenseTrackerConfig()};
  Undistorter undistorter;
  undistorter.setCalibration(cam, k1);
  TrackingError ideal, rectified, raw;
  auto track = [&](const RgbdFrame& f, const SE3& truth, TrackingError* e) {
    const TrackingFrame frame = buildTrackingFrame(f.depth, f.intensity, cam, 3);
    const TrackingResult r = tracker.track(frame, reference, T_W_R, T_W_R);
    if (!r.ok()) ++e->failures;
    e->translation_mm = std::max(e->translation_mm, 1e3 * translationDistance(r.T_W_C, truth));
    e->rotation_deg = std::max(e->rotation_deg, rotationDistance(r.T_W_C, truth) / kDeg);
  };
  for (const SE3& m : motions) {
    const SE3 T_W_C = T_W_R * m;
    track(scene.render(cam, T_W_C, 1.0), T_W_C, &ideal);
    const RgbdFrame distorted = scene.renderDistorted(cam, k1, T_W_C, 1.0);
    track(distorted, T_W_C, &raw);
    const RgbdFrame fixed =
        makeFrame(1.0, undistorter.rectifyColour(distorted.rgb), undistorter.rectifyDepth(distorted.depth));
    track(fixed, T_W_C, &rectified);
  }
  std::printf("largest error of %zu motions, k1 = 0.2: undistorted render %.2f mm / %.3f deg, "
              "distorted + Undistorter %.2f mm / %.3f deg, distorted as it is %.2f mm / %.3f deg (%d failed)\n",
              motions.size(), ideal.translation_mm, ideal.rotation_deg, rectified.translation_mm,
              rectified.rotation_deg, raw.translation_mm, raw.rotation_deg, raw.failures);
  EXPECT_EQ(ideal.failures, 0);
  EXPECT_EQ(rectified.failures, 0);
  // As well as the undistorted render: within 1 mm and 0.05 deg of its error.
  EXPECT_LT(rectified.translation_mm, ideal.translation_mm + 1.0);
  EXPECT_LT(rectified.rotation_deg, ideal.rotation_deg + 0.05);
  // Ignoring the distortion is far worse (so this test can fail): measured
  // 0.02 mm / 0.002 deg undistorted, 0.2 mm / 0.02 deg rectified, 20 mm / 0.6 deg raw.
  EXPECT_GT(raw.translation_mm, 5.0);
  EXPECT_GT(raw.translation_mm, 10.0 * rectified.translation_mm);
  EXPECT_GT(raw.rotation_deg, 10.0 * rectified.rotation_deg);
}

}  // namespace
}  // namespace groundfusion
