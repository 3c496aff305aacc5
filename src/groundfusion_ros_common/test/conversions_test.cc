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

TEST(ConversionsTest, BadLayoutsAreNamed) {
  cv::Mat out;
  std::string err;
  sensor_msgs::Image zero = image(0, 4, "rgb8", 3);
  EXPECT_FALSE(imageToRgb(zero, &out, &err));
  EXPECT_NE(err.find("zero size (0x4)"), std::string::npos) << err;
  sensor_msgs::Image narrow = image(4, 2, "16UC1", 2);
  narrow.step = 6;
  EXPECT_FALSE(imageToDepth(narrow, &out, &err));
  EXPECT_NE(err.find("step 6 is smaller than width x 2 bytes"), std::string::npos) << err;
  sensor_msgs::Image long_data = image(4, 2, "bgr8", 3);
  long_data.data.resize(100);
  EXPECT_FALSE(imageToRgb(long_data, &out, &err));
  EXPECT_NE(err.find("100 bytes, expected step x height = 24"), std::string::npos) << err;
  // A padded row (step > width x bytes) is read row by row.
  sensor_msgs::Image padded = image(2, 2, "16UC1", 2);
  padded.step = 6;
  padded.data.assign(12, 0);
  const uint16_t mm[2] = {1000, 2500};
  std::memcpy(&padded.data[6], mm, 4);
  ASSERT_TRUE(imageToDepth(padded, &out, &err)) << err;
  EXPECT_FLOAT_EQ(out.at<float>(1, 1), 2.5f);
  // Big-endian depth is refused (cv_bridge 1.16 would misread it); colour
  // has one byte per channel, which has no byte order.
  sensor_msgs::Image be = image(1, 1, "16UC1", 2);
  be.is_bigendian = 1;
  be.data = {0x05, 0xDC};  // 1500 mm
  EXPECT_FALSE(imageToDepth(be, &out, &err));
  EXPECT_NE(err.find("big-endian"), std::string::npos) << err;
  sensor_msgs::Image be_colour = image(1, 1, "bgr8", 3);
  be_colour.is_bigendian = 1;
  be_colour.data = {1, 2, 3};
  ASSERT_TRUE(imageToRgb(be_colour, &out, &err)) << err;
  EXPECT_EQ(out.at<cv::Vec3b>(0, 0), cv::Vec3b(3, 2, 1));
}

TEST(ConversionsTest, CameraInfoAndTransforms) {
  sensor_msgs::CameraInfo info;
  info.width = 640;
  info.height = 480;
  info.K = {525, 0, 319.5, 0, 525, 239.5, 0, 0, 1};
  groundfusion::PinholeCamera c;
  groundfusion::LensDistortion d;
  std::string err;
  ASSERT_TRUE(cameraInfoToPinhole(info, &c, &d, &err)) << err;
  EXPECT_DOUBLE_EQ(c.cy, 239.5);
  EXPECT_TRUE(d.isZero());  // no model, no D: none
  info.K[0] = 0.0;  // an uncalibrated camera_info
  EXPECT_FALSE(cameraInfoToPinhole(info, &c, &d, &err));
  EXPECT_NE(err.find("fx"), std::string::npos) << err;
  const groundfusion::SE3 T = groundfusion::SE3::fromXYYaw(1.0, -2.0, 0.7);
  EXPECT_LT((toSE3(toTransform(T)).matrix() - T.matrix()).norm(), 1e-12);
}

TEST(ConversionsTest, CameraInfoCarriesTheDistortionThrough) {
  sensor_msgs::CameraInfo info;
  info.width = 640;
  info.height = 480;
  info.K = {525, 0, 319.5, 0, 525, 239.5, 0, 0, 1};
  info.distortion_model = "plumb_bob";
  info.D = {0.2, -0.05, 0.001, 0.002, 0.01};
  groundfusion::PinholeCamera c;
  groundfusion::LensDistortion d;
  std::string err;
  ASSERT_TRUE(cameraInfoToPinhole(info, &c, &d, &err)) << err;
  EXPECT_EQ(d.model, "plumb_bob");
  EXPECT_EQ(d.coefficients, info.D);
  EXPECT_FALSE(d.isZero());
  groundfusion::Undistorter u;
  u.setCalibration(c, d);
  EXPECT_TRUE(u.active());
  // The usual driver default: plumb_bob with five zeros, no rectification.
  info.D.assign(5, 0.0);
  ASSERT_TRUE(cameraInfoToPinhole(info, &c, &d, &err)) << err;
  EXPECT_TRUE(d.isZero());
  info.distortion_model = "rational_polynomial";
  info.D = {0.1, 0, 0, 0, 0, 0.01, 0, 0};
  ASSERT_TRUE(cameraInfoToPinhole(info, &c, &d, &err)) << err;
  EXPECT_EQ(d.coefficients.size(), 8u);
  // An unknown model is refused by name; the outputs are left as they were.
  info.distortion_model = "equidistant";
  info.D = {0.1, 0.0, 0.0, 0.0};
  EXPECT_FALSE(cameraInfoToPinhole(info, &c, &d, &err));
  EXPECT_NE(err.find("camera_info: "), std::string::npos) << err;
  EXPECT_NE(err.find("'equidistant' is not supported"), std::string::npos) << err;
  EXPECT_EQ(d.model, "rational_polynomial");
  info.distortion_model = "plumb_bob";
  info.D = {0.2, 0.0, 0.0};
  EXPECT_FALSE(cameraInfoToPinhole(info, &c, &d, &err));
  EXPECT_NE(err.find("3 coefficients, but plumb_bob has 5"), std::string::npos) << err;
}

}  // namespace
}  // namespace groundfusion_ros
