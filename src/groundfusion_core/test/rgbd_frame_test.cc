#include "groundfusion_core/camera/rgbd_frame.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "test_data.h"

namespace groundfusion {
namespace {

std::string tempPath(const std::string& name) {
  return std::string("/tmp/gf_rgbd_frame_test_") + std::to_string(getpid()) + "_" + name;
}

TEST(RgbdFrameTest, SixteenBitDepthWithScale) {
  cv::Mat raw(2, 3, CV_16UC1, cv::Scalar(0));
  raw.at<uint16_t>(0, 0) = 5000;
  raw.at<uint16_t>(1, 2) = 12345;
  const cv::Mat d = depthToMetres(raw, 5000.0);
  EXPECT_EQ(d.type(), CV_32FC1);
  EXPECT_FLOAT_EQ(d.at<float>(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(d.at<float>(0, 1), 0.0f);
  EXPECT_NEAR(d.at<float>(1, 2), 2.469f, 1e-6);
  EXPECT_FLOAT_EQ(depthToMetres(raw, 1000.0).at<float>(0, 0), 5.0f);
  EXPECT_THROW(depthToMetres(raw, 0.0), std::invalid_argument);
  EXPECT_THROW(depthToMetres(cv::Mat(2, 2, CV_8UC1), 1.0), std::invalid_argument);
}

TEST(RgbdFrameTest, InvalidFloatDepthBecomesZero) {
  cv::Mat d(1, 5, CV_32FC1);
  d.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  d.at<float>(0, 1) = std::numeric_limits<float>::infinity();
  d.at<float>(0, 2) = -1.0f;
  d.at<float>(0, 3) = 0.0f;
  d.at<float>(0, 4) = 1.5f;
  const cv::Mat m = depthToMetres(d, 1.0);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(m.at<float>(0, i), 0.0f) << i;
  EXPECT_EQ(m.at<float>(0, 4), 1.5f);
  const RgbdFrame f = makeFrame(1.0, cv::Mat(1, 5, CV_8UC3, cv::Scalar(10, 20, 30)), d);
  EXPECT_EQ(f.validDepthCount(), 1);
}

TEST(RgbdFrameTest, IntensityFromRgbAndSizeCheck) {
  cv::Mat rgb(2, 2, CV_8UC3, cv::Scalar(255, 0, 0));  // pure red in RGB order
  const cv::Mat i = rgbToIntensity(rgb);
  EXPECT_NEAR(i.at<float>(0, 0), 0.299, 2e-3);
  EXPECT_THROW(makeFrame(0.0, cv::Mat(3, 2, CV_8UC3), cv::Mat(2, 2, CV_32FC1)), std::invalid_argument);
}

TEST(RgbdFrameTest, PngLoadersNameTheFile) {
  const std::string depth_path = tempPath("depth.png"), rgb_path = tempPath("rgb.png");
  cv::Mat raw(4, 4, CV_16UC1, cv::Scalar(10000));
  ASSERT_TRUE(cv::imwrite(depth_path, raw));
  EXPECT_FLOAT_EQ(loadDepthPng(depth_path, 5000.0).at<float>(1, 1), 2.0f);
  cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(0, 0, 255));  // red in BGR
  ASSERT_TRUE(cv::imwrite(rgb_path, bgr));
  EXPECT_EQ(loadRgb(rgb_path).at<cv::Vec3b>(0, 0), cv::Vec3b(255, 0, 0));
  // An 8-bit image is not depth.
  EXPECT_THROW(loadDepthPng(rgb_path, 5000.0), std::runtime_error);
  // A corrupt file.
  { std::ofstream(tempPath("bad.png")) << "not a png"; }
  try {
    loadRgb(tempPath("bad.png"));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.png"), std::string::npos);
  }
  EXPECT_THROW(loadDepthPng(tempPath("missing.png"), 5000.0), std::runtime_error);
  std::remove(depth_path.c_str());
  std::remove(rgb_path.c_str());
  std::remove(tempPath("bad.png").c_str());
}

TEST(RgbdFrameTest, LoadsRealTumFrame) {
  std::string dir;
  GF_REQUIRE_SHARED_DATA("tum_fr1_xyz_first37", dir);
  const cv::Mat d = loadDepthPng(dir + "/depth/1305031102.160407.png", 5000.0);
  EXPECT_EQ(d.size(), cv::Size(640, 480));
  double mn, mx;
  cv::minMaxLoc(d, &mn, &mx);
  EXPECT_EQ(mn, 0.0);
  EXPECT_GT(mx, 1.0);
  EXPECT_LT(mx, 10.0);
}

}  // namespace
}  // namespace groundfusion
