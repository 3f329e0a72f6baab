// Lockstep without a kernel bus: balancerd's loop on the simulated clock closing the loop with the
// simulated robot in one process, period by period, exactly as balancer-sim --lockstep and
// balancerd --sim-time do over vcan (support/lockstep_run.hpp); and the lockstep wait itself.
#include <gtest/gtest.h>

#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <iostream>
#include <thread>
#include <utility>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/control/gap_dither.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/rt/lockstep/lockstep.hpp"
#include "balancer/rt/lockstep/sim_time_bus.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "support/lockstep_run.hpp"

namespace balancer {
namespace {

using test::kMs;
using test::lockstep_run;
using test::LockstepRun;

// While no SYNC comes and the socket reports an error at once (its link down; here a socket whose
// peer hung up), the lockstep wait sleeps between looks instead of spinning: at most one look per
// 10 ms, however fast or slow the machine runs.
TEST(RunLockstep, ASocketInErrorIsWaitedOnNotSpunOn) {
  InMemoryCanBus wire(InMemoryCanBusConfig{});
  SimTimeBus bus(wire, kMs);
  int fds[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_STREAM, 0, fds), 0);
  close(fds[1]);  // poll on fds[0]: POLLHUP at once, for good
  std::atomic<bool> stop{false};
  CyclicStats s;
  std::uint64_t waits = 0, looks = 0, cycles = 0;
  const auto start = std::chrono::steady_clock::now();
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    stop = true;
  });
  const bool gone = run_lockstep(
      bus, fds[0], 0, stop, s, waits, [&](std::int64_t) { ++cycles; }, [] { return true; },
      [&] {
        ++looks;
        return true;
      });
  stopper.join();
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::steady_clock::now() - start)
                      .count();
  close(fds[0]);
  EXPECT_FALSE(gone);
  EXPECT_EQ(cycles, 0u);
  EXPECT_GE(looks, 1u);
  EXPECT_LE(looks, static_cast<std::uint64_t>(ms / 10 + 1)) << "in " << ms << " ms";
}

TEST(Lockstep, TheDaemonsLoopBalancesTheSimulatedRobotInSimulatedTime) {
  const LockstepRun r = lockstep_run(1, 8.0, ControllerKind::kLqr);
  EXPECT_EQ(r.state, LoopState::kBalancing);
  EXPECT_FALSE(r.fell);
  EXPECT_LT(r.max_abs_tilt, 0.1) << "held at 0.05 rad, then balanced";
  // Fresh at period 1 (the first device frames), warm-up rt.estimator_warmup_s = 1 s, then a
  // command every period: all of it in simulated time, none of it on the wall clock.
  EXPECT_EQ(r.balancing_cycles, 8000u - 1 - 1000);
  EXPECT_EQ(r.duty_frames.size(), 2 * 8001u);
}

TEST(Lockstep, TwoRunsWithTheSameSeedAreIdenticalAndAnotherSeedIsNot) {
  const LockstepRun a = lockstep_run(1, 3.0, ControllerKind::kWeighted);
  const LockstepRun b = lockstep_run(1, 3.0, ControllerKind::kWeighted);
  const LockstepRun other = lockstep_run(2, 3.0, ControllerKind::kWeighted);
  ASSERT_EQ(a.state, LoopState::kBalancing);
  EXPECT_EQ(a.duty_frames, b.duty_frames);
  ASSERT_EQ(a.truth.size(), b.truth.size());
  EXPECT_EQ(std::memcmp(a.truth.data(), b.truth.data(), a.truth.size() * sizeof(double)), 0);
  EXPECT_NE(a.duty_frames, other.duty_frames) << "the sensor noise differs with the seed";
  EXPECT_NE(a.truth, other.truth);
}

double rms(const std::vector<double>& v, std::size_t from, std::size_t to) {
  double sum = 0.0;
  for (std::size_t i = from; i < to; ++i) sum += v[i] * v[i];
  return std::sqrt(sum / static_cast<double>(to - from));
}

// The daemon's loop with the load-side controller, seen on the wire: it balances the sandwich
// plant without the paper's LQR's limit cycle, whose duty is near bang-bang (docs/results.md:
// 11.6 V rms of 12 V).
TEST(Lockstep, LoadLqrBalancesWithoutTheLimitCycle) {
  const LockstepRun lqr = lockstep_run(1, 8.0, ControllerKind::kLqr);
  const LockstepRun load = lockstep_run(1, 8.0, ControllerKind::kLoadLqr);
  ASSERT_EQ(load.state, LoopState::kBalancing);
  EXPECT_FALSE(load.fell);
  EXPECT_LT(load.max_abs_tilt, 0.1);
  ASSERT_EQ(load.left_duty.size(), 8001u);
  ASSERT_EQ(lqr.left_duty.size(), 8001u);
  const double lqr_rms = rms(lqr.left_duty, 3000, 8001);
  const double load_rms = rms(load.left_duty, 3000, 8001);
  std::cerr << "duty rms over 3-8 s: lqr " << lqr_rms << ", load-lqr " << load_rms << '\n';
  EXPECT_GT(lqr_rms, 0.8) << "the baseline rattles";
  EXPECT_LT(load_rms, 0.25);
}

// A switch to the load-side controller while the paper's LQR rattles, at every 4th period of one
// 33 ms rattle cycle. It must not fall: its tilt restarts from the main estimator's
// (StateEstimator::reseed_load; without that this test fails, the robot falls) and its momentum
// from a filtered value, not from one sample of the rattle. It does lurch: in the 2 s after the
// switch the wheel goes up to 5.3 rad from where it was (1.3 at the best phase), where without a
// switch it goes 1.2 (LQR) or 1.75 rad (load-lqr) in the same 2 s. The bound is that, not a goal.
TEST(Lockstep, ASwitchFromTheRattlingLqrToLoadLqrKeepsItUp) {
  for (std::uint64_t at = 5000; at <= 5032; at += 4) {
    const LockstepRun r =
        lockstep_run(1, 9.0, ControllerKind::kLqr, {}, {},
                     {{at, {CommandKind::kSelectController, ControllerKind::kLoadLqr}}});
    ASSERT_EQ(r.state, LoopState::kBalancing) << at;
    EXPECT_FALSE(r.fell) << at;
    ASSERT_EQ(r.left_duty.size(), 9001u);
    EXPECT_GT(rms(r.left_duty, 2000, 5000), 0.8) << "the LQR rattled before the switch";
    EXPECT_LT(rms(r.left_duty, 6000, 9000), 0.25) << "and the rattle is gone a second after it";
    // How far the true wheel goes in the 2 s after the switch (truth: tilt, wheel, motor per
    // period from period 1).
    double farthest = 0.0;
    for (std::uint64_t n = at; n < at + 2000; ++n) {
      farthest = std::max(farthest, std::abs(r.truth[3 * n + 1] - r.truth[3 * at + 1]));
    }
    std::cerr << "switch at period " << at << ": the wheel within 2 s after, up to " << farthest
              << " rad from where it was\n";
    EXPECT_LT(farthest, 6.0) << at;
  }
}

// The duty's projection, on the wire, on the gap routine's square wave started at period `from`,
// over periods [lo, hi): duty per volt of dither (1 / 12 V battery = 0.083 if nothing took any
// back). The wave is continued past its 10 s, so that a dither that did not stop would show.
double dither_share(const std::vector<double>& duty, std::size_t from, std::size_t lo,
                    std::size_t hi) {
  GapDither endless;
  endless.duration_s = 60.0;
  double along = 0.0, norm = 0.0;
  for (std::size_t n = lo; n < hi; ++n) {
    const double v = gap_dither_V(endless, static_cast<double>(n - from) * 1e-3);
    along += duty[n] * v;
    norm += v * v;
  }
  return along / norm;
}

std::vector<std::pair<std::uint64_t, std::int64_t>> gap_steps(const LockstepRun& r) {
  std::vector<std::pair<std::uint64_t, std::int64_t>> steps;
  for (const auto& [n, e] : r.events) {
    if (e.event == LoopEvent::kGapRoutine) steps.emplace_back(n, e.a);
  }
  return steps;
}

std::pair<std::uint64_t, std::int64_t> step_at(std::uint64_t n, GapRoutineStep s) {
  return {n, static_cast<std::int64_t>(s)};
}

// The gap routine through the daemon's loop, asked for as a DDS command would ask: the dither is
// on the wire for 10 s and gone after it, the robot stays up, and Diagnostics reports a gap
// within 10 % of the simulated robot's (the sandwich plant, config/paper-robot.yaml's 0.366 rad).
TEST(Lockstep, TheGapRoutineDithersForItsTenSecondsAndReportsTheSimulatedGap) {
  const LockstepRun r = lockstep_run(1, 14.5, ControllerKind::kLoadLqr, {}, {},
                                     {{3000, {CommandKind::kIdentifyGap}}});
  ASSERT_EQ(r.state, LoopState::kBalancing);
  EXPECT_FALSE(r.fell);
  ASSERT_EQ(r.left_duty.size(), 14501u);
  const LockstepRun quiet = lockstep_run(1, 14.5, ControllerKind::kLoadLqr);
  const double on = dither_share(r.left_duty, 3000, 3000, 13000);
  const double off = dither_share(quiet.left_duty, 3000, 3000, 13000);
  const double after = dither_share(r.left_duty, 3000, 13000, 14500);
  std::cerr << "duty per volt of dither on the wire: " << on << " with the routine, " << off
            << " without, " << after << " after it\n";
  EXPECT_GT(on, 0.3 / 12.0) << "the dither is on the wire (load-lqr takes back about half)";
  EXPECT_LT(std::abs(off), 0.1 / 12.0);
  EXPECT_LT(std::abs(after), 0.1 / 12.0) << "and off after its 10 s";
  const auto steps = gap_steps(r);
  ASSERT_EQ(steps.size(), 2u);
  EXPECT_EQ(steps[0], step_at(3000, GapRoutineStep::kStarted));
  EXPECT_EQ(steps[1], step_at(13000, GapRoutineStep::kDone));  // 10 s later
  const double truth =
      load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml").robot.backlash_gap_motor_rad;
  ASSERT_TRUE(r.diagnostics);
  const DiagnosticsSample& d = *r.diagnostics;
  std::cerr << "the routine's gap " << d.gap_estimate_rad << " rad from " << d.gap_measurements
            << " measurements, the simulated robot's " << truth << '\n';
  EXPECT_NEAR(d.gap_estimate_rad, truth, 0.1 * truth);
  EXPECT_EQ(d.gap_method, static_cast<std::uint8_t>(GapMethod::kRebounds));
  EXPECT_EQ(d.gap_routine, static_cast<std::uint8_t>(GapRoutineState::kDone));
  EXPECT_GT(d.gap_measurements, 100u);
  EXPECT_NEAR(d.gap_routine_s, 10.0, 1e-9);
}

// A second request while one runs is refused, an e-stop aborts it with stops on the wire from
// that period, and no estimate is reported from a routine that did not run its course.
TEST(Lockstep, TheGapRoutineStopsWithTheRobot) {
  const LockstepRun r = lockstep_run(1, 6.0, ControllerKind::kLoadLqr, {}, {},
                                     {{3000, {CommandKind::kIdentifyGap}},
                                      {3500, {CommandKind::kIdentifyGap}},
                                      {4500, {CommandKind::kEstop}}});
  ASSERT_EQ(r.stopped.size(), 6001u);
  EXPECT_GT(dither_share(r.left_duty, 3000, 3000, 4500), 0.3 / 12.0);
  EXPECT_FALSE(r.stopped[4499]);
  for (std::size_t n = 4500; n <= 6000; ++n) ASSERT_TRUE(r.stopped[n]) << "stops from " << n;
  const auto steps = gap_steps(r);
  ASSERT_EQ(steps.size(), 3u);
  EXPECT_EQ(steps[0], step_at(3000, GapRoutineStep::kStarted));
  EXPECT_EQ(steps[1], step_at(3500, GapRoutineStep::kBusy));
  EXPECT_EQ(steps[2], step_at(4500, GapRoutineStep::kAborted));
  ASSERT_TRUE(r.diagnostics);
  EXPECT_TRUE(std::isnan(r.diagnostics->gap_estimate_rad));
  EXPECT_EQ(r.diagnostics->gap_routine, static_cast<std::uint8_t>(GapRoutineState::kAborted));
  EXPECT_NEAR(r.diagnostics->gap_routine_s, 1.5, 1e-9);
}

// Only after 1 s of load-lqr balancing: refused under the LQR and right after a switch to
// load-lqr; a switch away aborts it and the dither leaves the wire.
TEST(Lockstep, TheGapRoutineRunsOnlyAfterASecondOfLoadLqr) {
  const LockstepRun r =
      lockstep_run(1, 7.0, ControllerKind::kLqr, {}, {},
                   {{3000, {CommandKind::kIdentifyGap}},
                    {3500, {CommandKind::kSelectController, ControllerKind::kLoadLqr}},
                    {4000, {CommandKind::kIdentifyGap}},
                    {5000, {CommandKind::kIdentifyGap}},
                    {6000, {CommandKind::kSelectController, ControllerKind::kLqr}}});
  ASSERT_EQ(r.state, LoopState::kBalancing);
  const auto steps = gap_steps(r);
  ASSERT_EQ(steps.size(), 4u);
  EXPECT_EQ(steps[0], step_at(3000, GapRoutineStep::kRefused));  // the LQR drives
  EXPECT_EQ(steps[1], step_at(4000, GapRoutineStep::kRefused));  // load-lqr for 0.5 s only
  EXPECT_EQ(steps[2], step_at(5000, GapRoutineStep::kStarted));
  EXPECT_EQ(steps[3], step_at(6000, GapRoutineStep::kAborted));
  EXPECT_LT(std::abs(dither_share(r.left_duty, 3000, 3000, 4000)), 0.1 / 12.0)
      << "nothing dithered while refused";
  EXPECT_GT(dither_share(r.left_duty, 5000, 5000, 6000), 0.3 / 12.0);
  EXPECT_LT(std::abs(dither_share(r.left_duty, 5000, 6000, 7000)), 0.1 / 12.0)
      << "and nothing after the switch away";
}

// Each fault balancer-sim can inject, in the same lockstep in memory: from the period the fault
// begins (2 s: balancing for 1 s), how many periods until both motors get stops, and what the
// loop says. The bounds are the fault table's (issue 10); the vcan tests measure the same on the
// bus (tests/system/test_faults_vcan.cpp, DeviceFault).
struct FaultCase {
  const char* fault;
  int within_periods;  ///< stops from the period the fault begins, at most this much later
  std::uint32_t cause;
  LoopState end;
};

class LockstepFault : public ::testing::TestWithParam<FaultCase> {};

TEST_P(LockstepFault, StopsWithinItsBoundAndNamesItsCause) {
  const FaultCase& c = GetParam();
  const LockstepRun r = lockstep_run(1, 2.5, ControllerKind::kLqr, {c.fault});
  constexpr std::size_t kAt = 2000;
  ASSERT_GT(r.stopped.size(), kAt + 400);
  for (std::size_t n = 1100; n < kAt; ++n) ASSERT_FALSE(r.stopped[n]) << "balancing at " << n;
  std::size_t first = kAt;
  while (first < r.stopped.size() && !r.stopped[first]) ++first;
  std::cerr << c.fault << ": stops " << first - kAt << " periods after it began\n";
  EXPECT_LE(first - kAt, static_cast<std::size_t>(c.within_periods));
  for (std::size_t n = first; n < r.stopped.size(); ++n) ASSERT_TRUE(r.stopped[n]) << n;
  EXPECT_EQ(r.fault_causes & c.cause, c.cause);
  EXPECT_EQ(r.state, c.end);
}

// The IMU sends at 1 kHz: its last frames came in the period before the fault, stale after 4 ms.
INSTANTIATE_TEST_SUITE_P(
    EveryRow, LockstepFault,
    ::testing::Values(
        FaultCase{"imu-silent@2", 5, kFaultImuStale, LoopState::kFault},
        FaultCase{"motor-silent:left@2", 20, kFaultLeftMotorStale, LoopState::kFault},
        FaultCase{"vesc-fault:right:4@2", 101, kFaultRightDriver, LoopState::kFault},
        FaultCase{"over-temperature:left:95@2", 101, kFaultLeftOverTemp, LoopState::kFault},
        FaultCase{"under-voltage:8.5@2", 101, kFaultLeftBattery | kFaultRightBattery,
                  LoopState::kFault},
        FaultCase{"battery-reading:right:0@2", 101, kFaultRightBattery, LoopState::kFault},
        FaultCase{"battery-missing:left@2", 301, kFaultLeftBattery, LoopState::kFault},
        FaultCase{"encoder-parity:200@2", 3, kFaultEncoderStale, LoopState::kFault},
        FaultCase{"encoder-error:200@2", 3, kFaultEncoderStale, LoopState::kFault},
        FaultCase{"encoder-zero@2", 3, kFaultEncoderStale, LoopState::kFault},
        FaultCase{"encoder-one@2", 3, kFaultEncoderStale, LoopState::kFault}),
    [](const ::testing::TestParamInfo<FaultCase>& i) {
      std::string name;
      for (const char* p = i.param.fault; *p != '@'; ++p) name += std::isalnum(*p) ? *p : '_';
      return name;
    });

// A push no controller catches: the loop stops the motors and stays fallen until armed.
TEST(LockstepFault, APushBeyondCatchingIsAFall) {
  const LockstepRun r = lockstep_run(1, 3.0, ControllerKind::kLqr, {}, {{1.0, 20.0}});
  EXPECT_EQ(r.state, LoopState::kFallen);
  EXPECT_TRUE(r.stopped.back());
}

// What the loop only counts: two bad encoder reads in a row (it takes 3), malformed frames.
TEST(LockstepFault, TwoBadEncoderReadsAndMalformedFramesAreCountedOnly) {
  const LockstepRun r =
      lockstep_run(1, 2.5, ControllerKind::kLqr, {"encoder-parity:2@2", "corrupt-frames:50@2.1"});
  EXPECT_EQ(r.state, LoopState::kBalancing);
  for (std::size_t n = 1100; n < r.stopped.size(); ++n) ASSERT_FALSE(r.stopped[n]) << n;
  EXPECT_EQ(r.fault_causes, 0u);
  // 50 frames in turn: short STATUS, short STATUS_5, a STATUS_6, short ARI, short ACCS.
  EXPECT_EQ(r.rejected_frames, 20u);
  EXPECT_EQ(r.imu_rejected, 20u);
  EXPECT_EQ(r.unknown_frames, 10u);
}

}  // namespace
}  // namespace balancer
