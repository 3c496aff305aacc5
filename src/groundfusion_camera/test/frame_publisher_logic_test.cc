#include "groundfusion_camera/frame_publisher_logic.h"

#include <gtest/gtest.h>

#include <random>

#include "groundfusion_camera/synthetic_source.h"
#include "test_util.h"

namespace groundfusion_camera {
namespace {

using testing::dataFile;

double fixedClock() { return 2000.0; }

class FramePublisherLogicTest : public ::testing::Test {
 protected:
  // A synthetic source on a virtual clock (deterministic host times).
  std::vector<RawFrame> frames(SyntheticConfig c, int n, SourceConfig sc = SourceConfig()) {
    c.realtime = false;
    SyntheticSource s(c, fixedClock);
    EXPECT_TRUE(s.open(sc).ok());
    std::vector<RawFrame> out(n);
    for (RawFrame& f : out) EXPECT_TRUE(s.grab(0.1, &f).ok());
    return out;
  }
};

TEST_F(FramePublisherLogicTest, PublishesRgb8ColourAnd16UC1Depth) {
  FramePublisherLogic logic{PublisherConfig()};
  for (const RawFrame& raw : frames(SyntheticConfig(), 3)) {
    FrameMeta meta;
    ASSERT_TRUE(logic.account(raw, &meta, nullptr));
    cv::Mat rgb, depth;
    logic.convertColour(raw, &rgb);
    logic.convertDepth(raw, &depth);
    EXPECT_EQ(rgb.type(), CV_8UC3);
    EXPECT_EQ(depth.type(), CV_16UC1);
    EXPECT_EQ(rgb.size(), cv::Size(640, 480));
    EXPECT_EQ(cv::norm(rgb, raw.colour, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(depth, raw.depth, cv::NORM_INF), 0.0);
  }
  EXPECT_EQ(logic.stats().frames, 3);
}

TEST_F(FramePublisherLogicTest, ConvertsStraightIntoTheCallersBuffer) {
  SyntheticConfig c;
  c.bayer = true;
  const RawFrame raw = frames(c, 1)[0];
  FramePublisherLogic logic{PublisherConfig()};
  std::vector<uint8_t> rgb_buffer(640 * 480 * 3), depth_buffer(640 * 480 * 2);
  cv::Mat rgb(480, 640, CV_8UC3, rgb_buffer.data()), depth(480, 640, CV_16UC1, depth_buffer.data());
  logic.convertColour(raw, &rgb);
  logic.convertDepth(raw, &depth);
  EXPECT_EQ(rgb.data, rgb_buffer.data());  // not reallocated: written in place
  EXPECT_EQ(depth.data, depth_buffer.data());
  EXPECT_EQ(cv::norm(depth, raw.depth, cv::NORM_INF), 0.0);
}

// The GRBG mosaic of `rgb`, built here from the definition (not with the code under test).
cv::Mat grbg(const cv::Mat& rgb) {
  cv::Mat m(rgb.size(), CV_8UC1);
  for (int v = 0; v < rgb.rows; ++v) {
    for (int u = 0; u < rgb.cols; ++u) {
      const cv::Vec3b p = rgb.at<cv::Vec3b>(v, u);  // R G B
      const bool even_row = v % 2 == 0, even_col = u % 2 == 0;
      m.at<uint8_t>(v, u) = even_row ? (even_col ? p[1] : p[0]) : (even_col ? p[2] : p[1]);
    }
  }
  return m;
}

TEST_F(FramePublisherLogicTest, BayerInputIsDebayeredToTheRightColours) {
  // Six saturated bars 40 px wide: inside each (2 px from its edges) the
  // debayered colour must be the bar's exactly, R and B not swapped.
  const cv::Mat truth = SyntheticSource::colourPattern(0, 640, 480);
  RawFrame raw;
  raw.colour = grbg(truth);
  raw.colour_format = ColourFormat::kBayerGrbg8;
  raw.depth = cv::Mat(480, 640, CV_16UC1, cv::Scalar(1000));
  for (const char* method : {"bilinear", "edge_aware"}) {
    PublisherConfig pc;
    pc.debayer = method;
    FramePublisherLogic logic(pc);
    ASSERT_TRUE(logic.check(raw, nullptr));
    cv::Mat rgb;
    logic.convertColour(raw, &rgb);
    ASSERT_EQ(rgb.type(), CV_8UC3);
    int wrong = 0;
    for (int v = 4; v < 476; ++v) {
      for (int u = 0; u < 640; ++u) {
        const int in_bar = u % 40;
        if (in_bar < 2 || in_bar > 37 || u < 4 || u > 635) continue;
        if (rgb.at<cv::Vec3b>(v, u) != truth.at<cv::Vec3b>(v, u)) ++wrong;
      }
    }
    EXPECT_EQ(wrong, 0) << method << ": pixels of the wrong colour; at the first red bar: "
                        << rgb.at<cv::Vec3b>(240, 20);
    EXPECT_EQ(rgb.at<cv::Vec3b>(240, 20), cv::Vec3b(255, 0, 0)) << method;   // red
    EXPECT_EQ(rgb.at<cv::Vec3b>(240, 100), cv::Vec3b(0, 0, 255)) << method;  // blue
  }
}

TEST_F(FramePublisherLogicTest, TheRegistrationFlagChoosesTopicFrameAndCameraInfo) {
  PublisherConfig pc;
  FramePublisherLogic logic(pc);
  DeviceInfo device;
  const CameraModels models =
      resolveCameraModels(dataFile("rgb_calibration.yaml"), dataFile("depth_calibration.yaml"), device, 640, 480);
  for (bool registered : {true, false}) {
    SyntheticConfig c;
    c.registered = registered;
    const RawFrame raw = frames(c, 1)[0];
    FrameMeta meta;
    ASSERT_TRUE(logic.account(raw, &meta, nullptr));
    EXPECT_EQ(meta.depth_registered, registered);
    const DepthOutput out = logic.depthOutput(meta.depth_registered, models);
    if (registered) {
      EXPECT_STREQ(out.ns, "depth_registered");
      EXPECT_EQ(out.frame_id, "camera_rgb_optical_frame");
      EXPECT_DOUBLE_EQ(out.calibration->fx(), 517.3);  // the colour camera's
    } else {
      EXPECT_STREQ(out.ns, "depth");
      EXPECT_EQ(out.frame_id, "camera_depth_optical_frame");
      EXPECT_DOUBLE_EQ(out.calibration->fx(), 580.5);  // the depth camera's
    }
  }
  // A source asked not to register does not flag its frames registered.
  SyntheticConfig c;
  SourceConfig sc;
  sc.depth_registration = false;
  EXPECT_FALSE(frames(c, 1, sc)[0].registered);
}

TEST_F(FramePublisherLogicTest, StampsAreTheCaptureTimesOnTheHostClockAndIncrease) {
  PublisherConfig pc;
  pc.stamp.fixed_latency_s = 0.02;  // the synthetic source's latency
  FramePublisherLogic logic(pc);
  SyntheticConfig c;
  c.clock_drift_ppm = 50.0;
  std::vector<RawFrame> raws = frames(c, 300);
  std::mt19937 rng(7);
  std::exponential_distribution<double> jitter(1.0 / 0.004);
  double last_rgb = -1.0, last_depth = -1.0;
  for (size_t k = 0; k < raws.size(); ++k) {
    RawFrame& raw = raws[k];
    raw.host_time_s += jitter(rng);  // transport jitter on top of the latency
    FrameMeta meta;
    ASSERT_TRUE(logic.account(raw, &meta, nullptr));
    EXPECT_GT(meta.rgb_stamp_s, last_rgb);
    EXPECT_GT(meta.depth_stamp_s, last_depth);
    last_rgb = meta.rgb_stamp_s;
    last_depth = meta.depth_stamp_s;
    const double depth_capture = 2000.0 + static_cast<double>(k) / 30.0;
    if (k >= 30) {
      EXPECT_NEAR(meta.depth_stamp_s, depth_capture, 0.001) << "frame " << k;
      EXPECT_NEAR(meta.rgb_stamp_s - meta.depth_stamp_s, 0.004, 1e-4) << "frame " << k;
    }
    EXPECT_LE(meta.rgb_stamp_s, raw.host_time_s);  // never after the arrival
  }
  EXPECT_EQ(logic.stats().stamp_clamps, 0);
  EXPECT_EQ(logic.stampMapper().resets(), 0);
}

TEST_F(FramePublisherLogicTest, HostStampsAreTheArrivalTimes) {
  PublisherConfig pc;
  pc.stamp_source = "host";
  FramePublisherLogic logic(pc);
  for (const RawFrame& raw : frames(SyntheticConfig(), 5)) {
    FrameMeta meta;
    ASSERT_TRUE(logic.account(raw, &meta, nullptr));
    EXPECT_DOUBLE_EQ(meta.rgb_stamp_s, raw.host_time_s);
    EXPECT_DOUBLE_EQ(meta.depth_stamp_s, raw.host_time_s);
  }
}

TEST_F(FramePublisherLogicTest, LostFramesAreCountedFromTheFrameCounter) {
  SyntheticConfig c;
  c.drop_every = 4;  // frames 4, 8, 12, ... never arrive
  FramePublisherLogic logic{PublisherConfig()};
  int64_t seen = 0;
  for (const RawFrame& raw : frames(c, 30)) {
    FrameMeta meta;
    ASSERT_TRUE(logic.account(raw, &meta, nullptr));
    EXPECT_EQ(meta.dropped_before, raw.frame_index > 1 && (raw.frame_index - 1) % 4 == 0 ? 1 : 0)
        << "index " << raw.frame_index;
    seen = raw.frame_index;
  }
  EXPECT_EQ(logic.stats().dropped, seen - 30);
  EXPECT_EQ(logic.stats().dropped, 9);  // 30 of the first 39 captured
}

TEST_F(FramePublisherLogicTest, LostFramesAreCountedFromCaptureTimesWithoutACounter) {
  SyntheticConfig c;
  c.drop_every = 3;
  c.with_frame_index = false;  // libfreenect has no frame counter
  FramePublisherLogic logic{PublisherConfig()};
  for (const RawFrame& raw : frames(c, 20)) {
    FrameMeta meta;
    ASSERT_TRUE(logic.account(raw, &meta, nullptr));
  }
  EXPECT_EQ(logic.stats().dropped, 9);  // 20 frames delivered of the first 29 captured
}

TEST_F(FramePublisherLogicTest, ARestartedCounterIsNotCountedAsLoss) {
  FramePublisherLogic logic{PublisherConfig()};
  std::vector<RawFrame> first = frames(SyntheticConfig(), 5);
  std::vector<RawFrame> second = frames(SyntheticConfig(), 5);  // the device restarted: indices 1..5 again
  for (RawFrame& f : second) f.host_time_s += 10.0;
  FrameMeta meta;
  for (const RawFrame& f : first) ASSERT_TRUE(logic.account(f, &meta, nullptr));
  for (const RawFrame& f : second) ASSERT_TRUE(logic.account(f, &meta, nullptr));
  EXPECT_EQ(logic.stats().dropped, 0);
  EXPECT_EQ(logic.stats().index_restarts, 1);
  EXPECT_EQ(logic.stampMapper().resets(), 1);
  // The new model: capture + the 20 ms latency (no fixed_latency_s here).
  EXPECT_NEAR(meta.depth_stamp_s, second.back().host_time_s - 0.004, 0.002);
}

TEST_F(FramePublisherLogicTest, FramesOfTheWrongSizeOrTypeAreRejectedWithTheReason) {
  FramePublisherLogic logic{PublisherConfig()};
  SourceConfig small;
  small.width = 320;
  small.height = 240;
  const RawFrame raw = frames(SyntheticConfig(), 1, small)[0];
  FrameMeta meta;
  std::string why;
  EXPECT_FALSE(logic.account(raw, &meta, &why));
  EXPECT_NE(why.find("320x240"), std::string::npos) << why;
  EXPECT_NE(why.find("640x480"), std::string::npos) << why;
  RawFrame bad = frames(SyntheticConfig(), 1)[0];
  bad.depth.convertTo(bad.depth, CV_32FC1);
  EXPECT_FALSE(logic.account(bad, &meta, &why));
  EXPECT_NE(why.find("16UC1"), std::string::npos) << why;
  EXPECT_EQ(logic.stats().rejected, 2);
  EXPECT_EQ(logic.stats().frames, 0);
}

TEST_F(FramePublisherLogicTest, CameraInfoComesFromTheYamlOrTheDevice) {
  DeviceInfo device;
  device.colour_hfov_rad = 2.0 * std::atan(320.0 / 570.3);
  device.depth_hfov_rad = 0.0;  // unknown
  CameraModels m = resolveCameraModels(dataFile("rgb_calibration.yaml"), "", device, 640, 480);
  EXPECT_DOUBLE_EQ(m.rgb.fx(), 517.3);
  EXPECT_DOUBLE_EQ(m.rgb.D[0], 0.2624);
  EXPECT_EQ(m.rgb_source, dataFile("rgb_calibration.yaml"));
  EXPECT_DOUBLE_EQ(m.depth.fx(), 525.0);  // nominal
  m = resolveCameraModels("", "", device, 640, 480);
  EXPECT_NEAR(m.rgb.fx(), 570.3, 1e-9);
  EXPECT_EQ(m.rgb_source, "the device's field of view");
  try {
    resolveCameraModels(dataFile("small_calibration.yaml"), "", device, 640, 480);
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("rgb_calibration_file"), std::string::npos) << what;
    EXPECT_NE(what.find("320x240"), std::string::npos) << what;
  }
}

TEST_F(FramePublisherLogicTest, BadConfigurationsAreNamed) {
  auto error = [](PublisherConfig pc) {
    try {
      FramePublisherLogic logic(pc);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  PublisherConfig pc;
  pc.stamp_source = "gps";
  EXPECT_NE(error(pc).find("stamp_source"), std::string::npos);
  pc = PublisherConfig();
  pc.debayer = "vng";
  EXPECT_NE(error(pc).find("debayer"), std::string::npos);
  pc = PublisherConfig();
  pc.frames.depth_optical = pc.frames.rgb_optical;
  EXPECT_NE(error(pc).find("depth_optical_frame"), std::string::npos);
  pc = PublisherConfig();
  pc.frames.link = "/camera_link";
  EXPECT_NE(error(pc).find("camera_link_frame"), std::string::npos);
}

}  // namespace
}  // namespace groundfusion_camera
