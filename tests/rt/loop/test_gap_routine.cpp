// The loop's gap routine on its own (label "unit"): it starts only when allowed and not running,
// adds the dither for its whole duration (10 s of a 1.5 V / 3 V square wave at 5 Hz, the
// defaults of control/gap_dither.hpp), then ends with the identifier's estimate; an abort ends it
// without one. Each step is one event.
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/rt/loop/gap_routine.hpp"
#include "balancer/rt/loop/robot_config.hpp"
#include "loop_step_devices.hpp"

namespace balancer {
namespace {

struct Routine : test::StepDevices {
  GapRoutine gap{gap_identifier_params(c), 0.001};
  std::int64_t step_of(const LogRecord& r) { return r.a; }
};

TEST(GapRoutine, BeforeAnyRoutineThereIsNoEstimate) {
  Routine r;
  EXPECT_EQ(r.gap.state(), GapRoutineState::kNever);
  EXPECT_FALSE(r.gap.running());
  EXPECT_TRUE(std::isnan(r.gap.result().gap_rad));
  EXPECT_EQ(r.gap.dither_s(), 0.0);
  EXPECT_EQ(r.gap.step({}, {}, 0, r.log), 0.0) << "no dither when none runs";
}

TEST(GapRoutine, ItIsRefusedWhenNotAllowedAndBusyWhenRunning) {
  Routine r;
  r.gap.start(false, 1, r.log);
  EXPECT_FALSE(r.gap.running());
  r.gap.start(true, 2, r.log);
  EXPECT_TRUE(r.gap.running());
  r.gap.start(true, 3, r.log);
  const auto ev = r.events();
  ASSERT_EQ(ev.size(), 3u);
  EXPECT_EQ(ev[0].event, LoopEvent::kGapRoutine);
  EXPECT_EQ(ev[0].a, static_cast<std::int64_t>(GapRoutineStep::kRefused));
  EXPECT_EQ(ev[1].a, static_cast<std::int64_t>(GapRoutineStep::kStarted));
  EXPECT_EQ(ev[2].a, static_cast<std::int64_t>(GapRoutineStep::kBusy));
  EXPECT_EQ(r.gap.state(), GapRoutineState::kRunning);
}

TEST(GapRoutine, TheDitherRunsItsTenSecondsAsASquareWaveThenTheRoutineEnds) {
  Routine r;
  r.gap.start(true, 0, r.log);
  (void)r.events();
  int reversals = 0;
  double last = 0.0;
  int cycles = 0;
  for (; cycles < 20000; ++cycles) {
    const double v = r.gap.step({}, {}, cycles, r.log);
    if (v == 0.0) break;
    EXPECT_TRUE(std::abs(v) == 1.5 || std::abs(v) == 3.0) << v << " V at cycle " << cycles;
    if (last != 0.0 && std::signbit(v) != std::signbit(last)) ++reversals;
    last = v;
  }
  EXPECT_EQ(cycles, 10000) << "10 s at 1 kHz";
  EXPECT_EQ(reversals, 99) << "every 100 ms (5 Hz), over 10 s";
  EXPECT_EQ(r.gap.state(), GapRoutineState::kDone);
  EXPECT_FALSE(r.gap.running());
  EXPECT_NEAR(r.gap.dither_s(), 10.0, 0.002);
  const auto ev = r.events();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].a, static_cast<std::int64_t>(GapRoutineStep::kDone));
  EXPECT_EQ(ev[0].time_ns, 10000);
  // The still robot of this test turned nothing through the gap: whatever the identifier made of
  // it is the routine's result, and the event's number.
  EXPECT_EQ(std::isnan(ev[0].x), std::isnan(r.gap.result().gap_rad));
}

TEST(GapRoutine, AnAbortEndsItWithoutAResultAndIsOneEvent) {
  Routine r;
  r.gap.abort(1, r.log);
  EXPECT_TRUE(r.events().empty()) << "nothing runs: nothing to abort";
  r.gap.start(true, 2, r.log);
  (void)r.gap.step({}, {}, 3, r.log);
  r.gap.abort(4, r.log);
  r.gap.abort(5, r.log);
  EXPECT_EQ(r.gap.state(), GapRoutineState::kAborted);
  EXPECT_TRUE(std::isnan(r.gap.result().gap_rad));
  const auto ev = r.events();
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[1].a, static_cast<std::int64_t>(GapRoutineStep::kAborted));
  EXPECT_EQ(ev[1].time_ns, 4);
}

}  // namespace
}  // namespace balancer
