#include "groundfusion_camera/source_supervisor.h"

#include <gtest/gtest.h>

#include "groundfusion_camera/synthetic_source.h"

namespace groundfusion_camera {
namespace {

// A source that plays a script of grab() results.
class ScriptedSource : public FrameSource {
 public:
  explicit ScriptedSource(std::vector<SourceError> grabs) : grabs_(std::move(grabs)) {}
  const char* backend() const override { return "scripted"; }
  SourceStatus open(const SourceConfig&) override {
    open_ = true;
    return SourceStatus::Ok();
  }
  SourceStatus grab(double, RawFrame*) override {
    const SourceError e = next_ < grabs_.size() ? grabs_[next_++] : SourceError::kTimeout;
    if (e == SourceError::kNone) return SourceStatus::Ok();
    if (e != SourceError::kTimeout) open_ = false;
    return SourceStatus::Fail(e, toString(e));
  }
  void close() override { open_ = false; }
  bool isOpen() const override { return open_; }
  DeviceInfo deviceInfo() const override { return DeviceInfo(); }

 private:
  std::vector<SourceError> grabs_;
  size_t next_ = 0;
  bool open_ = false;
};

SyntheticConfig virtualClock() {
  SyntheticConfig c;
  c.realtime = false;
  return c;
}

TEST(SourceSupervisorTest, RetriesEveryRetryPeriodAndCountsTheAttempts) {
  SyntheticConfig c = virtualClock();
  c.fail_opens = 3;
  SupervisorConfig sc;
  sc.retry_period_s = 2.0;
  SourceSupervisor sup(sc, std::make_unique<SyntheticSource>(c, [] { return 0.0; }), SourceConfig());
  RawFrame f;
  StepResult r = sup.step(0.0, &f);
  EXPECT_EQ(r.event, StepEvent::kOpenFailed);
  EXPECT_NE(r.status.message.find("no device"), std::string::npos) << r.status.message;
  EXPECT_DOUBLE_EQ(r.wait_s, 2.0);
  EXPECT_EQ(sup.attempts(), 1);
  // Not before the retry period.
  r = sup.step(1.0, &f);
  EXPECT_EQ(r.event, StepEvent::kIdle);
  EXPECT_DOUBLE_EQ(r.wait_s, 1.0);
  EXPECT_EQ(sup.attempts(), 1);
  EXPECT_EQ(sup.step(2.0, &f).event, StepEvent::kOpenFailed);
  EXPECT_EQ(sup.step(4.0, &f).event, StepEvent::kOpenFailed);
  EXPECT_EQ(sup.attempts(), 3);
  EXPECT_EQ(sup.state(), SupervisorState::kWaiting);
  EXPECT_EQ(sup.step(6.0, &f).event, StepEvent::kOpened);
  EXPECT_EQ(sup.attempts(), 4);
  EXPECT_EQ(sup.opens(), 1);
  EXPECT_EQ(sup.step(6.1, &f).event, StepEvent::kFrame);
  EXPECT_EQ(sup.state(), SupervisorState::kStreaming);
  EXPECT_EQ(sup.frames(), 1);
}

TEST(SourceSupervisorTest, AnUnpluggedDeviceIsClosedAndReopened) {
  SyntheticConfig c = virtualClock();
  c.disconnect_after_frames = 5;
  SupervisorConfig sc;
  SourceSupervisor sup(sc, std::make_unique<SyntheticSource>(c, [] { return 0.0; }), SourceConfig());
  RawFrame f;
  double t = 0.0;
  ASSERT_EQ(sup.step(t, &f).event, StepEvent::kOpened);
  for (int k = 0; k < 5; ++k) ASSERT_EQ(sup.step(t += 0.033, &f).event, StepEvent::kFrame);
  const StepResult lost = sup.step(t += 0.033, &f);
  EXPECT_EQ(lost.event, StepEvent::kLost);
  EXPECT_NE(lost.status.message.find("unplugged"), std::string::npos) << lost.status.message;
  EXPECT_FALSE(sup.source().isOpen());
  EXPECT_EQ(sup.losses(), 1);
  EXPECT_EQ(sup.step(t + 1.0, &f).event, StepEvent::kIdle);
  EXPECT_EQ(sup.step(t + sc.retry_period_s, &f).event, StepEvent::kOpened);
  EXPECT_EQ(sup.step(t + sc.retry_period_s + 0.033, &f).event, StepEvent::kFrame);
  EXPECT_EQ(sup.opens(), 2);
  EXPECT_EQ(sup.lastFailure().error, SourceError::kDisconnected);
}

TEST(SourceSupervisorTest, NoFramesForTooLongIsALostStream) {
  SupervisorConfig sc;
  sc.no_frame_timeout_s = 3.0;
  SourceSupervisor sup(sc, std::make_unique<ScriptedSource>(std::vector<SourceError>{SourceError::kNone}),
                       SourceConfig());
  RawFrame f;
  ASSERT_EQ(sup.step(0.0, &f).event, StepEvent::kOpened);
  ASSERT_EQ(sup.step(0.1, &f).event, StepEvent::kFrame);
  EXPECT_EQ(sup.step(1.0, &f).event, StepEvent::kNoFrame);
  EXPECT_EQ(sup.step(3.0, &f).event, StepEvent::kNoFrame);
  const StepResult r = sup.step(3.2, &f);
  EXPECT_EQ(r.event, StepEvent::kLost);
  EXPECT_NE(r.status.message.find("no frames for"), std::string::npos) << r.status.message;
  EXPECT_FALSE(sup.source().isOpen());
  EXPECT_EQ(sup.losses(), 1);
}

TEST(SourceSupervisorTest, ARecordingThatEndsIsNotReopened) {
  SourceSupervisor sup(SupervisorConfig(),
                       std::make_unique<ScriptedSource>(
                           std::vector<SourceError>{SourceError::kNone, SourceError::kEndOfRecording}),
                       SourceConfig());
  RawFrame f;
  ASSERT_EQ(sup.step(0.0, &f).event, StepEvent::kOpened);
  ASSERT_EQ(sup.step(0.1, &f).event, StepEvent::kFrame);
  EXPECT_EQ(sup.step(0.2, &f).event, StepEvent::kFinished);
  EXPECT_EQ(sup.state(), SupervisorState::kFinished);
  EXPECT_EQ(sup.step(100.0, &f).event, StepEvent::kIdle);
  EXPECT_EQ(sup.attempts(), 1);
  EXPECT_EQ(sup.losses(), 0);
}

TEST(SourceSupervisorTest, BadPeriodsAreNamed) {
  SupervisorConfig sc;
  sc.retry_period_s = 0.0;
  try {
    sc.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("retry_period_s"), std::string::npos);
  }
  sc = SupervisorConfig();
  sc.no_frame_timeout_s = 0.1;  // below grab_timeout_s
  EXPECT_THROW(sc.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion_camera
