// balancerd's cycle on the in-memory bus (in_memory_loop.hpp) makes no heap allocation (counted
// at malloc, support/alloc_counter.cpp): with telemetry and commands, and in the gap routine.
#include <gtest/gtest.h>

#include "balancer/control/controllers.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "in_memory_loop.hpp"
#include "support/alloc_counter.hpp"

namespace balancer {
namespace {

using test::InMemoryLoop;
using test::kMs;
using test::Sent;

// The gap routine's cycles too: load-lqr selected, a second of it, the routine asked for; 2 s of
// its dither (8 of the identifier's 1000-sample analyses) counted.
TEST(ControlLoop, TheGapRoutinesCyclesMakeNoHeapAllocation) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  ASSERT_TRUE(
      r.telemetry.commands.push({CommandKind::kSelectController, ControllerKind::kLoadLqr}));
  std::size_t allocations = 0;
  for (int i = 0; i < 3200; ++i) {
    r.feed(true);
    if (i == 1100) {
      ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kIdentifyGap}));
    }
    r.now += kMs;
    r.bus.set_now(r.now);
    test::CountAllocations guard;
    r.loop->cycle(r.now);
    if (i > 1100) allocations += guard.count();
  }
  EXPECT_TRUE(r.loop->gap_routine_running()) << "the routine ran through the counted cycles";
  EXPECT_EQ(allocations, 0u);
}

TEST(ControlLoop, TheCycleMakesNoHeapAllocationAlsoWithTelemetryAndCommands) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  std::size_t allocations = 0;
  for (int i = 0; i < 300; ++i) {
    r.feed(true);
    if (i % 50 == 0) {  // a controller switch now and then, applied inside the measured cycle
      ASSERT_TRUE(r.telemetry.commands.push(
          {CommandKind::kSelectController, kAllControllers[static_cast<std::size_t>(i / 50 % 4)]}));
    }
    r.now += kMs;
    r.bus.set_now(r.now);
    test::CountAllocations guard;
    r.loop->cycle(r.now);
    allocations += guard.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
  EXPECT_EQ(r.loop->stats().commands_applied, 6u);
  StateSample s;
  std::uint64_t samples = 0;
  while (r.telemetry.state.pop(s)) ++samples;
  EXPECT_GT(samples, 300u) << "a state sample every cycle";
}

}  // namespace
}  // namespace balancer
