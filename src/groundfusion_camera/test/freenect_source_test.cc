// The libfreenect backend without a Kinect: the errors of a missing device
// and of an unsupported mode, and the retry loop. (libfreenect's fakenect
// playback library cannot stand in for a Kinect here: Debian's 0.5.3 offers
// 11-bit depth and RGB only and aborts on the registered-depth and Bayer modes.)
#include "groundfusion_camera/freenect_source.h"

#include <gtest/gtest.h>

#include "groundfusion_camera/source_supervisor.h"

namespace groundfusion_camera {
namespace {

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

TEST(FreenectSourceTest, NoDeviceIsSaidInSoManyWords) {
  FreenectSource s;
  const SourceStatus st = s.open(SourceConfig());
  ASSERT_EQ(st.error, SourceError::kNoDevice) << st.message;
  EXPECT_TRUE(contains(st.message, "no device")) << st.message;
  EXPECT_TRUE(contains(st.message, "Kinect")) << st.message;
  EXPECT_FALSE(s.isOpen());
  RawFrame f;
  EXPECT_FALSE(s.grab(0.01, &f).ok());
}

TEST(FreenectSourceTest, AnUnknownSerialIsNoDevice) {
  FreenectSource s;
  SourceConfig c;
  c.device = "A00362A12345";
  const SourceStatus st = s.open(c);
  EXPECT_EQ(st.error, SourceError::kNoDevice) << st.message;
  EXPECT_TRUE(contains(st.message, "no device")) << st.message;
}

TEST(FreenectSourceTest, AnUnsupportedModeNamesTheSupportedOne) {
  FreenectSource s;
  SourceConfig c;
  c.width = 1280;
  c.height = 1024;
  const SourceStatus st = s.open(c);
  EXPECT_EQ(st.error, SourceError::kUnsupportedMode);
  EXPECT_TRUE(contains(st.message, "mode 1280x1024@30 not supported")) << st.message;
  EXPECT_TRUE(contains(st.message, "supported modes 640x480@30")) << st.message;
}

TEST(FreenectSourceTest, AnInvalidColourFormatIsNamed) {
  FreenectSource s;
  SourceConfig c;
  c.colour_format = "yuv";
  const SourceStatus st = s.open(c);
  EXPECT_EQ(st.error, SourceError::kInvalidConfig);
  EXPECT_TRUE(contains(st.message, "colour_format")) << st.message;
}

TEST(FreenectSourceTest, TheRetryLoopCountsItsAttemptsAndSurvivesThem) {
  SupervisorConfig sc;
  sc.retry_period_s = 1.0;
  SourceSupervisor sup(sc, std::make_unique<FreenectSource>(), SourceConfig());
  RawFrame f;
  for (int i = 0; i < 25; ++i) {
    const StepResult r = sup.step(i * 1.0, &f);
    ASSERT_EQ(r.event, StepEvent::kOpenFailed);
    EXPECT_TRUE(contains(r.status.message, "no device")) << r.status.message;
  }
  EXPECT_EQ(sup.attempts(), 25);  // each one a full freenect_init / freenect_shutdown
  EXPECT_EQ(sup.opens(), 0);
}

}  // namespace
}  // namespace groundfusion_camera
