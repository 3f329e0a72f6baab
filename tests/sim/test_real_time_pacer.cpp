// The simulator's clock: on time, a short lag made up, a long one paused and counted.
#include <gtest/gtest.h>

#include "balancer/sim/real_time_pacer.hpp"

namespace {

constexpr std::int64_t kMs = 1000000;

TEST(RealTimePacer, OnTimeTheWorldFollowsTheClock) {
  balancer::RealTimePacer p(5 * kMs, kMs, 10 * kMs);
  for (int k = 1; k <= 100; ++k) {
    const std::int64_t d = p.next_deadline();
    EXPECT_EQ(d, 5 * kMs + k * kMs);
    EXPECT_DOUBLE_EQ(p.on_wake(d + 20000), k * 1e-3);  // 20 us of wake-up latency
  }
  EXPECT_EQ(p.max_lag_ns(), 20000);
  EXPECT_EQ(p.late_steps(), 0u);
  EXPECT_EQ(p.pauses(), 0u);
}

TEST(RealTimePacer, AShortLagIsMadeUpByStepsThatDoNotWait) {
  balancer::RealTimePacer p(0, kMs, 10 * kMs);
  EXPECT_DOUBLE_EQ(p.on_wake(p.next_deadline()), 1e-3);
  // Woken 6 ms late for step 2: steps 2..8 are all due by then and run at once.
  const std::int64_t woke = 2 * kMs + 6 * kMs;
  for (int k = 2; k <= 8; ++k) {
    const std::int64_t d = p.next_deadline();
    EXPECT_LE(d, woke);
    EXPECT_DOUBLE_EQ(p.on_wake(woke), k * 1e-3);
  }
  EXPECT_EQ(p.max_lag_ns(), 6 * kMs);
  EXPECT_EQ(p.late_steps(), 5u);  // steps 2..6 woke more than a period late, 7 and 8 did not
  EXPECT_EQ(p.paused_ns(), 0);
  EXPECT_EQ(p.next_deadline(), 9 * kMs);  // back on the original schedule
}

TEST(RealTimePacer, ALongStallPausesTheWorldAndCountsTheTimeGivenUp) {
  balancer::RealTimePacer p(0, kMs, 10 * kMs);
  EXPECT_DOUBLE_EQ(p.on_wake(p.next_deadline()), 1e-3);
  p.next_deadline();                                       // step 2, due at 2 ms
  EXPECT_DOUBLE_EQ(p.on_wake(2 * kMs + 250 * kMs), 2e-3);  // woken 250 ms late
  EXPECT_EQ(p.pauses(), 1u);
  EXPECT_EQ(p.paused_ns(), 250 * kMs);
  // The schedule restarts from the late wake-up: one period apart, no burst of steps.
  EXPECT_EQ(p.next_deadline(), 253 * kMs);
  EXPECT_DOUBLE_EQ(p.on_wake(253 * kMs), 3e-3);
  EXPECT_EQ(p.max_lag_ns(), 250 * kMs);
  // Exactly at the bound is still made up.
  p.next_deadline();
  EXPECT_DOUBLE_EQ(p.on_wake(254 * kMs + 10 * kMs), 4e-3);
  EXPECT_EQ(p.pauses(), 1u);
}

TEST(RealTimePacer, ZeroCatchUpPausesOnAnyLag) {
  balancer::RealTimePacer p(0, kMs, 0);
  p.next_deadline();
  EXPECT_DOUBLE_EQ(p.on_wake(kMs + 1), 1e-3);
  EXPECT_EQ(p.pauses(), 1u);
  EXPECT_EQ(p.paused_ns(), 1);
}

}  // namespace
