// The loop's states, transition by transition, without a bus or a clock (time passed in).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "balancer/rt/loop/loop_state_machine.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;
constexpr std::uint32_t kFresh = 0;

LoopRules rules() {
  LoopRules r;
  r.warmup_ns = 50 * kMs;
  r.fault_resume_ns = 100 * kMs;
  r.fall_tilt_rad = 0.8;
  r.start_tilt_rad = 0.15;
  r.resume_tilt_rad = 0.2;
  r.resume_settle_ns = 10 * kMs;
  r.resume_min_balancing_ns = 1000 * kMs;
  return r;
}

// Balancing, fresh and upright, from t until t + d; returns t + d.
std::int64_t balance_for(LoopStateMachine& m, std::int64_t t, std::int64_t d) {
  for (const std::int64_t end = t + d; t < end; t += kMs) {
    (void)m.devices(kFresh, t);
    EXPECT_TRUE(m.estimate(0.0, t).drive);
  }
  return t;
}

// Fresh from t on at `tilt` until the state machine decides; returns what it said last.
LoopStateMachine::AfterEstimate fresh_until_decided(LoopStateMachine& m, std::int64_t& t,
                                                    double tilt) {
  for (int i = 0; i < 1000; ++i, t += kMs) {
    const auto d = m.devices(kFresh, t);
    if (!d.estimate) return {false, false, false, d.transition};
    const auto e = m.estimate(tilt, t);
    if (e.transition.happened) return e;
    EXPECT_FALSE(e.drive) << "stops while settling";
  }
  return {};
}

// Fresh devices and an upright robot every cycle from t0 until balancing; returns the time
// balancing began.
std::int64_t to_balancing(LoopStateMachine& m, std::int64_t t0) {
  std::int64_t t = t0;
  while (m.state() != LoopState::kBalancing && t < t0 + 1000 * kMs) {
    const auto d = m.devices(kFresh, t);
    EXPECT_TRUE(d.estimate);
    (void)m.estimate(0.0, t);
    t += kMs;
  }
  EXPECT_EQ(m.state(), LoopState::kBalancing);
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
  const auto stale = m.devices(kFaultImuStale, 0);
  EXPECT_FALSE(stale.estimate);
  EXPECT_FALSE(stale.transition.happened) << "not all devices heard yet is no fault";
  EXPECT_EQ(m.state(), LoopState::kWaiting);
  const auto fresh = m.devices(kFresh, kMs);
  EXPECT_TRUE(fresh.estimate);
  EXPECT_TRUE(fresh.reset_estimator);
  EXPECT_EQ(fresh.transition.event, LoopEvent::kSensorsFresh);
  EXPECT_EQ(m.state(), LoopState::kWarmup);
}

TEST(LoopStateMachine, BalancingBeginsAfterTheWarmupAndOnlyUpright) {
  LoopStateMachine m(rules());
  (void)m.devices(kFresh, 0);  // warm-up from t = 0
  for (std::int64_t t = 0; t < 50 * kMs; t += kMs) {
    ASSERT_TRUE(m.devices(kFresh, t).estimate);
    const auto e = m.estimate(0.0, t);
    EXPECT_FALSE(e.drive) << t;
    EXPECT_FALSE(e.take_over) << t;
  }
  // Warm-up done, but the robot lies at 0.5 rad: it waits, and says so once.
  const auto lying = m.estimate(0.5, 50 * kMs);
  EXPECT_FALSE(lying.take_over);
  EXPECT_FALSE(lying.drive);
  EXPECT_EQ(lying.transition.event, LoopEvent::kWaitingUpright);
  EXPECT_DOUBLE_EQ(lying.transition.x, 0.5);
  EXPECT_FALSE(m.estimate(0.151, 51 * kMs).transition.happened) << "said once";
  EXPECT_EQ(m.state(), LoopState::kWarmup);
  EXPECT_FALSE(m.devices(kFresh, 52 * kMs).reset_estimator) << "still the same warm-up";
  const auto e = m.estimate(-0.15, 52 * kMs);  // at the bound is within it
  EXPECT_TRUE(e.take_over);
  EXPECT_FALSE(e.drive) << "the controller drives from the next cycle";
  EXPECT_EQ(e.transition.event, LoopEvent::kBalancing);
  EXPECT_EQ(m.state(), LoopState::kBalancing);
  (void)m.devices(kFresh, 53 * kMs);
  EXPECT_TRUE(m.estimate(0.3, 53 * kMs).drive) << "balancing holds beyond the start bound";
}

// An arm that has not led to balancing within rt.arm_timeout_s is withdrawn, counted from the
// first cycle after it: while the devices stay stale, and while the robot lies on the floor. An
// arm that led to balancing is used up, however long balancing lasts; 0 never withdraws one.
TEST(LoopStateMachine, AnArmThatNeverLedToBalancingIsWithdrawn) {
  LoopRules r = rules();
  r.arm_timeout_ns = 5000 * kMs;
  LoopStateMachine stale(r);  // armed from the start; the IMU never heard
  for (std::int64_t t = 0; t <= 5000 * kMs; t += kMs) {
    ASSERT_FALSE(stale.devices(kFaultImuStale, t).transition.happened) << t;
  }
  EXPECT_EQ(stale.state(), LoopState::kWaiting);
  const auto expired = stale.devices(kFaultImuStale, 5001 * kMs);
  EXPECT_EQ(expired.transition.event, LoopEvent::kArmExpired);
  EXPECT_EQ(expired.transition.a, 5001) << "ms since the arm";
  EXPECT_EQ(expired.transition.x, static_cast<double>(kFaultImuStale));
  EXPECT_FALSE(expired.estimate);
  EXPECT_EQ(stale.state(), LoopState::kDisarmed);
  EXPECT_FALSE(stale.devices(kFresh, 5002 * kMs).estimate) << "fresh later changes nothing";

  // Armed again at 20 s (no cycle ran since 5 s: the time counts from the next one), fresh, but
  // the robot lies at 0.5 rad until 30 s; then someone stands it up.
  EXPECT_EQ(stale.command(LoopStateMachine::Command::kArm).a, 1);
  std::int64_t t = 20000 * kMs;
  for (; t <= 25000 * kMs; t += kMs) {
    ASSERT_TRUE(stale.devices(kFresh, t).estimate) << t;
    ASSERT_FALSE(stale.estimate(0.5, t).drive);
  }
  EXPECT_EQ(stale.state(), LoopState::kWarmup) << "waiting upright for 5 s: not yet withdrawn";
  EXPECT_EQ(stale.devices(kFresh, t).transition.event, LoopEvent::kArmExpired);
  EXPECT_EQ(stale.state(), LoopState::kDisarmed);
  for (t += kMs; t < 31000 * kMs; t += kMs) {
    EXPECT_FALSE(stale.devices(kFresh, t).estimate);
    EXPECT_FALSE(stale.estimate(0.0, t).drive) << "stood up after the arm was withdrawn";
  }

  LoopStateMachine rearmed(r);  // armed again at 4 s while waiting: 5 s from then
  for (t = 0; t <= 4000 * kMs; t += kMs) (void)rearmed.devices(kFaultImuStale, t);
  EXPECT_EQ(rearmed.command(LoopStateMachine::Command::kArm).a, 0) << "armed already";
  for (const std::int64_t again = t; t <= again + 5000 * kMs; t += kMs) {
    ASSERT_FALSE(rearmed.devices(kFaultImuStale, t).transition.happened) << t;
  }
  EXPECT_EQ(rearmed.devices(kFaultImuStale, t).transition.event, LoopEvent::kArmExpired);

  LoopStateMachine used(r);
  t = balance_for(used, to_balancing(used, 0), 60000 * kMs);
  EXPECT_EQ(used.state(), LoopState::kBalancing) << "an arm that led to balancing is used up";

  r.arm_timeout_ns = 0;
  LoopStateMachine never(r);
  for (t = 0; t < 3600000 * kMs; t += 100 * kMs) {
    (void)never.devices(kFresh, t);
    (void)never.estimate(0.5, t);
  }
  EXPECT_EQ(never.state(), LoopState::kWarmup) << "0: an arm waits as long as it takes";
}

TEST(LoopStateMachine, ATiltBeyondTheLimitIsAFallAfterWhichNothingIsWatched) {
  LoopStateMachine m(rules());
  const std::int64_t t = to_balancing(m, 0) + kMs;
  (void)m.devices(kFresh, t);
  EXPECT_TRUE(m.estimate(-0.8, t).drive) << "at the limit is not beyond it";
  (void)m.devices(kFresh, t + kMs);
  const auto e = m.estimate(-0.81, t + kMs);
  EXPECT_FALSE(e.drive);
  EXPECT_EQ(e.transition.event, LoopEvent::kFell);
  EXPECT_DOUBLE_EQ(e.transition.x, -0.81);
  EXPECT_EQ(m.state(), LoopState::kFallen);
  EXPECT_FALSE(m.armed());
}

TEST(LoopStateMachine, AShortFaultWhileBalancingResumesOnlyUprightInTimeAndSettled) {
  struct Case {
    std::int64_t gap;
    double tilt;
    bool resumes;
  };
  for (const Case c : {Case{100 * kMs, 0.2, true}, Case{100 * kMs, -0.2, true},
                       Case{100 * kMs + 1, 0.0, false}, Case{10 * kMs, 0.21, false}}) {
    SCOPED_TRACE(testing::Message() << "gap " << c.gap << " ns, tilt " << c.tilt);
    LoopStateMachine m(rules());
    const std::int64_t t0 = balance_for(m, to_balancing(m, 0) + kMs, 1000 * kMs);
    const auto stale = m.devices(kFaultLeftMotorStale, t0);
    EXPECT_FALSE(stale.estimate);
    EXPECT_EQ(stale.transition.event, LoopEvent::kFault);
    EXPECT_EQ(stale.transition.a, kFaultLeftMotorStale) << "the cause";
    EXPECT_EQ(stale.transition.x, 1.0) << "it may resume";
    EXPECT_EQ(m.state(), LoopState::kFault);
    EXPECT_TRUE(m.armed());
    EXPECT_FALSE(m.devices(kFaultLeftMotorStale, t0 + c.gap / 2).transition.happened);
    std::int64_t t = t0 + c.gap;
    const auto e = fresh_until_decided(m, t, c.tilt);
    if (c.resumes) {
      EXPECT_EQ(m.state(), LoopState::kBalancing);
      EXPECT_EQ(t - (t0 + c.gap), 10 * kMs) << "after 10 ms of fresh data, not before";
      EXPECT_TRUE(e.drive) << "drives in the cycle it resumes";
      EXPECT_TRUE(e.resumed) << "the controller starts over";
      EXPECT_FALSE(e.take_over) << "the wheel's origin is kept";
      EXPECT_EQ(e.transition.event, LoopEvent::kResumed);
      EXPECT_EQ(e.transition.a, (t - t0) / 1000) << "the fault's length in us";
    } else {
      EXPECT_EQ(m.state(), LoopState::kFault);
      EXPECT_FALSE(e.drive);
      EXPECT_FALSE(m.armed()) << "only an arm brings it back";
      EXPECT_EQ(e.transition.event, LoopEvent::kFaultLatched);
    }
  }
}

// A device that flaps (fresh, stale, fresh, ...) cannot resume balancing again and again: a
// resume needs a second of balancing before the fault, and stale data while settling starts the
// settling over.
TEST(LoopStateMachine, AFlappingDeviceFaultsForGood) {
  LoopStateMachine m(rules());
  std::int64_t t = balance_for(m, to_balancing(m, 0) + kMs, 1000 * kMs);
  (void)m.devices(kFaultImuStale, t);
  t += 20 * kMs;
  auto e = fresh_until_decided(m, t, 0.0);
  ASSERT_EQ(e.transition.event, LoopEvent::kResumed);
  t = balance_for(m, t + kMs, 50 * kMs);  // 50 ms of balancing, then stale again
  const auto again = m.devices(kFaultImuStale, t);
  EXPECT_EQ(again.transition.x, 0.0) << "too soon after the last resume: it may not resume";
  EXPECT_FALSE(m.armed());

  LoopStateMachine n(rules());
  t = balance_for(n, to_balancing(n, 0) + kMs, 1000 * kMs);
  const std::int64_t fault = t;
  (void)n.devices(kFaultImuStale, t);
  for (int i = 0; i < 20; ++i) {  // fresh for 5 ms, stale for 1 ms, ...: never settles
    for (int k = 0; k < 5; ++k, t += kMs) {
      ASSERT_TRUE(n.devices(kFresh, t).estimate || !n.armed());
      if (!n.armed()) break;
      ASSERT_FALSE(n.estimate(0.0, t).drive);
    }
    if (!n.armed()) break;
    (void)n.devices(kFaultImuStale, t);
    t += kMs;
  }
  EXPECT_EQ(n.state(), LoopState::kFault);
  EXPECT_FALSE(n.armed()) << "latched once the resume window closed";
  EXPECT_LE(t - fault, 110 * kMs);
}

TEST(LoopStateMachine, ALongFaultNeverResumesByItselfEvenWhenFreshAndUpright) {
  LoopStateMachine m(rules());
  std::int64_t t = balance_for(m, to_balancing(m, 0) + kMs, 1000 * kMs);
  (void)m.devices(kFaultImuStale, t);
  const auto latched = m.devices(kFaultImuStale, t + 101 * kMs);
  EXPECT_EQ(latched.transition.event, LoopEvent::kFaultLatched) << "as the window closes";
  EXPECT_EQ(latched.transition.a, 101000);
  EXPECT_FALSE(m.armed());
  // An hour of fresh devices and an upright robot changes nothing.
  for (t += 200 * kMs; t < 3600LL * 1000 * kMs; t += 10LL * 1000 * kMs) {
    const auto d = m.devices(kFresh, t);
    const auto e = m.estimate(0.0, t);
    ASSERT_FALSE(d.estimate || d.transition.happened || e.drive || e.take_over ||
                 e.transition.happened);
    ASSERT_EQ(m.state(), LoopState::kFault);
  }
  EXPECT_EQ(m.command(LoopStateMachine::Command::kArm).a, 1) << "the arm is the request";
  EXPECT_EQ(m.state(), LoopState::kWaiting);
  EXPECT_TRUE(m.devices(kFresh, t).reset_estimator) << "a new warm-up";
  EXPECT_EQ(m.state(), LoopState::kWarmup);
}

TEST(LoopStateMachine, AFaultDuringTheWarmupNeedsAnArm) {
  LoopStateMachine m(rules());
  (void)m.devices(kFresh, 0);
  (void)m.estimate(0.0, 0);
  const auto f = m.devices(kFaultEncoderStale, 10 * kMs);
  EXPECT_EQ(f.transition.event, LoopEvent::kFault);
  EXPECT_EQ(f.transition.x, 0.0) << "it may not resume";
  EXPECT_EQ(m.state(), LoopState::kFault);
  EXPECT_FALSE(m.armed());
  (void)m.command(LoopStateMachine::Command::kArm);
  const auto back = m.devices(kFresh, 11 * kMs);
  EXPECT_EQ(m.state(), LoopState::kWarmup);
  EXPECT_TRUE(back.reset_estimator);
  EXPECT_FALSE(m.estimate(0.0, 60 * kMs).take_over) << "the warm-up began at 11 ms";
  EXPECT_TRUE(m.estimate(0.0, 61 * kMs).take_over);
}

TEST(LoopStateMachine, ANonFiniteTiltOrAFaultFromTheLoopNeedsAnArm) {
  for (const double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    LoopStateMachine m(rules());
    const std::int64_t t = to_balancing(m, 0) + kMs;
    (void)m.devices(kFresh, t);
    const auto e = m.estimate(bad, t);
    EXPECT_FALSE(e.drive) << "|NaN| > limit is false: not a reason to drive";
    EXPECT_EQ(e.transition.event, LoopEvent::kFault);
    EXPECT_EQ(e.transition.a, kFaultNonFinite);
    EXPECT_FALSE(m.armed());
  }
  LoopStateMachine m(rules());
  (void)to_balancing(m, 0);
  const auto f = m.fault(kFaultNonFinite, 100 * kMs);
  EXPECT_EQ(f.event, LoopEvent::kFault);
  EXPECT_EQ(m.state(), LoopState::kFault);
  EXPECT_FALSE(m.armed());
  EXPECT_FALSE(m.fault(kFaultNonFinite, 101 * kMs).happened) << "once";
  LoopStateMachine disarmed(rules());
  (void)disarmed.command(LoopStateMachine::Command::kDisarm);
  EXPECT_FALSE(disarmed.fault(kFaultNonFinite, 0).happened);
  EXPECT_EQ(disarmed.state(), LoopState::kDisarmed) << "a disarmed robot stays disarmed";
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
  (void)m.devices(kFresh, t);
  (void)m.estimate(1.0, t);
  ASSERT_EQ(m.state(), LoopState::kFallen);
  EXPECT_EQ(m.command(LoopStateMachine::Command::kArm).a, 1);
  EXPECT_EQ(m.state(), LoopState::kWaiting);
  (void)m.devices(kFresh, t);
  ASSERT_EQ(m.state(), LoopState::kWarmup);
  (void)m.command(LoopStateMachine::Command::kEstop);
  EXPECT_EQ(m.state(), LoopState::kEstop);
  (void)m.command(LoopStateMachine::Command::kArm);
  (void)m.devices(kFaultImuStale, t);
  (void)m.command(LoopStateMachine::Command::kEstop);
  EXPECT_EQ(m.state(), LoopState::kEstop) << "from waiting too";
  (void)m.command(LoopStateMachine::Command::kArm);
  (void)to_balancing(m, t);
  (void)m.devices(kFaultImuStale, t + 2000 * kMs);
  ASSERT_EQ(m.state(), LoopState::kFault);
  (void)m.command(LoopStateMachine::Command::kEstop);
  EXPECT_EQ(m.state(), LoopState::kEstop) << "and from a fault";
}

}  // namespace
}  // namespace balancer
