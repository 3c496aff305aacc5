#include "groundfusion_camera/stamp_mapper.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace groundfusion_camera {
namespace {

TEST(TickUnwrapperTest, ContinuesAcrossThe32BitWrapOfTheKinectsSixtyMegahertzClock) {
  TickUnwrapper u(32, 60000000);
  // Start half a second before the wrap; a frame every 2,000,000 ticks (33.3 ms).
  uint64_t raw = (uint64_t{1} << 32) - 30000000;
  int64_t previous = u.toMicroseconds(raw);
  for (int i = 0; i < 100; ++i) {
    raw = (raw + 2000000) & 0xFFFFFFFFu;
    const int64_t us = u.toMicroseconds(raw);
    EXPECT_NEAR(us - previous, 33333, 1) << "frame " << i;
    previous = us;
  }
  EXPECT_EQ(u.wraps(), 1);
}

TEST(TickUnwrapperTest, ASmallStepBackIsAnEarlierTimeNotAWrap) {
  TickUnwrapper u(32, 60000000);
  const int64_t a = u.toMicroseconds(0xFFFFFF00u);
  const int64_t b = u.toMicroseconds(0x00000100u);  // just past the wrap
  const int64_t c = u.toMicroseconds(0xFFFFFFF0u);  // the other stream, just before it
  EXPECT_GT(b, a);
  EXPECT_LT(c, b);
  EXPECT_GT(c, a);
  EXPECT_EQ(u.wraps(), 0);  // went forward over the wrap and back again
}

TEST(TickUnwrapperTest, RefusesBadArguments) {
  EXPECT_THROW(TickUnwrapper(0, 1), std::invalid_argument);
  EXPECT_THROW(TickUnwrapper(64, 1), std::invalid_argument);
  EXPECT_THROW(TickUnwrapper(32, 0), std::invalid_argument);
}

// A device clock `offset` behind the host, running `drift_ppm` fast; frames at
// 30 Hz arriving 5 ms after capture plus exponential jitter and rare stalls.
struct Stream {
  double drift_ppm = 40.0;
  double device_start_s = 12.0;
  double host_start_s = 1.7e9;
  double min_latency_s = 0.005;
  double jitter_mean_s = 0.003;
  double stall_probability = 0.01;
  double stall_s = 0.08;
  std::mt19937 rng{42};

  double captureHost(int k) const { return host_start_s + k / 30.0; }
  int64_t deviceUs(int k) const {
    return std::llround((device_start_s + k / 30.0 * (1.0 + drift_ppm * 1e-6)) * 1e6);
  }
  double arrival(int k) {
    std::exponential_distribution<double> jitter(1.0 / jitter_mean_s);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    return captureHost(k) + min_latency_s + jitter(rng) + (u(rng) < stall_probability ? stall_s : 0.0);
  }
};

TEST(StampMapperTest, RecoversTheCaptureTimeUnderJitterStallsAndDrift) {
  StampMapper::Config c;
  c.fixed_latency_s = 0.005;
  StampMapper m(c);
  Stream s;
  double worst = 0.0, sum = 0.0, previous = -1e300;
  int n = 0;
  for (int k = 0; k < 30 * 120; ++k) {  // two minutes
    const double arrival = s.arrival(k);
    const double stamp = m.update(s.deviceUs(k), arrival);
    EXPECT_LE(stamp, arrival - c.fixed_latency_s + 1e-9) << "a stamp after the frame arrived, frame " << k;
    EXPECT_GT(stamp, previous) << "frame " << k;
    previous = stamp;
    if (k >= 60) {  // after two seconds
      const double e = std::abs(stamp - s.captureHost(k));
      worst = std::max(worst, e);
      sum += e;
      ++n;
    }
  }
  EXPECT_LT(worst, 0.002) << "worst stamp error (s)";
  EXPECT_LT(sum / n, 0.0005) << "mean stamp error (s)";
  EXPECT_EQ(m.resets(), 0);
}

TEST(StampMapperTest, AHostStallIsMappedWithTheModelNotAReset) {
  StampMapper m;
  Stream s;
  s.stall_probability = 0.0;
  for (int k = 0; k < 90; ++k) m.update(s.deviceUs(k), s.arrival(k));
  // Frame 90 arrives two seconds late.
  const double stamp = m.update(s.deviceUs(90), s.captureHost(90) + 2.0);
  EXPECT_NEAR(stamp, s.captureHost(90), 0.02);
  EXPECT_EQ(m.resets(), 0);
  EXPECT_EQ(m.lateSamples(), 1);
  for (int k = 91; k < 120; ++k) EXPECT_NEAR(m.update(s.deviceUs(k), s.arrival(k)), s.captureHost(k), 0.02);
  EXPECT_EQ(m.resets(), 0);
}

TEST(StampMapperTest, ADeviceClockThatRestartsResetsTheModelAtOnce) {
  StampMapper m;
  Stream s;
  for (int k = 0; k < 90; ++k) m.update(s.deviceUs(k), s.arrival(k));
  // The device restarts: its clock is back at zero, the host goes on.
  Stream after = s;
  after.device_start_s = 0.0;
  double stamp = m.update(after.deviceUs(90), after.arrival(90));
  EXPECT_EQ(m.resets(), 1);
  EXPECT_NEAR(stamp, s.captureHost(90), 0.05);
  for (int k = 91; k < 150; ++k) stamp = m.update(after.deviceUs(k), after.arrival(k));
  EXPECT_NEAR(stamp, s.captureHost(149), 0.01);
  EXPECT_EQ(m.resets(), 1);
}

TEST(StampMapperTest, ADeviceClockThatJumpsAheadResetsTheModelAtOnce) {
  StampMapper m;
  Stream s;
  for (int k = 0; k < 90; ++k) m.update(s.deviceUs(k), s.arrival(k));
  Stream after = s;
  after.device_start_s = s.device_start_s + 100.0;
  const double stamp = m.update(after.deviceUs(90), after.arrival(90));
  EXPECT_EQ(m.resets(), 1);
  EXPECT_NEAR(stamp, s.captureHost(90), 0.05);
}

TEST(StampMapperTest, AStoppedDeviceClockResetsAfterTheConfirmingSamples) {
  StampMapper::Config c;
  c.reset_confirm_samples = 3;
  StampMapper m(c);
  Stream s;
  s.stall_probability = 0.0;
  for (int k = 0; k < 90; ++k) m.update(s.deviceUs(k), s.arrival(k));
  // The device clock stood still for 5 s, then goes on from where it was.
  for (int k = 90; k < 93; ++k) m.update(s.deviceUs(k), s.arrival(k) + 5.0);
  EXPECT_EQ(m.resets(), 1);
  EXPECT_EQ(m.lateSamples(), 2);
  EXPECT_NEAR(m.update(s.deviceUs(93), s.arrival(93) + 5.0), s.captureHost(93) + 5.0, 0.02);
}

TEST(StampMapperTest, KinectTicksAcrossTheCounterWrapGiveContinuousStamps) {
  // The 60 MHz counter wraps at frame 15 of this run; the stamps must not notice.
  TickUnwrapper ticks(32, 60000000);
  StampMapper m;
  Stream s;
  s.stall_probability = 0.0;
  const uint64_t start = (uint64_t{1} << 32) - 15 * 2000000;
  double previous = 0.0;
  for (int k = 0; k < 60; ++k) {
    const uint64_t raw = (start + uint64_t(k) * 2000000) & 0xFFFFFFFFu;
    const double stamp = m.update(ticks.toMicroseconds(raw), s.arrival(k));
    if (k > 0) {
      EXPECT_NEAR(stamp - previous, 1.0 / 30.0, 0.01) << "frame " << k;
    }
    previous = stamp;
  }
  EXPECT_EQ(ticks.wraps(), 1);
  EXPECT_EQ(m.resets(), 0);
}

TEST(StampMapperTest, ConfigValidationNamesTheParameter) {
  StampMapper::Config c;
  c.window_s = 0.0;
  try {
    c.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stamp_window_s"), std::string::npos) << e.what();
  }
  c = StampMapper::Config();
  c.fixed_latency_s = 1.0;  // above the reset threshold
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = StampMapper::Config();
  c.reset_confirm_samples = 0;
  EXPECT_THROW(StampMapper{c}, std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion_camera
