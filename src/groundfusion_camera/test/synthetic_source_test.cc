#include "groundfusion_camera/synthetic_source.h"

#include <gtest/gtest.h>

#include <chrono>

namespace groundfusion_camera {
namespace {

SyntheticConfig virtualClock() {
  SyntheticConfig c;
  c.realtime = false;
  return c;
}

double fixedClock() { return 500.0; }

TEST(SyntheticSourceTest, DeliversThePatternOnItsOwnDeviceClock) {
  SyntheticSource s(virtualClock(), fixedClock);
  SourceConfig sc;
  ASSERT_TRUE(s.open(sc).ok());
  RawFrame previous;
  for (int k = 0; k < 10; ++k) {
    RawFrame f;
    ASSERT_TRUE(s.grab(0.1, &f).ok());
    EXPECT_EQ(f.frame_index, k + 1);
    EXPECT_TRUE(f.has_frame_index);
    EXPECT_TRUE(f.registered);
    EXPECT_EQ(f.colour_format, ColourFormat::kRgb8);
    ASSERT_EQ(f.colour.type(), CV_8UC3);
    ASSERT_EQ(f.depth.type(), CV_16UC1);
    EXPECT_EQ(cv::norm(f.colour, SyntheticSource::colourPattern(k, 640, 480), cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(f.depth, SyntheticSource::depthPattern(k, 640, 480), cv::NORM_INF), 0.0);
    // Device clock: 1000 s at the first frame, 30 Hz, colour 4 ms after depth.
    EXPECT_NEAR(f.depth_device_time_us, 1000000000 + k * 33333.3, 1.0);
    EXPECT_NEAR(f.colour_device_time_us - f.depth_device_time_us, 4000, 1);
    // Virtual host clock: capture + latency (20 ms) + the colour delay.
    EXPECT_NEAR(f.host_time_s, 500.0 + k / 30.0 + 0.024, 1e-9);
    previous = f;
  }
  // Depth: a wall at 2 m, a box at 1 m, no reading in the leftmost columns.
  EXPECT_EQ(previous.depth.at<uint16_t>(10, 300), 2000);
  EXPECT_EQ(previous.depth.at<uint16_t>(240, 20), 1000);
  EXPECT_EQ(previous.depth.at<uint16_t>(240, 3), 0);
}

TEST(SyntheticSourceTest, LosesEveryNthFrameWithItsIndex) {
  SyntheticConfig c = virtualClock();
  c.drop_every = 4;
  SyntheticSource s(c, fixedClock);
  ASSERT_TRUE(s.open(SourceConfig()).ok());
  std::vector<int64_t> indices;
  for (int k = 0; k < 6; ++k) {
    RawFrame f;
    ASSERT_TRUE(s.grab(0.1, &f).ok());
    indices.push_back(f.frame_index);
  }
  EXPECT_EQ(indices, (std::vector<int64_t>{1, 2, 3, 5, 6, 7}));
}

TEST(SyntheticSourceTest, FailsItsFirstOpensWithNoDevice) {
  SyntheticConfig c = virtualClock();
  c.fail_opens = 2;
  SyntheticSource s(c, fixedClock);
  for (int i = 0; i < 2; ++i) {
    const SourceStatus st = s.open(SourceConfig());
    EXPECT_EQ(st.error, SourceError::kNoDevice);
    EXPECT_NE(st.message.find("no device"), std::string::npos) << st.message;
    EXPECT_FALSE(s.isOpen());
  }
  EXPECT_TRUE(s.open(SourceConfig()).ok());
  EXPECT_EQ(s.openCalls(), 3);
}

TEST(SyntheticSourceTest, UnplugsAfterItsFramesAndReopens) {
  SyntheticConfig c = virtualClock();
  c.disconnect_after_frames = 3;
  SyntheticSource s(c, fixedClock);
  ASSERT_TRUE(s.open(SourceConfig()).ok());
  RawFrame f;
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(s.grab(0.1, &f).ok());
  const SourceStatus st = s.grab(0.1, &f);
  EXPECT_EQ(st.error, SourceError::kDisconnected);
  EXPECT_NE(st.message.find("unplugged"), std::string::npos) << st.message;
  EXPECT_FALSE(s.isOpen());
  ASSERT_TRUE(s.open(SourceConfig()).ok());
  EXPECT_TRUE(s.grab(0.1, &f).ok());
  EXPECT_EQ(f.frame_index, 1);  // the device's counter restarted
}

TEST(SyntheticSourceTest, TheBayerMosaicKeepsEachFiltersChannel) {
  SyntheticConfig c = virtualClock();
  c.bayer = true;
  SyntheticSource s(c, fixedClock);
  ASSERT_TRUE(s.open(SourceConfig()).ok());
  RawFrame f;
  ASSERT_TRUE(s.grab(0.1, &f).ok());
  ASSERT_EQ(f.colour_format, ColourFormat::kBayerGrbg8);
  ASSERT_EQ(f.colour.type(), CV_8UC1);
  const cv::Mat rgb = SyntheticSource::colourPattern(0, 640, 480);
  for (int v = 0; v < 4; ++v) {
    for (int u = 0; u < 200; ++u) {
      // G R / B G
      const int channel = v % 2 == 0 ? (u % 2 == 0 ? 1 : 0) : (u % 2 == 0 ? 2 : 1);
      EXPECT_EQ(f.colour.at<uint8_t>(v, u), rgb.at<cv::Vec3b>(v, u)[channel]) << u << "," << v;
    }
  }
}

TEST(SyntheticSourceTest, InRealTimeItRunsAtTheFrameRate) {
  SyntheticConfig c;
  c.realtime = true;
  c.latency_s = 0.0;
  c.colour_delay_s = 0.0;
  SyntheticSource s(c);
  SourceConfig sc;
  sc.width = 160;
  sc.height = 120;
  ASSERT_TRUE(s.open(sc).ok());
  const auto t0 = std::chrono::steady_clock::now();
  RawFrame f;
  for (int k = 0; k < 16; ++k) ASSERT_TRUE(s.grab(1.0, &f).ok());
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // 16 frames, the first at once: 15 periods.
  EXPECT_GT(elapsed, 0.45);
  EXPECT_LT(elapsed, 1.0);
  // A timeout shorter than the wait is a timeout.
  EXPECT_EQ(s.grab(0.001, &f).error, SourceError::kTimeout);
}

TEST(SyntheticSourceTest, BadConfigurationsAreNamed) {
  SyntheticConfig c;
  c.drop_every = 1;
  try {
    SyntheticSource s(c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("synthetic_drop_every"), std::string::npos) << e.what();
  }
  SyntheticSource s(virtualClock(), fixedClock);
  SourceConfig sc;
  sc.colour_format = "yuv";
  const SourceStatus st = s.open(sc);
  EXPECT_EQ(st.error, SourceError::kInvalidConfig);
  EXPECT_NE(st.message.find("colour_format"), std::string::npos) << st.message;
}

}  // namespace
}  // namespace groundfusion_camera
