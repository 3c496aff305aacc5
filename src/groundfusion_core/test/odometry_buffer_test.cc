#include "groundfusion_core/odometry/odometry_buffer.h"

#include <gtest/gtest.h>

#include <cmath>

namespace groundfusion {
namespace {

OdometrySample sample(double t, double x, double y, double yaw) {
  OdometrySample s;
  s.t = t;
  s.x = x;
  s.y = y;
  s.yaw = yaw;
  return s;
}

// Straight driving at 0.2 m/s, 50 Hz, from t0.
void fillStraight(OdometryBuffer& b, double t0, int n, double x0 = 0.0) {
  for (int i = 0; i < n; ++i) b.insert(sample(t0 + 0.02 * i, x0 + 0.2 * 0.02 * i, 0.0, 0.0));
}

TEST(OdometryBufferTest, InterpolatesBetweenSamples) {
  OdometryBuffer b;
  fillStraight(b, 10.0, 50);
  const OdometryQuery q = b.poseAt(10.31);
  ASSERT_TRUE(q.ok()) << q.message;
  EXPECT_NEAR(q.T_O_B.translation().x(), 0.2 * 0.31, 1e-12);
  EXPECT_FALSE(b.poseAt(10.0).T_O_B.translation().x() != 0.0);
}

TEST(OdometryBufferTest, YawWrapsAcrossPi) {
  OdometryBuffer b;
  b.insert(sample(0.0, 0, 0, M_PI - 0.01));
  b.insert(sample(0.02, 0, 0, -M_PI + 0.01));  // +0.02 rad, wrapped
  const OdometryQuery q = b.poseAt(0.01);
  ASSERT_TRUE(q.ok()) << q.message;
  EXPECT_NEAR(std::abs(so3Log(q.T_O_B.rotation()).z()), M_PI, 1e-9);
}

TEST(OdometryBufferTest, OutOfOrderSamplesAreInsertedInPlace) {
  OdometryBuffer b;
  b.insert(sample(0.00, 0.000, 0, 0));
  b.insert(sample(0.04, 0.008, 0, 0));
  const OdometryInsertResult r = b.insert(sample(0.02, 0.004, 0, 0));
  EXPECT_EQ(r.event, OdometryEvent::kOutOfOrder);
  EXPECT_EQ(b.size(), 3u);
  EXPECT_NEAR(b.poseAt(0.03).T_O_B.translation().x(), 0.006, 1e-12);
  EXPECT_EQ(b.insert(sample(0.02, 0.004, 0, 0)).event, OdometryEvent::kDuplicate);
}

TEST(OdometryBufferTest, GapsAndStaleStreamAreReported) {
  OdometryBuffer b;
  fillStraight(b, 0.0, 10);                      // 0 .. 0.18 s
  fillStraight(b, 0.5, 10, 0.2 * 0.5);           // a 0.32 s gap, consistent motion
  EXPECT_EQ(b.poseAt(0.3).status, OdometryQueryStatus::kGap);
  EXPECT_TRUE(b.poseAt(0.1).ok());
  // Short extrapolation at constant velocity, then stale.
  const OdometryQuery q = b.poseAt(b.newestTime() + 0.03);
  ASSERT_TRUE(q.ok()) << q.message;
  EXPECT_NEAR(q.T_O_B.translation().x(), 0.2 * (b.newestTime() + 0.03), 1e-9);
  EXPECT_EQ(b.poseAt(b.newestTime() + 0.5).status, OdometryQueryStatus::kStale);
  EXPECT_EQ(b.poseAt(-1.0).status, OdometryQueryStatus::kBeforeStart);
  EXPECT_EQ(OdometryBuffer().poseAt(0.0).status, OdometryQueryStatus::kEmpty);
}

TEST(OdometryBufferTest, TeleportStartsANewSegment) {
  OdometryBuffer b;
  fillStraight(b, 0.0, 10);
  const OdometryInsertResult r = b.insert(sample(0.20, 5.0, 3.0, 0.0));  // 5.8 m in 20 ms
  EXPECT_EQ(r.event, OdometryEvent::kPoseJump);
  EXPECT_NE(r.message.find("jumped"), std::string::npos);
  EXPECT_EQ(b.jumpCount(), 1);
  EXPECT_EQ(b.poseAt(0.19).status, OdometryQueryStatus::kAcrossJump);
  EXPECT_TRUE(b.poseAt(0.17).ok());
  b.insert(sample(0.22, 5.004, 3.0, 0.0));
  EXPECT_TRUE(b.poseAt(0.21).ok());
  // A fast yaw flip is a jump too.
  EXPECT_EQ(b.insert(sample(0.24, 5.008, 3.0, 2.0)).event, OdometryEvent::kPoseJump);
}

TEST(OdometryBufferTest, TimeGoingBackwardsClearsTheBuffer) {
  OdometryBuffer b;
  fillStraight(b, 100.0, 50);
  const OdometryInsertResult r = b.insert(sample(5.0, 0, 0, 0));  // a rosbag looped
  EXPECT_EQ(r.event, OdometryEvent::kTimeJumpBack);
  EXPECT_NE(r.message.find("back"), std::string::npos);
  EXPECT_EQ(b.size(), 1u);
  EXPECT_EQ(b.poseAt(100.5).status, OdometryQueryStatus::kStale);
}

TEST(OdometryBufferTest, InvalidAndTooOldSamplesAreDropped) {
  OdometryBufferConfig c;
  c.buffer_length_s = 1.0;
  c.time_jump_back_s = 3.0;
  OdometryBuffer b(c);
  fillStraight(b, 0.0, 100);  // 0 .. 1.98 s, oldest kept >= 0.98
  EXPECT_GE(b.oldestTime(), 0.98 - 1e-9);
  EXPECT_EQ(b.insert(sample(0.5, 0, 0, 0)).event, OdometryEvent::kTooOld);
  EXPECT_EQ(b.insert(sample(2.0, NAN, 0, 0)).event, OdometryEvent::kInvalid);
}

TEST(OdometryBufferTest, ConfigValidation) {
  OdometryBufferConfig c;
  c.max_speed_mps = 0.0;
  EXPECT_THROW(OdometryBuffer{c}, std::invalid_argument);
  c = OdometryBufferConfig();
  c.buffer_length_s = 0.01;
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion
