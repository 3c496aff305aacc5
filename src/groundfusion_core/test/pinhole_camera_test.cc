#include "groundfusion_core/camera/pinhole_camera.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>
#include <opencv2/imgproc.hpp>

namespace groundfusion {
namespace {

TEST(PinholeCameraTest, ProjectBackProjectRoundTrip) {
  PinholeCamera cam;
  const Eigen::Vector3d p(0.3, -0.2, 2.0);
  const Eigen::Vector2d uv = cam.project(p);
  EXPECT_NEAR(uv.x(), 525.0 * 0.15 + 319.5, 1e-12);
  EXPECT_NEAR(uv.y(), 525.0 * -0.1 + 239.5, 1e-12);
  EXPECT_LT((cam.backProject(uv.x(), uv.y(), 2.0) - p).norm(), 1e-12);
  EXPECT_TRUE(cam.inImage(0, 0));
  EXPECT_TRUE(cam.inImage(639, 479));
  EXPECT_FALSE(cam.inImage(639.5, 10));
  EXPECT_FALSE(cam.inImage(-0.1, 10));
}

TEST(PinholeCameraTest, ValidateNamesBadField) {
  PinholeCamera cam;
  cam.fx = 0.0;
  try {
    cam.validate();
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fx"), std::string::npos);
  }
  cam = PinholeCamera();
  cam.width = -1;
  EXPECT_THROW(cam.validate(), std::invalid_argument);
  EXPECT_NO_THROW(PinholeCamera().validate());
  // What cannot be a camera (fault: a focal length of ~0, or a principal
  // point far outside the image, used to pass): each named. A negative focal
  // length is a flipped axis (ICL-NUIM's fy is -480): accepted.
  auto error = [](PinholeCamera c) -> std::string {
    try {
      c.validate();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  PinholeCamera bad;
  bad.fx = 1e-3;
  EXPECT_NE(error(bad).find("fx must be a focal length"), std::string::npos) << error(bad);
  bad.fx = 525.0;
  bad.fy = -480.0;
  EXPECT_EQ(error(bad), "");
  bad = PinholeCamera();
  bad.fy = -1e-6;
  EXPECT_NE(error(bad).find("fy"), std::string::npos) << error(bad);
  bad = PinholeCamera();
  bad.cx = 5000.0;
  EXPECT_NE(error(bad).find("cx must lie inside the image"), std::string::npos) << error(bad);
  bad = PinholeCamera();
  bad.cy = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error(bad).find("cy"), std::string::npos) << error(bad);
  // Every pyramid level of a valid camera is valid.
  EXPECT_NO_THROW(PinholeCamera().level(1).validate());
  EXPECT_NO_THROW(PinholeCamera().level(2).validate());
}

TEST(PinholeCameraTest, PyramidLevelsKeepRaysConsistent) {
  PinholeCamera cam;
  const PinholeCamera c1 = cam.level(1), c2 = cam.level(2);
  EXPECT_EQ(c1.width, 320);
  EXPECT_EQ(c1.height, 240);
  EXPECT_EQ(c2.width, 160);
  EXPECT_NEAR(c1.fx, 262.5, 1e-12);
  // Centre of the 2x2 block (0..1) at level 0 is pixel 0 at level 1: the ray
  // through level-0 coordinate 0.5 equals the ray through level-1 pixel 0.
  const Eigen::Vector3d r0 = cam.backProject(0.5, 0.5, 1.0);
  const Eigen::Vector3d r1 = c1.backProject(0.0, 0.0, 1.0);
  EXPECT_LT((r0 - r1).norm(), 1e-12);
  EXPECT_THROW(cam.level(-1), std::invalid_argument);
}

TEST(PinholeCameraTest, DepthDownsamplingIgnoresInvalidAndEdges) {
  cv::Mat d(4, 4, CV_32FC1, cv::Scalar(0.0f));
  // Block (0,0): three valid at 1.0 and one invalid -> 1.0.
  d.at<float>(0, 0) = 1.0f;
  d.at<float>(0, 1) = 1.0f;
  d.at<float>(1, 0) = 1.0f;
  // Block (0,1): a depth edge, 2.0 and 3.0 -> the nearer surface only.
  d.at<float>(0, 2) = 2.0f;
  d.at<float>(1, 3) = 3.0f;
  // Block (1,0): all invalid -> 0.  Block (1,1): 2.0 and 2.04 -> mean.
  d.at<float>(2, 2) = 2.0f;
  d.at<float>(3, 3) = 2.04f;
  const cv::Mat h = downsampleDepth(d, 0.1f);
  ASSERT_EQ(h.rows, 2);
  ASSERT_EQ(h.cols, 2);
  EXPECT_FLOAT_EQ(h.at<float>(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(h.at<float>(0, 1), 2.0f);
  EXPECT_FLOAT_EQ(h.at<float>(1, 0), 0.0f);
  EXPECT_NEAR(h.at<float>(1, 1), 2.02f, 1e-6);
  // Odd sizes round up.
  EXPECT_EQ(downsampleDepth(cv::Mat(5, 7, CV_32FC1, cv::Scalar(1.0f))).cols, 4);
  EXPECT_THROW(downsampleDepth(cv::Mat(4, 4, CV_16UC1)), std::invalid_argument);
}

// Every output pixel equals the plain per-block rule (the implementation
// takes 8 blocks at a time): random depth with holes, NaN, +-inf, negative
// values and depth edges, on sizes whose blocks do not fill the SIMD width.
TEST(PinholeCameraTest, DepthDownsamplingMatchesThePerBlockRuleOnRandomDepth) {
  cv::RNG rng(12345);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (const cv::Size size : {cv::Size(640, 480), cv::Size(37, 23), cv::Size(18, 3),
                              cv::Size(1, 1), cv::Size(15, 2)}) {
    cv::Mat d(size, CV_32FC1);
    for (int y = 0; y < d.rows; ++y) {
      for (int x = 0; x < d.cols; ++x) {
        const int kind = rng.uniform(0, 10);
        float z = rng.uniform(0.5f, 0.56f) + (kind == 1 ? 1.0f : 0.0f);  // 1: an edge
        if (kind == 2) z = 0.0f;
        if (kind == 3) z = nan;
        if (kind == 4) z = rng.uniform(0, 2) ? inf : -inf;
        if (kind == 5) z = -0.5f;
        d.at<float>(y, x) = z;
      }
    }
    const float max_diff = 0.03f;
    const cv::Mat h = downsampleDepth(d, max_diff);
    ASSERT_EQ(h.cols, (size.width + 1) / 2);
    ASSERT_EQ(h.rows, (size.height + 1) / 2);
    int mismatches = 0;
    for (int y = 0; y < h.rows; ++y) {
      for (int x = 0; x < h.cols; ++x) {
        std::vector<float> z;
        for (int dy = 0; dy < 2; ++dy) {
          for (int dx = 0; dx < 2; ++dx) {
            const int yy = 2 * y + dy, xx = 2 * x + dx;
            if (yy < d.rows && xx < d.cols) z.push_back(d.at<float>(yy, xx));
          }
        }
        float ref = inf;
        for (float v : z) {
          if (v > 0.0f && std::isfinite(v)) ref = std::min(ref, v);
        }
        float sum = 0.0f;
        int n = 0;
        for (float v : z) {
          if (v > 0.0f && std::isfinite(v) && v - ref <= max_diff) {
            sum += v;
            ++n;
          }
        }
        const float expected = n > 0 ? sum / n : 0.0f;
        mismatches += h.at<float>(y, x) != expected;
      }
    }
    EXPECT_EQ(mismatches, 0) << size.width << "x" << size.height;
  }
}

// The depth filter against cv::bilateralFilter (the same disc of taps, the
// same weights, the same mirrored border) on noisy depth without holes, and
// holes kept as holes that weigh nothing.
TEST(PinholeCameraTest, BilateralDepthFilterMatchesOpenCvAndKeepsHoles) {
  cv::Mat depth(61, 83, CV_32FC1);
  cv::RNG rng(7);
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      // Two planes with a 0.4 m step between them (an edge to keep), 1 cm noise.
      depth.at<float>(y, x) = (x < 40 ? 1.2f + 0.004f * y : 1.6f) + static_cast<float>(rng.gaussian(0.01));
    }
  }
  const float sd = 0.03f, ss = 3.0f;
  for (const int d : {3, 5, 7}) {
    cv::Mat ref;
    cv::bilateralFilter(depth, ref, d, sd, ss);
    const cv::Mat ours = bilateralFilterDepth(depth, d, sd, ss);
    ASSERT_EQ(ours.type(), CV_32FC1);
    ASSERT_EQ(ours.size(), depth.size());
    // OpenCV's range weights come from a table: agreement to 0.05 mm.
    EXPECT_LT(cv::norm(ours, ref, cv::NORM_INF), 5e-5) << "diameter " << d;
    // Smoothed: the noise on the left plane drops; the 0.28 m step stays.
    double raw2 = 0.0, out2 = 0.0;
    for (int y = 5; y < 55; ++y) {
      for (int x = 5; x < 35; ++x) {
        const double truth = 1.2 + 0.004 * y;
        raw2 += std::pow(depth.at<float>(y, x) - truth, 2);
        out2 += std::pow(ours.at<float>(y, x) - truth, 2);
      }
    }
    EXPECT_LT(out2, 0.5 * raw2) << "diameter " << d;
    EXPECT_GT(ours.at<float>(30, 41) - ours.at<float>(30, 38), 0.25f);
  }
  // Holes: a hole stays 0; its neighbour is the mean over its valid taps only.
  cv::Mat holed(9, 9, CV_32FC1, cv::Scalar(2.0f));
  holed.at<float>(4, 4) = 0.0f;
  holed.at<float>(4, 5) = 2.01f;
  const cv::Mat f = bilateralFilterDepth(holed, 3, sd, ss);
  EXPECT_EQ(f.at<float>(4, 4), 0.0f);
  double sw = 0.0, swz = 0.0;
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      if (dx * dx + dy * dy > 1) continue;  // the disc of diameter 3
      const float z = holed.at<float>(4 + dy, 5 + dx);
      if (z == 0.0f) continue;
      const double wt = std::exp(-0.5 * (dx * dx + dy * dy) / (ss * ss)) *
                        std::exp(-0.5 * (z - 2.01) * (z - 2.01) / (sd * sd));
      sw += wt;
      swz += wt * z;
    }
  }
  EXPECT_NEAR(f.at<float>(4, 5), swz / sw, 1e-6);
  // NaN and infinite depth are holes too.
  holed.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  holed.at<float>(0, 1) = std::numeric_limits<float>::infinity();
  const cv::Mat g = bilateralFilterDepth(holed, 5, sd, ss);
  EXPECT_EQ(g.at<float>(0, 0), 0.0f);
  EXPECT_EQ(g.at<float>(0, 1), 0.0f);
  EXPECT_TRUE(std::isfinite(g.at<float>(1, 1)));
  EXPECT_NEAR(g.at<float>(1, 1), 2.0f, 0.011f);
  // Bad arguments are named.
  EXPECT_THROW(bilateralFilterDepth(holed, 4, sd, ss), std::invalid_argument);
  EXPECT_THROW(bilateralFilterDepth(holed, 5, 0.0f, ss), std::invalid_argument);
  EXPECT_THROW(bilateralFilterDepth(cv::Mat(4, 4, CV_16UC1), 5, sd, ss), std::invalid_argument);
}

TEST(PinholeCameraTest, IntensityPyramidIsTheBlockMean) {
  cv::Mat img(64, 64, CV_32FC1, cv::Scalar(0.0f));
  img.at<float>(32, 32) = 1.0f;
  const auto pyr = buildIntensityPyramid(img, 3);
  ASSERT_EQ(pyr.size(), 3u);
  EXPECT_EQ(pyr[1].cols, 32);
  EXPECT_EQ(pyr[2].cols, 16);
  EXPECT_NEAR(cv::sum(pyr[1])[0], 0.25, 1e-6);  // the mean is preserved
  EXPECT_FLOAT_EQ(pyr[1].at<float>(16, 16), 0.25f);
  EXPECT_FLOAT_EQ(pyr[1].at<float>(16, 15), 0.0f);  // a 2x2 block, nothing beyond
  EXPECT_FLOAT_EQ(pyr[2].at<float>(8, 8), 0.0625f);
  // An odd size keeps its last row and column (the mean of what they have).
  cv::Mat odd(5, 7, CV_32FC1, cv::Scalar(0.5f));
  const auto opyr = buildIntensityPyramid(odd, 2);
  EXPECT_EQ(opyr[1].size(), cv::Size(4, 3));
  EXPECT_FLOAT_EQ(opyr[1].at<float>(2, 3), 0.5f);
  const auto dpyr = buildDepthPyramid(cv::Mat(480, 640, CV_32FC1, cv::Scalar(2.0f)), 3);
  EXPECT_EQ(dpyr[2].size(), cv::Size(160, 120));
  EXPECT_FLOAT_EQ(dpyr[2].at<float>(60, 80), 2.0f);
}

// The photometric term reads a coarse level's intensity at the pixel whose
// vertex comes from that level's depth through PinholeCamera::level(): the
// three must agree on where a coarse pixel is. On a plane whose depth and
// intensity both vary linearly in the image, each level's intensity at a
// pixel must be the fine image's intensity where that pixel's vertex projects
// at full resolution. A cv::pyrDown pyramid is half a fine pixel off at
// level 1 and 1.5 at level 2 (0.75e-3 and 2.25e-3 here): a rotation bias of
// the coarse levels' photometric term, part of the visual yaw drift on turns
// (office_loop seed 1011: 16.6 -> 12.1 urad of yaw error per turning frame).
TEST(PinholeCameraTest, PyramidLevelsShareTheirPixelCentres) {
  PinholeCamera cam;
  cv::Mat depth(cam.height, cam.width, CV_32FC1), intensity(cam.height, cam.width, CV_32FC1);
  const double a = 1e-3, b = 5e-4;  // intensity per fine pixel in u and v
  auto fine_intensity = [&](double u, double v) { return 0.2 + a * u + b * v; };
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      depth.at<float>(v, u) = static_cast<float>(2.0 + 1e-3 * u);  // a slanted plane
      intensity.at<float>(v, u) = static_cast<float>(fine_intensity(u, v));
    }
  }
  const auto dpyr = buildDepthPyramid(depth, 3);
  const auto ipyr = buildIntensityPyramid(intensity, 3);
  for (int l = 1; l < 3; ++l) {
    const PinholeCamera cl = cam.level(l);
    double worst = 0.0;
    for (int v = 4; v < cl.height - 4; v += 7) {
      for (int u = 4; u < cl.width - 4; u += 7) {
        const Eigen::Vector3d p = cl.backProject(u, v, dpyr[l].at<float>(v, u));
        const Eigen::Vector2d uv0 = cam.project(p);
        worst = std::max(worst, std::abs(ipyr[l].at<float>(v, u) - fine_intensity(uv0.x(), uv0.y())));
      }
    }
    // 1e-4 is a tenth of a fine pixel's intensity step here.
    EXPECT_LT(worst, 1e-4) << "level " << l;
  }
}

TEST(PinholeCameraTest, VertexAndNormalMapsOfATiltedPlane) {
  PinholeCamera cam;
  cam.width = 160;
  cam.height = 120;
  cam.fx = cam.fy = 150.0;
  cam.cx = 79.5;
  cam.cy = 59.5;
  // Plane n . X = d with n = normalized(0, 0.5, -1) (facing the camera).
  const Eigen::Vector3d n = Eigen::Vector3d(0.0, 0.5, -1.0).normalized();
  const double dist = -2.0;  // n . X = dist
  cv::Mat depth(cam.height, cam.width, CV_32FC1);
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d ray = cam.backProject(u, v, 1.0);
      depth.at<float>(v, u) = static_cast<float>(dist / n.dot(ray));
    }
  }
  depth.at<float>(60, 80) = 0.0f;  // a hole
  const cv::Mat verts = depthToVertexMap(depth, cam);
  const cv::Mat normals = vertexToNormalMap(verts);
  EXPECT_TRUE(std::isnan(verts.at<cv::Vec3f>(60, 80)[0]));
  EXPECT_TRUE(std::isnan(normals.at<cv::Vec3f>(60, 81)[0]));  // neighbour of the hole
  EXPECT_TRUE(std::isnan(normals.at<cv::Vec3f>(0, 0)[0]));    // border
  int checked = 0;
  for (int v = 5; v < cam.height - 5; v += 7) {
    for (int u = 5; u < cam.width - 5; u += 7) {
      const cv::Vec3f nv = normals.at<cv::Vec3f>(v, u);
      if (std::isnan(nv[0])) continue;
      EXPECT_NEAR(nv[0] * n.x() + nv[1] * n.y() + nv[2] * n.z(), 1.0, 1e-4);
      const cv::Vec3f p = verts.at<cv::Vec3f>(v, u);
      EXPECT_NEAR(n.dot(Eigen::Vector3d(p[0], p[1], p[2])), dist, 1e-5);
      ++checked;
    }
  }
  EXPECT_GT(checked, 200);
  EXPECT_THROW(depthToVertexMap(cv::Mat(10, 10, CV_32FC1), cam), std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion
