// The OpenNI2 backend without a camera: the errors of a missing device, the
// retry loop, the modes of Debian's DummyDevice driver (a test device reached
// by the URI "Dummy": 320x240 depth and colour, no registration, no mirroring),
// and the playback of .oni recordings written by oni_writer.
#include "groundfusion_camera/openni2_source.h"

#include <gtest/gtest.h>

#include "groundfusion_camera/frame_publisher_logic.h"
#include "groundfusion_camera/source_supervisor.h"
#include "groundfusion_camera/synthetic_source.h"
#include "oni_writer.h"
#include "test_util.h"

namespace groundfusion_camera {
namespace {

using testing::TempDir;

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

TEST(OpenNI2SourceTest, NoDeviceIsSaidInSoManyWords) {
  OpenNI2Source s;
  const SourceStatus st = s.open(SourceConfig());
  EXPECT_EQ(st.error, SourceError::kNoDevice);
  EXPECT_TRUE(contains(st.message, "no device")) << st.message;
  EXPECT_TRUE(contains(st.message, "freenect")) << "the Kinect v1 hint: " << st.message;
  EXPECT_FALSE(s.isOpen());
  RawFrame f;
  EXPECT_FALSE(s.grab(0.01, &f).ok());
}

TEST(OpenNI2SourceTest, AnUnknownUriOrAMissingRecordingIsNamed) {
  OpenNI2Source s;
  SourceConfig c;
  c.device = "1d27/0601@9/9";
  SourceStatus st = s.open(c);
  EXPECT_EQ(st.error, SourceError::kNoDevice);
  EXPECT_TRUE(contains(st.message, "no device")) << st.message;
  EXPECT_TRUE(contains(st.message, "1d27/0601@9/9")) << st.message;
  c.device = "/nonexistent/run.oni";
  st = s.open(c);
  EXPECT_EQ(st.error, SourceError::kNoDevice);
  EXPECT_TRUE(contains(st.message, "/nonexistent/run.oni")) << st.message;
  c = SourceConfig();
  c.device_index = 3;
  EXPECT_EQ(s.open(c).error, SourceError::kNoDevice);
}

TEST(OpenNI2SourceTest, TheRetryLoopCountsItsAttempts) {
  SupervisorConfig sc;
  sc.retry_period_s = 2.0;
  SourceSupervisor sup(sc, std::make_unique<OpenNI2Source>(), SourceConfig());
  RawFrame f;
  int failed = 0;
  for (double t = 0.0; t <= 10.0 + 1e-9; t += 0.5) {
    const StepResult r = sup.step(t, &f);
    if (r.event == StepEvent::kOpenFailed) {
      ++failed;
      EXPECT_TRUE(contains(r.status.message, "no device")) << r.status.message;
    } else {
      EXPECT_EQ(r.event, StepEvent::kIdle);
    }
  }
  EXPECT_EQ(failed, 6);  // at 0, 2, 4, 6, 8 and 10 s
  EXPECT_EQ(sup.attempts(), 6);
  EXPECT_EQ(sup.opens(), 0);
  EXPECT_EQ(sup.lastFailure().error, SourceError::kNoDevice);
}

TEST(OpenNI2SourceTest, AnUnsupportedModeListsTheSupportedOnes) {
  OpenNI2Source s;
  SourceConfig c;
  c.device = "Dummy";  // 320x240 only
  const SourceStatus st = s.open(c);
  if (st.error == SourceError::kNoDevice) GTEST_SKIP() << "no DummyDevice driver: " << st.message;
  EXPECT_EQ(st.error, SourceError::kUnsupportedMode);
  EXPECT_TRUE(contains(st.message, "640x480@30")) << st.message;
  EXPECT_TRUE(contains(st.message, "supported modes 320x240@30")) << st.message;
  EXPECT_FALSE(s.isOpen());
}

TEST(OpenNI2SourceTest, StreamsFromTheDummyDevice) {
  OpenNI2Source s;
  SourceConfig c;
  c.device = "Dummy";
  c.width = 320;
  c.height = 240;
  const SourceStatus st = s.open(c);
  if (st.error == SourceError::kNoDevice) GTEST_SKIP() << "no DummyDevice driver: " << st.message;
  ASSERT_TRUE(st.ok()) << st.message;
  const DeviceInfo d = s.deviceInfo();
  EXPECT_FALSE(d.registered);  // the dummy cannot register: said, not pretended
  bool said = false;
  for (const std::string& n : d.notes) said = said || contains(n, "registration");
  EXPECT_TRUE(said);
  RawFrame previous;
  for (int k = 0; k < 5; ++k) {
    RawFrame f;
    const SourceStatus g = s.grab(1.0, &f);
    ASSERT_TRUE(g.ok()) << g.message;
    EXPECT_EQ(f.depth.type(), CV_16UC1);
    EXPECT_EQ(f.colour.type(), CV_8UC3);
    EXPECT_EQ(f.depth.size(), cv::Size(320, 240));
    EXPECT_FALSE(f.registered);
    EXPECT_TRUE(f.has_frame_index);
    EXPECT_EQ(f.depth.at<uint16_t>(0, 5), 2000);  // the dummy's top row
    if (k > 0) {
      EXPECT_GT(f.frame_index, previous.frame_index);
      EXPECT_GT(f.depth_device_time_us, previous.depth_device_time_us);
    }
    previous = f;
  }
  s.close();
  EXPECT_FALSE(s.isOpen());
  // Reopening works (the nodelet reopens after every failure).
  ASSERT_TRUE(s.open(c).ok());
  RawFrame f;
  EXPECT_TRUE(s.grab(1.0, &f).ok());
}

// n frames of the synthetic pattern at 30 Hz; the frame `lost` (0: none) was
// lost while recording: a gap in the timestamps.
std::vector<testing::OniFrame> recordingFrames(int n, int lost) {
  std::vector<testing::OniFrame> frames;
  int k = 0;
  for (int i = 0; i < n; ++i, ++k) {
    if (lost > 0 && k == lost) ++k;
    testing::OniFrame f;
    f.timestamp_us = 5000000 + uint64_t(k) * 33333;
    f.depth = SyntheticSource::depthPattern(k, 640, 480);
    f.rgb = SyntheticSource::colourPattern(k, 640, 480);
    frames.push_back(f);
  }
  return frames;
}

TEST(OpenNI2SourceTest, PlaysBackAnOniRecording) {
  TempDir dir;
  const std::vector<testing::OniFrame> written = recordingFrames(12, 7);
  testing::writeOniFile(dir.file("run.oni"), 30, written);
  OpenNI2Source s;
  SourceConfig c;
  c.device = dir.file("run.oni");
  c.oni_depth_registered = true;
  const SourceStatus st = s.open(c);
  ASSERT_TRUE(st.ok()) << st.message;
  EXPECT_TRUE(s.deviceInfo().is_recording);
  EXPECT_TRUE(s.deviceInfo().registered);
  FramePublisherLogic logic{PublisherConfig()};
  std::vector<RawFrame> read;
  SourceStatus g;
  while ((g = s.grab(2.0, &read.emplace_back())).ok()) {
  }
  read.pop_back();
  EXPECT_EQ(g.error, SourceError::kEndOfRecording) << g.message;
  EXPECT_TRUE(contains(g.message, "end of the recording")) << g.message;
  // Every frame (the player may drop the very first while the second stream starts).
  ASSERT_GE(read.size(), written.size() - 1);
  const size_t offset = written.size() - read.size();
  for (size_t i = 0; i < read.size(); ++i) {
    const RawFrame& f = read[i];
    const testing::OniFrame& w = written[i + offset];
    EXPECT_FALSE(f.has_frame_index);  // the recorder's numbers, not the device's
    EXPECT_EQ(f.depth_device_time_us, static_cast<int64_t>(w.timestamp_us));
    EXPECT_EQ(f.colour_device_time_us, static_cast<int64_t>(w.timestamp_us));
    EXPECT_TRUE(f.registered);
    EXPECT_EQ(cv::norm(f.depth, w.depth, cv::NORM_INF), 0.0) << "frame " << i + offset;
    EXPECT_EQ(cv::norm(f.colour, w.rgb, cv::NORM_INF), 0.0) << "frame " << i + offset;
    FrameMeta meta;
    ASSERT_TRUE(logic.account(f, &meta, nullptr));
  }
  EXPECT_EQ(logic.stats().dropped, 1);  // the timestamp gap at frame 7
  EXPECT_FALSE(s.isOpen());
}

TEST(OpenNI2SourceTest, ALoopingRecordingRestartsTheCounterAndTheClockModel) {
  TempDir dir;
  testing::writeOniFile(dir.file("loop.oni"), 30, recordingFrames(8, 0));
  OpenNI2Source s;
  SourceConfig c;
  c.device = dir.file("loop.oni");
  c.oni_loop = true;
  ASSERT_TRUE(s.open(c).ok());
  FramePublisherLogic logic{PublisherConfig()};
  double last = -1.0;
  for (int k = 0; k < 20; ++k) {
    RawFrame f;
    const SourceStatus g = s.grab(2.0, &f);
    ASSERT_TRUE(g.ok()) << g.message;
    EXPECT_FALSE(f.registered);  // a recording does not say; oni_depth_registered is false
    FrameMeta meta;
    ASSERT_TRUE(logic.account(f, &meta, nullptr));
    EXPECT_GT(meta.depth_stamp_s, last);
    last = meta.depth_stamp_s;
  }
  EXPECT_GE(logic.stampMapper().resets(), 1);  // the timestamps went back to the start
  EXPECT_EQ(logic.stats().dropped, 0);
}

TEST(OpenNI2SourceTest, ARecordingOfAnotherSizeIsRefused) {
  TempDir dir;
  testing::writeOniFile(dir.file("run.oni"), 30, recordingFrames(3, 0));
  OpenNI2Source s;
  SourceConfig c;
  c.device = dir.file("run.oni");
  c.width = 320;
  c.height = 240;
  const SourceStatus st = s.open(c);
  EXPECT_EQ(st.error, SourceError::kUnsupportedMode);
  EXPECT_TRUE(contains(st.message, "640x480")) << st.message;
  EXPECT_TRUE(contains(st.message, "320x240")) << st.message;
}

}  // namespace
}  // namespace groundfusion_camera
