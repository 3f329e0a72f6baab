// The loop's states, transition by transition, without a bus or a clock (time passed in).
#include <gtest/gtest.h>

#include "balancer/rt/loop_state_machine.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;

LoopRules rules() {
  LoopRules r;
  r.warmup_ns = 50 * kMs;
  r.fault_resume_ns = 100 * kMs;
  r.fall_tilt_rad = 0.8;
  return r;
}

// Fresh devices every cycle from t0 until balancing; returns the time balancing began.
std::int64_t to_balancing(LoopStateMachine& m, std::int64_t t0) {
  std::int64_t t = t0;
  while (m.state() != LoopState::kBalancing) {
    const auto d = m.devices(true, t);
    EXPECT_TRUE(d.estimate);
    (void)m.estimate(0.0, t);
    t += kMs;
  }
  return t - kMs;
}

TEST(LoopStateMachine, StartsWaitingOrDisarmedAsConfigured) {
  LoopStateMachine armed(rules());
  EXPECT_EQ(armed.state(), LoopState::kWaiting);
  EXPECT_TRUE(armed.armed());
  LoopRules r = rules();
  r.start_armed = false;
  LoopStateMachine disarmed(r);
  EXPECT_EQ(disarmed.state(), LoopState::kDisarmed);
  EXPECT_FALSE(disarmed.armed());
}

TEST(LoopStateMachine, WaitsWhileStaleThenWarmsUpWithAResetEstimator) {
  LoopStateMachine m(rules());
  const auto stale = m.devices(false, 0);
  EXPECT_FALSE(stale.estimate);
  EXPECT_FALSE(stale.transition.happened);
  EXPECT_EQ(m.state(), LoopState::kWaiting);
  const auto fresh = m.devices(true, kMs);
  EXPECT_TRUE(fresh.estimate);
  EXPECT_TRUE(fresh.reset_estimator);
  EXPECT_EQ(fresh.transition.event, LoopEvent::kSensorsFresh);
  EXPECT_EQ(m.state(), LoopState::kWarmup);
}

TEST(LoopStateMachine, BalancingBeginsWhenTheWarmupHasLastedItsTimeAndNotBefore) {
  LoopStateMachine m(rules());
  (void)m.devices(true, 0);  // warm-up from t = 0
  for (std::int64_t t = 0; t < 50 * kMs; t += kMs) {
    ASSERT_TRUE(m.devices(true, t).estimate);
    const auto e = m.estimate(0.0, t);
    EXPECT_FALSE(e.drive) << t;
    EXPECT_FALSE(e.take_over) << t;
  }
  EXPECT_FALSE(m.devices(true, 50 * kMs).reset_estimator) << "still the same warm-up";
  const auto e = m.estimate(0.0, 50 * kMs);
  EXPECT_TRUE(e.take_over);
  EXPECT_FALSE(e.drive) << "the controller drives from the next cycle";
  EXPECT_EQ(e.transition.event, LoopEvent::kBalancing);
  EXPECT_EQ(m.state(), LoopState::kBalancing);
  (void)m.devices(true, 51 * kMs);
  EXPECT_TRUE(m.estimate(0.3, 51 * kMs).drive);
}

TEST(LoopStateMachine, ATiltBeyondTheLimitIsAFallAfterWhichNothingIsWatched) {
  LoopStateMachine m(rules());
  const std::int64_t t = to_balancing(m, 0) + kMs;
  (void)m.devices(true, t);
  EXPECT_TRUE(m.estimate(-0.8, t).drive) << "at the limit is not beyond it";
  (void)m.devices(true, t + kMs);
  const auto e = m.estimate(-0.81, t + kMs);
  EXPECT_FALSE(e.drive);
  EXPECT_EQ(e.transition.event, LoopEvent::kFell);
  EXPECT_DOUBLE_EQ(e.transition.x, -0.81);
  EXPECT_EQ(m.state(), LoopState::kFallen);
  EXPECT_FALSE(m.armed());
}

TEST(LoopStateMachine, AFaultWhileBalancingResumesWithinTheResumeTimeAndNotAfter) {
  for (const std::int64_t gap : {100 * kMs, 100 * kMs + 1}) {
    LoopStateMachine m(rules());
    const std::int64_t t = to_balancing(m, 0) + kMs;
    const auto stale = m.devices(false, t);
    EXPECT_FALSE(stale.estimate);
    EXPECT_EQ(m.state(), LoopState::kFault);
    (void)m.devices(false, t + gap / 2);  // still stale: the fault began at t
    const auto back = m.devices(true, t + gap);
    EXPECT_TRUE(back.estimate);
    if (gap <= 100 * kMs) {
      EXPECT_EQ(m.state(), LoopState::kBalancing);
      EXPECT_EQ(back.transition.event, LoopEvent::kResumed);
      EXPECT_EQ(back.transition.a, gap / 1000) << "the fault's length in us";
      EXPECT_FALSE(back.reset_estimator);
    } else {
      EXPECT_EQ(m.state(), LoopState::kWarmup);
      EXPECT_EQ(back.transition.event, LoopEvent::kSensorsFresh);
      EXPECT_TRUE(back.reset_estimator);
    }
  }
}

TEST(LoopStateMachine, AFaultDuringTheWarmupStartsItOver) {
  LoopStateMachine m(rules());
  (void)m.devices(true, 0);
  (void)m.estimate(0.0, 0);
  (void)m.devices(false, 10 * kMs);
  EXPECT_EQ(m.state(), LoopState::kFault);
  const auto back = m.devices(true, 11 * kMs);
  EXPECT_EQ(m.state(), LoopState::kWarmup) << "no resume into a warm-up";
  EXPECT_TRUE(back.reset_estimator);
  EXPECT_FALSE(m.estimate(0.0, 60 * kMs).take_over) << "the warm-up began at 11 ms";
  EXPECT_TRUE(m.estimate(0.0, 61 * kMs).take_over);
}

TEST(LoopStateMachine, CommandsDisarmEstopAndRearm) {
  LoopStateMachine m(rules());
  (void)to_balancing(m, 0);
  const auto again = m.command(LoopStateMachine::Command::kArm);
  EXPECT_EQ(again.event, LoopEvent::kArmed);
  EXPECT_EQ(again.a, 0) << "armed already";
  EXPECT_EQ(m.state(), LoopState::kBalancing);
  EXPECT_EQ(m.command(LoopStateMachine::Command::kDisarm).event, LoopEvent::kDisarmed);
  EXPECT_EQ(m.state(), LoopState::kDisarmed);
  EXPECT_FALSE(m.armed());
  const auto arm = m.command(LoopStateMachine::Command::kArm);
  EXPECT_EQ(arm.a, 1);
  EXPECT_EQ(m.state(), LoopState::kWaiting) << "armed again: a warm-up before any drive";
  EXPECT_EQ(m.command(LoopStateMachine::Command::kEstop).event, LoopEvent::kEmergencyStop);
  EXPECT_EQ(m.state(), LoopState::kEstop);
  EXPECT_FALSE(m.command(LoopStateMachine::Command::kDisarm).happened);
  EXPECT_EQ(m.state(), LoopState::kEstop) << "disarm does not clear an e-stop";
  (void)m.command(LoopStateMachine::Command::kArm);
  EXPECT_EQ(m.state(), LoopState::kWaiting);
}

TEST(LoopStateMachine, ArmAfterAFallStartsOverAndEstopLatchesFromAnyState) {
  LoopStateMachine m(rules());
  std::int64_t t = to_balancing(m, 0) + kMs;
  (void)m.devices(true, t);
  (void)m.estimate(1.0, t);
  ASSERT_EQ(m.state(), LoopState::kFallen);
  EXPECT_EQ(m.command(LoopStateMachine::Command::kArm).a, 1);
  EXPECT_EQ(m.state(), LoopState::kWaiting);
  (void)m.devices(true, t);
  ASSERT_EQ(m.state(), LoopState::kWarmup);
  (void)m.command(LoopStateMachine::Command::kEstop);
  EXPECT_EQ(m.state(), LoopState::kEstop);
  (void)m.command(LoopStateMachine::Command::kArm);
  (void)m.devices(false, t);
  (void)m.command(LoopStateMachine::Command::kEstop);
  EXPECT_EQ(m.state(), LoopState::kEstop) << "from waiting too";
}

}  // namespace
}  // namespace balancer
