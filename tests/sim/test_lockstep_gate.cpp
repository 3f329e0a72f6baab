// The simulator's lockstep gate (balancer-sim --lockstep): when its world steps, a stall of the
// whole machine against a controller that does not answer, the lock taken up again after a miss.
#include <gtest/gtest.h>

#include <cstdint>

#include "balancer/sim/lockstep_gate.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;

using Mode = LockstepGate::Mode;

LockstepGate gate() {
  return LockstepGate(5000 * kMs, kMs, 10 * kMs, 50 * kMs);
}

TEST(LockstepGate, StepsOnceBothMotorsAnsweredOrWhenTheControllerHadItsChance) {
  LockstepGate g = gate();
  g.open();
  EXPECT_EQ(g.next_wait_ns(), 10 * kMs);
  g.answered(1);
  EXPECT_FALSE(g.complete());
  EXPECT_EQ(g.answers(), 1u);
  g.answered(2);
  EXPECT_TRUE(g.complete());
  g.close();
  EXPECT_EQ(g.missed_periods(), 0u);
  EXPECT_EQ(g.mode(), Mode::kLocked);
  g.open();
  EXPECT_FALSE(g.complete()) << "each SYNC needs its own answers";
  for (int i = 0; i < 499; ++i) g.waited(10 * kMs, 10 * kMs);
  EXPECT_FALSE(g.expired());
  g.waited(10 * kMs, 10 * kMs);
  EXPECT_TRUE(g.expired()) << "5 s of the simulator's own time";
  g.close();
  EXPECT_EQ(g.missed_periods(), 1u);
  EXPECT_EQ(g.mode(), Mode::kFreeRun);
}

TEST(LockstepGate, AStallOfTheWholeMachineIsNotCountedAgainstTheController) {
  LockstepGate g = gate();
  g.open();
  for (int i = 0; i < 249; ++i) g.waited(10 * kMs, 3000 * kMs);  // 12 minutes of stalls
  EXPECT_FALSE(g.expired()) << "each 3 s stall of a 10 ms wait counts as 20 ms";
  g.waited(10 * kMs, 3000 * kMs);
  EXPECT_TRUE(g.expired());
}

// A command carries no period number: after a miss a late answer to an old SYNC must not be
// taken for the answer to the newest, so the lock is taken up again only once the bus is quiet.
TEST(LockstepGate, AfterAMissTheWorldRunsInRealTimeThenSettlesOnAQuietBusBeforeLockingAgain) {
  LockstepGate g = gate();
  g.open();
  while (!g.expired()) g.waited(g.next_wait_ns(), g.next_wait_ns());
  g.close();
  for (int k = 0; k < 3; ++k) {  // a dead controller: one period's wait each
    g.open();
    EXPECT_EQ(g.next_wait_ns(), kMs);
    g.waited(kMs, kMs);
    EXPECT_TRUE(g.expired());
    g.close();
    EXPECT_EQ(g.mode(), Mode::kFreeRun);
  }
  g.open();
  g.answered(3);  // it answers again, but perhaps a SYNC from before
  g.close();
  EXPECT_EQ(g.mode(), Mode::kSettling);
  EXPECT_EQ(g.missed_periods(), 5u) << "an answer while running free is not taken as one";
  for (int i = 0; i < 4; ++i) g.settle(10 * kMs, 10 * kMs, false);
  g.settle(10 * kMs, 10 * kMs, true);  // a late answer: the quiet starts over
  for (int i = 0; i < 4; ++i) g.settle(10 * kMs, 10 * kMs, false);
  EXPECT_EQ(g.mode(), Mode::kSettling);
  g.settle(10 * kMs, 10 * kMs, false);
  EXPECT_EQ(g.mode(), Mode::kLocked) << "50 ms of quiet";
  g.open();
  EXPECT_EQ(g.next_wait_ns(), 10 * kMs) << "locked again: the whole patience";
  g.answered(3);
  g.close();
  EXPECT_EQ(g.missed_periods(), 5u);
}

}  // namespace
}  // namespace balancer
