// The multiplexer's logic: priorities, timeouts, takeover and fallback, one
// zero command on going idle, bad configurations named.
#include "groundfusion_patterns/cmd_vel_mux.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace groundfusion_patterns {
namespace {

CmdVelMuxConfig kobuki() {
  CmdVelMuxConfig c;
  c.inputs = {{"safety_controller", "/cmd_vel_mux/input/safety_controller", 0.2, 10},
              {"teleop", "/cmd_vel_mux/input/teleop", 0.5, 7},
              {"navigation", "/cmd_vel_mux/input/navi", 0.5, 5},
              {"patterns", "/cmd_vel_mux/input/patterns", 0.5, 3}};
  return c;
}

std::string refusal(const CmdVelMuxConfig& c) {
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(CmdVelMuxTest, IdleUntilACommand) {
  CmdVelMux mux(kobuki());
  EXPECT_EQ(mux.active(0.0), "");
  const CmdVelMux::Change c = mux.update(0.0);
  EXPECT_FALSE(c.changed);
  EXPECT_FALSE(c.went_idle);
}

TEST(CmdVelMuxTest, ALoneInputOwnsTheOutput) {
  CmdVelMux mux(kobuki());
  EXPECT_TRUE(mux.offer("patterns", 1.0, 0.2, 0.0));
  EXPECT_EQ(mux.active(1.0), "patterns");
  const CmdVelMux::Change c = mux.update(1.0);
  EXPECT_TRUE(c.changed);
  EXPECT_EQ(c.owner, "patterns");
  EXPECT_FALSE(c.went_idle);
  EXPECT_FALSE(mux.update(1.1).changed);  // reported once
}

TEST(CmdVelMuxTest, AHigherInputTakesOverAndALowerOneIsIgnored) {
  CmdVelMux mux(kobuki());
  EXPECT_TRUE(mux.offer("patterns", 0.0, 0.2, 0.0));
  EXPECT_TRUE(mux.offer("teleop", 0.05, 0.0, 0.5));  // takes over at once
  EXPECT_EQ(mux.active(0.05), "teleop");
  EXPECT_FALSE(mux.offer("patterns", 0.1, 0.2, 0.0));  // ignored while teleop is active
  EXPECT_FALSE(mux.offer("navigation", 0.1, 0.1, 0.0));
  EXPECT_TRUE(mux.offer("teleop", 0.1, 0.0, 0.5));
  // The safety controller is above everything.
  EXPECT_TRUE(mux.offer("safety_controller", 0.2, -0.1, 0.0));
  EXPECT_FALSE(mux.offer("teleop", 0.25, 0.0, 0.5));
  EXPECT_EQ(mux.active(0.25), "safety_controller");
}

TEST(CmdVelMuxTest, FallsBackToTheNextActiveInputAfterTheOwnersTimeout) {
  CmdVelMux mux(kobuki());
  // patterns at 20 Hz throughout; the safety controller (0.2 s timeout) once, at 0.51 s.
  for (int k = 0; k < 40; ++k) {
    const double t = k * 0.05;
    const bool forwarded = mux.offer("patterns", t, 0.2, 0.0);
    const bool safety_owns = t > 0.51 && t < 0.71;
    EXPECT_EQ(forwarded, !safety_owns) << "t = " << t;
    const CmdVelMux::Change c = mux.update(t);
    EXPECT_EQ(c.owner, safety_owns ? "safety_controller" : "patterns") << "t = " << t;
    EXPECT_FALSE(c.went_idle) << "t = " << t;  // falling back is not going idle
    if (k == 10) {
      EXPECT_TRUE(mux.offer("safety_controller", 0.51, -0.1, 0.0));
      EXPECT_EQ(mux.update(0.51).owner, "safety_controller");
      EXPECT_EQ(mux.active(0.705), "safety_controller");
    }
  }
  EXPECT_EQ(mux.active(1.96), "patterns");
}

TEST(CmdVelMuxTest, OwnershipIsAFunctionOfTheLastCommandTimes) {
  CmdVelMux mux(kobuki());
  mux.offer("patterns", 1.0, 0.2, 0.0);
  mux.offer("teleop", 1.1, 0.0, 0.3);
  EXPECT_EQ(mux.active(1.2), "teleop");
  EXPECT_EQ(mux.active(1.59), "teleop");  // teleop's 0.5 s
  EXPECT_EQ(mux.active(1.61), "");        // patterns' ended at 1.5
  mux.offer("patterns", 1.55, 0.2, 0.0);
  EXPECT_EQ(mux.active(1.6), "patterns");  // teleop timed out at 1.6
  EXPECT_EQ(mux.active(2.04), "patterns");
  EXPECT_EQ(mux.active(2.06), "");
}

TEST(CmdVelMuxTest, OneZeroCommandWhenTheLastOwnerTimesOut) {
  CmdVelMux mux(kobuki());
  mux.offer("teleop", 0.0, 0.1, 0.0);
  mux.update(0.0);
  mux.offer("patterns", 0.3, 0.2, 0.0);  // ignored, but active until 0.8
  mux.update(0.3);
  CmdVelMux::Change c = mux.update(0.55);  // teleop timed out at 0.5: patterns
  EXPECT_TRUE(c.changed);
  EXPECT_EQ(c.owner, "patterns");
  EXPECT_FALSE(c.went_idle);
  c = mux.update(0.81);
  EXPECT_TRUE(c.changed);
  EXPECT_EQ(c.owner, "");
  EXPECT_TRUE(c.went_idle);
  c = mux.update(0.9);  // once
  EXPECT_FALSE(c.changed);
  EXPECT_FALSE(c.went_idle);
  // A new command and a new timeout: one more.
  EXPECT_TRUE(mux.offer("navigation", 1.0, 0.1, 0.0));
  EXPECT_EQ(mux.update(1.0).owner, "navigation");
  EXPECT_TRUE(mux.update(1.5).went_idle);  // exactly its timeout: timed out
}

TEST(CmdVelMuxTest, NonFiniteCommandsAreDroppedAndKeepNothingActive) {
  CmdVelMux mux(kobuki());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(mux.offer("teleop", 0.0, nan, 0.0));
  EXPECT_FALSE(mux.offer("teleop", 0.0, 0.0, std::numeric_limits<double>::infinity()));
  EXPECT_EQ(mux.active(0.0), "");
  EXPECT_TRUE(mux.offer("patterns", 0.0, 0.2, 0.0));
}

TEST(CmdVelMuxTest, AClockJumpingBackMakesEarlierCommandsInactive) {
  CmdVelMux mux(kobuki());
  mux.offer("teleop", 100.0, 0.1, 0.0);
  EXPECT_EQ(mux.active(5.0), "");  // not active until 100.5
  EXPECT_TRUE(mux.offer("patterns", 5.0, 0.2, 0.0));
}

TEST(CmdVelMuxTest, AnUnknownInputIsAnError) {
  CmdVelMux mux(kobuki());
  try {
    mux.offer("joystick", 0.0, 0.0, 0.0);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "'joystick'")) << e.what();
  }
}

TEST(CmdVelMuxTest, TheKobukiArrangementIsValid) { EXPECT_EQ(refusal(kobuki()), ""); }

TEST(CmdVelMuxTest, BadConfigurationsAreRefusedNamingTheInput) {
  CmdVelMuxConfig c;
  EXPECT_TRUE(contains(refusal(c), "at least one input")) << refusal(c);

  c = kobuki();
  c.inputs[1].name = "";
  EXPECT_TRUE(contains(refusal(c), "input 1 (unnamed): name must not be empty")) << refusal(c);

  c = kobuki();
  c.inputs[2].name = "idle";
  EXPECT_TRUE(contains(refusal(c), "input 2 'idle': name 'idle' is reserved")) << refusal(c);

  c = kobuki();
  c.inputs[3].topic = "";
  EXPECT_TRUE(contains(refusal(c), "input 3 'patterns': topic must not be empty")) << refusal(c);

  for (double bad : {0.0, -0.5, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    c = kobuki();
    c.inputs[1].timeout_s = bad;
    EXPECT_TRUE(contains(refusal(c), "input 1 'teleop': timeout must be > 0 s")) << bad << ": " << refusal(c);
  }

  c = kobuki();
  c.inputs[3].name = "teleop";
  EXPECT_TRUE(contains(refusal(c), "input 3 'teleop' and input 1 'teleop': the same name")) << refusal(c);

  c = kobuki();
  c.inputs[2].topic = c.inputs[0].topic;
  EXPECT_TRUE(contains(refusal(c), "input 2 'navigation' and input 0 'safety_controller': the same topic "
                                   "'/cmd_vel_mux/input/safety_controller'"))
      << refusal(c);

  c = kobuki();
  c.inputs[3].priority = 7;
  EXPECT_TRUE(contains(refusal(c), "input 3 'patterns' and input 1 'teleop': the same priority 7")) << refusal(c);

  c = kobuki();
  c.check_period_s = 0.0;
  EXPECT_TRUE(contains(refusal(c), "check_period_s must be > 0")) << refusal(c);

  c = kobuki();
  c.inputs[1].timeout_s = 0.0;
  EXPECT_THROW(CmdVelMux{c}, std::invalid_argument);  // the constructor validates
}

}  // namespace
}  // namespace groundfusion_patterns
