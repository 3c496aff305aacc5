#include "groundfusion_ros_common/conversions.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace groundfusion_ros {
namespace {

sensor_msgs::Image image(int w, int h, const std::string& enc, int bpp) {
  sensor_msgs::Image m;
  m.width = w;
  m.height = h;
  m.encoding = enc;
  m.step = w * bpp;
  m.data.assign(m.step * h, 0);
  return m;
}

TEST(ConversionsTest, ColourEncodings) {
  sensor_msgs::Image m = image(2, 1, "bgr8", 3);
  m.data = {10, 20, 30, 40, 50, 60};
  cv::Mat rgb;
  std::string err;
  ASSERT_TRUE(imageToRgb(m, &rgb, &err)) << err;
  EXPECT_EQ(rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));
  m.encoding = "rgb8";
  ASSERT_TRUE(imageToRgb(m, &rgb, &err));
  EXPECT_EQ(rgb.at<cv::Vec3b>(0, 1), cv::Vec3b(40, 50, 60));
  sensor_msgs::Image g = image(2, 1, "mono8", 1);
  g.data = {7, 9};
  ASSERT_TRUE(imageToRgb(g, &rgb, &err));
  EXPECT_EQ(rgb.at<cv::Vec3b>(0, 1), cv::Vec3b(9, 9, 9));
  m.encoding = "yuv422";
  EXPECT_FALSE(imageToRgb(m, &rgb, &err));
  EXPECT_NE(err.find("yuv422"), std::string::npos) << err;
}

TEST(ConversionsTest, DepthEncodingsAndInvalidValues) {
  sensor_msgs::Image mm = image(2, 1, "16UC1", 2);
  const uint16_t v[2] = {1500, 0};
  std::memcpy(mm.data.data(), v, 4);
  cv::Mat d;
  std::string err;
  ASSERT_TRUE(imageToDepth(mm, &d, &err)) << err;
  EXPECT_FLOAT_EQ(d.at<float>(0, 0), 1.5f);
  EXPECT_EQ(d.at<float>(0, 1), 0.0f);
  sensor_msgs::Image f = image(2, 1, "32FC1", 4);
  const float fv[2] = {2.25f, std::numeric_limits<float>::quiet_NaN()};
  std::memcpy(f.data.data(), fv, 8);
  ASSERT_TRUE(imageToDepth(f, &d, &err)) << err;
  EXPECT_FLOAT_EQ(d.at<float>(0, 0), 2.25f);
  EXPECT_EQ(d.at<float>(0, 1), 0.0f);
  f.encoding = "8UC1";
  EXPECT_FALSE(imageToDepth(f, &d, &err));
  EXPECT_NE(err.find("8UC1"), std::string::npos);
  sensor_msgs::Image short_data = image(4, 4, "16UC1", 2);
  short_data.data.resize(10);
  EXPECT_FALSE(imageToDepth(short_data, &d, &err));
  EXPECT_NE(err.find("bytes"), std::string::npos) << err;
}

TEST(ConversionsTest, CameraInfoAndTransforms) {
  sensor_msgs::CameraInfo info;
  info.width = 640;
  info.height = 480;
  info.K = {525, 0, 319.5, 0, 525, 239.5, 0, 0, 1};
  groundfusion::PinholeCamera c;
  std::string err;
  ASSERT_TRUE(cameraInfoToPinhole(info, &c, &err)) << err;
  EXPECT_DOUBLE_EQ(c.cy, 239.5);
  info.K[0] = 0.0;  // an uncalibrated camera_info
  EXPECT_FALSE(cameraInfoToPinhole(info, &c, &err));
  EXPECT_NE(err.find("fx"), std::string::npos) << err;
  const groundfusion::SE3 T = groundfusion::SE3::fromXYYaw(1.0, -2.0, 0.7);
  EXPECT_LT((toSE3(toTransform(T)).matrix() - T.matrix()).norm(), 1e-12);
}

}  // namespace
}  // namespace groundfusion_ros
