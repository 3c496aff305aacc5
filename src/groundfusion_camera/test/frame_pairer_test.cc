#include "groundfusion_camera/frame_pairer.h"

#include <gtest/gtest.h>

namespace groundfusion_camera {
namespace {

cv::Mat depthImage(uint16_t value) { return cv::Mat(4, 4, CV_16UC1, cv::Scalar(value)); }
cv::Mat colourImage(uint8_t value) { return cv::Mat(4, 4, CV_8UC3, cv::Scalar(value, value, value)); }

TEST(FramePairerTest, PairsImagesCapturedWithinTheTolerance) {
  FramePairer p(0.016);
  RawFrame f;
  p.pushDepth(depthImage(1), 1000000, 10.0, true, 7);
  EXPECT_FALSE(p.pop(&f));
  p.pushColour(colourImage(2), ColourFormat::kRgb8, 1010000, 10.02);
  ASSERT_TRUE(p.pop(&f));
  EXPECT_EQ(f.depth.at<uint16_t>(0, 0), 1);
  EXPECT_EQ(f.colour.at<cv::Vec3b>(0, 0)[0], 2);
  EXPECT_EQ(f.depth_device_time_us, 1000000);
  EXPECT_EQ(f.colour_device_time_us, 1010000);
  EXPECT_TRUE(f.has_frame_index);
  EXPECT_EQ(f.frame_index, 7);
  EXPECT_DOUBLE_EQ(f.host_time_s, 10.02);  // the later arrival
  EXPECT_FALSE(p.pop(&f));                 // consumed
  EXPECT_EQ(p.unmatched(), 0);
}

TEST(FramePairerTest, DiscardsTheOlderImageWhenItsPartnerWasLost) {
  FramePairer p(0.016);
  RawFrame f;
  // Colour of frame 0 lost: depth 0 waits, depth 1 replaces it, colour 1 pairs.
  p.pushDepth(depthImage(10), 0, 0.0);
  p.pushDepth(depthImage(11), 33333, 0.033);
  p.pushColour(colourImage(21), ColourFormat::kRgb8, 35000, 0.036);
  ASSERT_TRUE(p.pop(&f));
  EXPECT_EQ(f.depth.at<uint16_t>(0, 0), 11);
  EXPECT_EQ(p.unmatched(), 1);
  // Depth of frame 2 lost: colour 2 is too far from depth 3 and is discarded.
  p.pushColour(colourImage(22), ColourFormat::kRgb8, 68000, 0.07);
  p.pushDepth(depthImage(13), 100000, 0.1);
  EXPECT_FALSE(p.pop(&f));
  p.pushColour(colourImage(23), ColourFormat::kBayerGrbg8, 101000, 0.1);
  ASSERT_TRUE(p.pop(&f));
  EXPECT_EQ(f.depth.at<uint16_t>(0, 0), 13);
  EXPECT_EQ(f.colour.at<cv::Vec3b>(0, 0)[0], 23);
  EXPECT_EQ(f.colour_format, ColourFormat::kBayerGrbg8);
  EXPECT_EQ(p.unmatched(), 2);  // colour 2 went without its depth
}

TEST(FramePairerTest, StreamsRunningAFrameApartLoseNothing) {
  // Depth k + 1 always arrives before colour k (one sensor's thread a period behind).
  FramePairer p(0.016);
  RawFrame f;
  int pairs = 0;
  p.pushDepth(depthImage(0), 0, 0.0);
  for (int k = 0; k < 30; ++k) {
    p.pushDepth(depthImage(k + 1), (k + 1) * 33333, 0.0);
    p.pushColour(colourImage(k), ColourFormat::kRgb8, k * 33333, 0.0);
    while (p.pop(&f)) {
      EXPECT_EQ(f.depth.at<uint16_t>(0, 0), f.colour.at<cv::Vec3b>(0, 0)[0]);
      ++pairs;
    }
  }
  EXPECT_EQ(pairs, 30);
  EXPECT_EQ(p.unmatched(), 0);
}

}  // namespace
}  // namespace groundfusion_camera
