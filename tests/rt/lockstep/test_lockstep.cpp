// Lockstep without a kernel bus: the simulator's VESC firmware and its gate, and balancerd's loop
// on the simulated clock closing the loop with the simulated robot in one process, period by
// period, exactly as balancer-sim --lockstep and balancerd --sim-time do over vcan.
#include <gtest/gtest.h>

#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <thread>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/control/gap_dither.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/lab/replay.hpp"
#include "balancer/lockstep_protocol/sync_frame.hpp"
#include "balancer/rt/lockstep/lockstep.hpp"
#include "balancer/rt/lockstep/sim_time_bus.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/recording/record_writer.hpp"
#include "balancer/rt/recording/recording.hpp"
#include "balancer/rt/rig/rig.hpp"
#include "balancer/sim/chip_spi.hpp"
#include "balancer/sim/fault_plan.hpp"
#include "balancer/sim/lockstep_gate.hpp"
#include "balancer/sim/simulated_robot.hpp"
#include "balancer/sim/vesc_model.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;

TEST(VescModel, HoldsTheLastDutyUntilItsTimeoutAndReleasesOnZero) {
  VescModel v(1, 1.0, 100.0, 10.0, 10.0);
  EXPECT_FALSE(v.duty(0)) << "released before the first command";
  EXPECT_FALSE(v.on_frame(vesc::set_duty(2, 0.5), 0)) << "another VESC's";
  EXPECT_TRUE(v.on_frame(vesc::set_duty(1, 0.5), 10 * kMs));
  EXPECT_EQ(v.duty(10 * kMs + 1000 * kMs).value_or(0), 0.5) << "at the timeout: still held";
  EXPECT_FALSE(v.timed_out(1010 * kMs));
  EXPECT_TRUE(v.timed_out(1010 * kMs + 1));
  EXPECT_FALSE(v.duty(1010 * kMs + 1)) << "the firmware released the motor";
  EXPECT_TRUE(v.on_frame(vesc::set_duty(vesc::kBroadcastId, -0.25), 2000 * kMs));
  EXPECT_EQ(v.duty(2000 * kMs).value_or(0), -0.25) << "a broadcast command is for every VESC";
  EXPECT_TRUE(v.on_frame(vesc::set_duty(1, 0.0), 2001 * kMs));
  EXPECT_FALSE(v.duty(2001 * kMs)) << "zero duty releases";
  EXPECT_EQ(v.commands(), 3u);
}

TEST(VescModel, InAFaultItLetsGoAndAnswersItsFaultCodeToWhoeverAsked) {
  VescModel v(1, 1.0, 100.0, 10.0, 10.0);
  EXPECT_TRUE(v.on_frame(vesc::set_duty(1, 0.5), 0));
  v.set_fault(5);
  EXPECT_FALSE(v.duty(kMs)) << "the firmware stops the motor in a fault";
  EXPECT_FALSE(v.take_request());
  EXPECT_FALSE(v.on_frame(vesc::request_fault_code(2, 0xFE), kMs)) << "to the other VESC";
  EXPECT_FALSE(v.take_request());
  EXPECT_FALSE(v.on_frame(vesc::request_fault_code(1, 0xFE), kMs)) << "a request, not a command";
  EXPECT_EQ(v.take_request(), 0xFE);
  EXPECT_FALSE(v.take_request()) << "one answer per request";
  EXPECT_EQ(v.fault(), 5);
  v.set_fault(0);
  EXPECT_EQ(v.duty(2 * kMs).value_or(0), 0.5) << "the fault gone, the command holds again";
}

TEST(VescModel, SendsItsStatusFramesAtTheirRatesExactly) {
  VescModel v(1, 1.0, 100.0, 20.0, 10.0);
  int status1 = 0, status4 = 0, status5 = 0;
  for (std::int64_t t = 0; t < 1000 * kMs; t += kMs) {  // one second of 1 ms periods
    const VescModel::Due d = v.due(t);
    status1 += d.status1;
    status4 += d.status4;
    status5 += d.status5;
    if (d.status1) {
      EXPECT_EQ(t % (10 * kMs), 0) << "STATUS every 10 ms on the dot";
    }
  }
  EXPECT_EQ(status1, 100);
  EXPECT_EQ(status4, 20);
  EXPECT_EQ(status5, 10);
}

// Held for good (balancer-sim --held), the robot stays at its initial tilt, wheels still, whatever
// the motors are told; held until driven, the same commands let it go and move it.
TEST(SimulatedRobot, HeldForGoodItStaysPutWhateverTheMotorsDo) {
  const SimulationSetup c = load_simulation(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  SimulatedRobot held(simulated_robot_params(c), 0.05, {}, 1, {}, Held::kAlways);
  SimulatedRobot let_go(simulated_robot_params(c), 0.05, {}, 1, {}, Held::kUntilDriven);
  const RobotState start = held.state();
  const std::uint16_t counts = held.encoder_counts();
  for (int n = 0; n < 500; ++n) {
    for (SimulatedRobot* w : {&held, &let_go}) {
      // Both wheels forward: the motors are mounted mirrored (devices.*_sign).
      EXPECT_EQ(
          w->on_frame(vesc::set_duty(c.devices.left_controller_id, 0.5 * c.devices.left_sign)), 1u);
      EXPECT_EQ(
          w->on_frame(vesc::set_duty(c.devices.right_controller_id, 0.5 * c.devices.right_sign)),
          2u);
      w->step();
    }
  }
  EXPECT_EQ(start.tilt_rad, 0.05);
  EXPECT_EQ(held.state().tilt_rad, start.tilt_rad);
  EXPECT_EQ(held.state().tilt_rate_rad_s, 0.0);
  EXPECT_EQ(held.state().wheel_rad, start.wheel_rad);
  EXPECT_EQ(held.state().motor_rad, start.motor_rad);
  EXPECT_EQ(held.encoder_counts(), counts);
  EXPECT_LT(held.released_at_s(), 0.0);
  EXPECT_NE(held.applied_V(), 0.0) << "the bridges drive; only the robot does not move";
  EXPECT_EQ(let_go.released_at_s(), 0.0) << "let go in the first period it was driven";
  EXPECT_GT(std::abs(let_go.state().wheel_rad - start.wheel_rad), 0.1)
      << "half duty for half a second turns it";
}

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

struct LockstepRun {
  std::vector<std::string> duty_frames;  // id#data, in bus order
  std::vector<double> truth;             // every period's tilt, wheel and motor angle
  LoopState state = LoopState::kWaiting;
  std::uint64_t balancing_cycles = 0;
  bool fell = false;
  double max_abs_tilt = 0.0;
  std::vector<bool> stopped;      ///< per period: both commands were zero duty
  std::vector<double> left_duty;  ///< per period: the left motor's duty, as on the wire
  std::uint32_t fault_causes = 0;
  std::uint64_t rejected_frames = 0, imu_rejected = 0, unknown_frames = 0;
  std::vector<std::pair<std::uint64_t, LogRecord>> events;  ///< the loop's log, by period
  std::optional<DiagnosticsSample> diagnostics;             ///< the last one published
};

std::string text(const can_frame& f) {
  char s[40];
  std::snprintf(s, sizeof s, "%08X#%02X%02X%02X%02X", f.can_id & CAN_EFF_MASK, f.data[0], f.data[1],
                f.data[2], f.data[3]);
  return s;
}

// A command, as DDS would bring it, taken at the start of a period.
struct TimedCommand {
  std::uint64_t period = 0;
  LoopCommand command;
};

// What balancer-sim --lockstep and balancerd --sim-time do, in one thread: period n's device
// frames then SYNC(n) onto balancerd's bus; one cycle; its two commands back to the VESCs; step.
LockstepRun lockstep_run(std::uint64_t seed, double seconds, ControllerKind controller,
                         const std::vector<std::string>& faults = {}, std::vector<Push> pushes = {},
                         std::vector<TimedCommand> commands = {}, Recorder* recorder = nullptr) {
  const SimulationSetup c = load_simulation(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  std::vector<Fault> plan;
  for (const std::string& f : faults) plan.push_back(parse_fault(f));
  SimulatedRobot world(simulated_robot_params(c), 0.05, std::move(pushes), seed,
                       FaultPlan(plan, kMs));
  Rig rig(c);
  InMemoryCanBusConfig bc;
  bc.filters = rig.filters();
  bc.filters.push_back(sync_frame::kFilter);  // as balancerd --sim-time sets it up
  InMemoryCanBus wire(bc);
  SimTimeBus bus(wire, kMs);
  ChipSpi spi([&world] { return world.encoder_counts(); },
              [&world] { return world.encoder_line(); });
  // balancerd --record: the loop's bus and SPI recorded, as balancerd wraps them.
  std::optional<RecordingBus> recording_bus;
  std::optional<RecordingSpi> recording_spi;
  if (recorder != nullptr) {
    recording_bus.emplace(bus, *recorder);
    recording_spi.emplace(spi, *recorder);
  }
  CanBus& loop_bus = recorder != nullptr ? static_cast<CanBus&>(*recording_bus) : bus;
  As5047pEncoder encoder(recorder != nullptr ? static_cast<SpiDevice&>(*recording_spi) : spi);
  LogRing log;
  const auto telemetry = std::make_unique<Telemetry>();
  ControlLoop loop(c, rig.devices(loop_bus, encoder), rig.controllers(controller), log,
                   commands.empty() ? nullptr : telemetry.get());
  loop.record_to(recorder);
  LockstepRun r;
  const auto periods = static_cast<std::uint64_t>(std::llround(seconds / c.control.period_s));
  for (std::uint64_t n = 0; n <= periods; ++n) {
    if (n > 0) {
      world.step();
      std::array<can_frame, SimulatedRobot::kMaxFrames> frames;
      const std::size_t k = world.device_frames(frames);
      for (std::size_t i = 0; i < k; ++i) (void)wire.deliver(frames[i], 0);
      r.truth.insert(r.truth.end(),
                     {world.state().tilt_rad, world.state().wheel_rad, world.state().motor_rad});
      r.max_abs_tilt = std::max(r.max_abs_tilt, std::abs(world.state().tilt_rad));
    }
    for (const TimedCommand& tc : commands) {
      if (tc.period == n) {
        EXPECT_TRUE(telemetry->commands.push(tc.command));
      }
    }
    // An overrun noted as the wall-clock loop notes one (in a recording, an entry point of its
    // own).
    if (recorder != nullptr && n == 1234) loop.note_overrun(bus.now_ns(), 3);
    // As balancerd --sim-time does: the recording is lossless, simulated time waits for it.
    while (recorder != nullptr && recorder->backlog() > Recorder::kCapacity / 2)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    EXPECT_TRUE(wire.deliver(sync_frame::encode(n), 0));
    EXPECT_TRUE(bus.next_period());
    EXPECT_EQ(bus.now_ns(), static_cast<std::int64_t>(n) * kMs);
    loop.cycle(bus.now_ns());
    unsigned answered = 0;
    int stops = 0;
    for (const can_frame& f : wire.take_sent()) {
      answered |= world.on_frame(f);
      const auto duty = vesc::decode_duty(f);
      if (!duty) continue;  // a fault-code request
      r.duty_frames.push_back(text(f));
      stops += *duty == 0.0 ? 1 : 0;
      if ((f.can_id & 0xFFu) == c.devices.left_controller_id) r.left_duty.push_back(*duty);
    }
    EXPECT_EQ(answered, 3u) << "period " << n << ": one command to each motor";
    r.stopped.push_back(stops == 2);
    for (LogRecord e; log.pop(e);) r.events.emplace_back(n, e);
    for (DiagnosticsSample d; telemetry->diagnostics.pop(d);) r.diagnostics = d;
  }
  if (recorder != nullptr) {  // balancerd's exit stop, recorded with the rest
    loop.stop(bus.now_ns());
    for (const can_frame& f : wire.take_sent()) r.duty_frames.push_back(text(f));
  }
  r.state = loop.state();
  r.fault_causes = loop.stats().fault_causes;
  r.rejected_frames = rig.left().status().rejected_frames + rig.right().status().rejected_frames;
  r.imu_rejected = rig.imu().counters().rejected;
  r.unknown_frames = loop.stats().unknown_frames;
  r.balancing_cycles = loop.stats().balancing_cycles;
  r.fell = world.fell();
  return r;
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

// balancerd --record, then balancer-lab replay: the lockstep run above, recorded through the
// RecordingBus and RecordingSpi and written by the writer thread, replayed through a new loop
// from its files alone. Its frames must be those the run put on the wire, bit for bit: the duty
// frames the test took off the wire itself, the requests and the exit stops with them.
class Replay : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("balancer-replay-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  // 6 s: LQR balances, the IMU is silent for 50 ms (a resume), encoder parity errors and corrupt
  // frames; load-lqr by command, its gap routine asked for, an e-stop, an arm, balancing again.
  LockstepRun record(const std::string& path) {
    const auto recorder = std::make_unique<Recorder>();
    RecordingHeader h;
    h.clock = "simulation";
    h.interface = "vcan0";
    h.controller = "lqr";
    h.commands = true;
    (void)load_config({BALANCER_CONFIG_DIR "/paper-robot.yaml"}, h.config_yaml);
    RecordWriter writer(*recorder, path, h);
    LockstepRun run =
        lockstep_run(1, 6.0, ControllerKind::kLqr,
                     {"imu-silent@2.3+0.05", "encoder-parity:2@2.4", "corrupt-frames:20@2.45"}, {},
                     {{2500, {CommandKind::kSelectController, ControllerKind::kLoadLqr}},
                      {3600, {CommandKind::kIdentifyGap}},
                      {4000, {CommandKind::kEstop}},
                      {4100, {CommandKind::kArm}}},
                     recorder.get());
    writer.finish();
    EXPECT_FALSE(writer.write_failed());
    EXPECT_EQ(recorder->dropped(), 0u) << "simulated time waits for the writer";
    return run;
  }
  static std::string companion_text(const std::string& path) {
    std::ifstream in(path + ".companion");
    return {std::istreambuf_iterator<char>(in), {}};
  }
  std::filesystem::path dir_;
};

std::vector<std::string> duty_texts(const std::vector<ReplayedFrame>& frames) {
  std::vector<std::string> out;
  for (const ReplayedFrame& f : frames) {
    if (vesc::decode_duty(f.frame)) out.push_back(text(f.frame));
  }
  return out;
}

TEST_F(Replay, ALockstepRecordingReplaysBitForBit) {
  const std::string path = (dir_ / "frames.log").string();
  const LockstepRun run = record(path);
  const Recording rec = read_recording(path);
  EXPECT_EQ(rec.lost, 0u);
  ReplayOptions keep;
  keep.keep_frames = true;
  const ReplayResult r = replay(rec, keep);
  EXPECT_EQ(r.mismatched_entry_points, 0u) << r.first_mismatch;
  EXPECT_EQ(r.spi_mismatches, 0u);
  EXPECT_EQ(r.cycles, 6001u) << "periods 0 to 6000";
  EXPECT_EQ(r.entry_points, 6003u) << "an overrun and the exit stop";
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.frames_sent, r.recorded_frames_sent);
  // The replayed duties are what went onto the wire (taken off it by the run, not recorded).
  EXPECT_EQ(duty_texts(r.frames), run.duty_frames);
  EXPECT_EQ(r.final_state, run.state);
  EXPECT_EQ(r.controller, ControllerKind::kLqr) << "it starts with the recorded controller";
  ASSERT_EQ(r.trace.trace.size(), 6001u) << "a state sample each cycle, for the figures";
  EXPECT_DOUBLE_EQ(r.trace.trace.back().t_s, 6.0);
  // The run did what the recording is to cover: a resume, the routine, the e-stop, balancing.
  EXPECT_EQ(run.state, LoopState::kBalancing);
  EXPECT_GT(r.balancing_cycles, 3000u);
  int estops = 0, resumes = 0, routines = 0;
  for (const auto& [period, e] : run.events) {
    estops += e.event == LoopEvent::kEmergencyStop;
    resumes += e.event == LoopEvent::kResumed;
    routines += e.event == LoopEvent::kGapRoutine &&
                e.a == static_cast<std::int64_t>(GapRoutineStep::kStarted);
  }
  EXPECT_EQ(estops, 1);
  EXPECT_EQ(resumes, 1);
  EXPECT_EQ(routines, 1);
  // FILE itself: one can-utils log line per frame received or sent, in the recorded order.
  std::vector<std::string> expected;
  for (const RecordEntry& e : rec.entries) {
    if (e.kind == RecordKind::kReceived || (e.kind == RecordKind::kSent && e.ok))
      expected.push_back(can_log_line(e.frame, e.t_ns, "vcan0"));
  }
  std::ifstream log(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(log, line);) lines.push_back(line);
  EXPECT_EQ(lines, expected);
  EXPECT_GT(lines.size(), 2 * r.frames_sent) << "the devices' frames and the loop's";
}

TEST_F(Replay, AnotherControllerOrOneChangedFrameIsSeen) {
  const std::string path = (dir_ / "frames.log").string();
  (void)record(path);
  const Recording rec = read_recording(path);
  ReplayOptions pid;
  pid.controller = ControllerKind::kPid;
  const ReplayResult other = replay(rec, pid);
  EXPECT_GT(other.mismatched_entry_points, 1000u) << "PID commands other duties";
  EXPECT_EQ(other.cycles, 6001u);
  EXPECT_EQ(other.controller, ControllerKind::kPid);
  // One IMU rate sample changed, while LQR balances (2 s): the estimate differs from there on,
  // and so do the duties.
  Recording changed = rec;
  bool balancing = false, found = false;
  for (RecordEntry& e : changed.entries) {
    balancing |= e.kind == RecordKind::kCycle && e.t_ns == 2'000'000'000;
    if (balancing && e.kind == RecordKind::kReceived &&
        (e.frame.can_id & 0x3FFFF00u) == 0x0F02A00u) {  // ARI, PGN 0xF02A
      e.frame.data[1] ^= 0x40;
      found = true;
      break;
    }
  }
  ASSERT_TRUE(found) << "the recording holds the IMU's ARI frames";
  const ReplayResult r = replay(changed, {});
  EXPECT_GT(r.mismatched_entry_points, 0u);
  EXPECT_NE(r.first_mismatch, "");
}

TEST_F(Replay, ARecordingWithALossIsReplayedUpToIt) {
  const std::string path = (dir_ / "frames.log").string();
  (void)record(path);
  std::string companion = companion_text(path);
  // A loss noted after the 2000th cycle, as the writer notes one.
  std::size_t at = 0;
  for (int cycles = 0; cycles <= 2000; ++cycles) at = companion.find("\ncycle ", at + 1);
  companion.insert(at + 1, "lost 7\n");
  ASSERT_EQ(companion.substr(companion.size() - 6), "end 0\n");
  companion.replace(companion.size() - 6, 6, "end 7\n");
  std::ofstream(path + ".companion", std::ios::trunc) << companion;
  const Recording rec = read_recording(path);
  EXPECT_EQ(rec.lost, 7u);
  const ReplayResult r = replay(rec, {});
  EXPECT_EQ(r.mismatched_entry_points, 0u) << r.first_mismatch;
  EXPECT_EQ(r.entry_points, 2000u) << "the 2000 cycles and the overrun before the loss, less the "
                                      "last, which the loss may have cut short";
  EXPECT_FALSE(r.complete);
}

// A recording cut off (a crash, a kill): no end line, and its last line without its newline.
TEST_F(Replay, ARecordingCutOffIsReplayedUpToItsLastWholeEntryPoint) {
  const std::string path = (dir_ / "frames.log").string();
  (void)record(path);
  std::string companion = companion_text(path);
  const std::size_t end = companion.rfind("end 0\n");
  ASSERT_EQ(end + 6, companion.size()) << "a finished recording ends so";
  companion.resize(end - 3);  // and the last entry cut short
  std::ofstream(path + ".companion", std::ios::trunc) << companion;
  const Recording rec = read_recording(path);
  EXPECT_FALSE(rec.ended);
  const ReplayResult r = replay(rec, {});
  EXPECT_EQ(r.mismatched_entry_points, 0u) << r.first_mismatch;
  EXPECT_EQ(r.entry_points, 6002u) << "all but the exit stop, whose last send is cut";
  EXPECT_FALSE(r.complete);
}

// The writer's side of a loss: a ring that filled before it ran. The loss is noted before the
// first entry it writes after it (early, never late), so nothing is claimed complete.
TEST(RecordWriter, ALossIsNotedBeforeTheEntriesThatFollowIt) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("balancer-record-loss-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "frames.log").string();
  const auto recorder = std::make_unique<Recorder>();
  RecordEntry cycle;
  cycle.kind = RecordKind::kCycle;
  for (std::size_t i = 0; i < Recorder::kCapacity + 5; ++i) {
    cycle.t_ns = static_cast<std::int64_t>(i);
    (void)recorder->push(cycle);
  }
  EXPECT_EQ(recorder->dropped(), 5u);
  RecordingHeader header;
  header.controller = "lqr";
  {
    RecordWriter writer(*recorder, path, header);
    writer.finish();
    EXPECT_FALSE(writer.write_failed());
  }
  const Recording rec = read_recording(path);
  EXPECT_EQ(rec.lost, 5u);
  EXPECT_TRUE(rec.ended);
  EXPECT_EQ(rec.entries.size(), Recorder::kCapacity);
  EXPECT_EQ(rec.complete_entries, 0u);
  // A second recording to the same file keeps the first as frames.log.1.
  { RecordWriter writer(*recorder, path, header); }
  EXPECT_EQ(read_recording(path + ".1").entries.size(), Recorder::kCapacity);
  EXPECT_TRUE(read_recording(path).entries.empty());
  std::filesystem::remove_all(dir);
}

TEST(RecordingFile, ABadLineIsNamedWithItsNumber) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("balancer-recording-bad-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "frames.log").string();
  {
    std::ofstream out(path + ".companion");
    write_companion_header(out, {"wall", "can0", "lqr", false, "a: 1\nb: 2", "x86_64 test"});
    out << "cycle 1000\nrx 5 00000B01 9 00\n";
  }
  try {
    (void)read_recording(path);
    ADD_FAILURE() << "a frame of 9 bytes was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(
        std::string(e.what()).find("frames.log.companion:11: a frame's length must be at most 8"),
        std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(dir);
  EXPECT_THROW((void)read_recording(path), std::runtime_error) << "no companion";
}

TEST(RecordingFile, LinesAreInCanUtilsLogFormat) {
  can_frame eff{};
  eff.can_id = 0x00000B01u | CAN_EFF_FLAG;
  eff.len = 4;
  eff.data[0] = 0x00;
  eff.data[1] = 0x01;
  eff.data[2] = 0xAB;
  eff.data[3] = 0xFF;
  EXPECT_EQ(can_log_line(eff, 12'345'678'901, "can0"), "(12.345678) can0 00000B01#0001ABFF");
  can_frame sff{};
  sff.can_id = 0x123;
  EXPECT_EQ(can_log_line(sff, 1'000, "vcan0"), "(0.000001) vcan0 123#");
  sff.can_id |= CAN_RTR_FLAG;
  EXPECT_EQ(can_log_line(sff, 0, "vcan0"), "(0.000000) vcan0 123#R");
  RecordEntry spi;
  spi.kind = RecordKind::kSpi;
  spi.ok = true;
  spi.words = 2;
  spi.spi_tx = {0xFFFF, 0x0000};
  spi.spi_rx = {0x1234, 0x8001};
  EXPECT_EQ(companion_line(spi), "spi 1 2 FFFF 0000 1234 8001");
}

// Every kind of companion line, written as the writer writes it and read back, field for field.
TEST(RecordingFile, EveryKindOfEntryReadsBackAsWritten) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("balancer-recording-kinds-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "frames.log").string();
  std::vector<RecordEntry> written;
  const auto add = [&written](RecordKind k, std::int64_t t, std::int64_t n = 0) -> RecordEntry& {
    RecordEntry e;
    e.kind = k;
    e.t_ns = t;
    e.n = n;
    return written.emplace_back(e);
  };
  add(RecordKind::kStartDisarmed, 5);
  add(RecordKind::kCycle, 1'000'000);
  add(RecordKind::kEstop, 0);
  RecordEntry& cmd = add(RecordKind::kCommand, 0);
  cmd.command = static_cast<std::uint8_t>(CommandKind::kSelectController);
  cmd.controller = static_cast<std::uint8_t>(ControllerKind::kLoadLqr);
  RecordEntry& rx = add(RecordKind::kReceived, 999'999);
  rx.frame.can_id = 0x0CF02A80u | CAN_EFF_FLAG;
  rx.frame.len = 8;
  for (int b = 0; b < 8; ++b) rx.frame.data[b] = static_cast<std::uint8_t>(0x11 * b);
  RecordEntry& end = add(RecordKind::kReceiveEnd, 0, 1);
  end.link_up = false;
  end.level = static_cast<std::uint8_t>(CanErrorState::Level::kPassive);
  add(RecordKind::kBusNow, 1'000'123);
  RecordEntry& spi = add(RecordKind::kSpi, 0);
  spi.ok = false;
  spi.words = 1;
  spi.spi_tx[0] = 0xFFFF;
  spi.spi_rx[0] = 0x4001;
  RecordEntry& tx = add(RecordKind::kSent, 1'000'200);
  tx.frame.can_id = 0x001u | CAN_EFF_FLAG;
  tx.frame.len = 4;
  tx.frame.data[3] = 0x7F;
  tx.ok = false;
  tx.link_up = false;
  tx.level = static_cast<std::uint8_t>(CanErrorState::Level::kBusOff);
  add(RecordKind::kOverrun, 2'000'000, 3);
  add(RecordKind::kStop, 3'000'000);
  {
    std::ofstream out(path + ".companion");
    write_companion_header(out, {"simulation", "vcan0", "pid", true, "a: 1\n", "arm test"});
    for (const RecordEntry& e : written) out << companion_line(e) << '\n';
    out << "end 0\n";
  }
  const Recording rec = read_recording(path);
  EXPECT_EQ(rec.header.clock, "simulation");
  EXPECT_EQ(rec.header.controller, "pid");
  EXPECT_TRUE(rec.header.commands);
  EXPECT_EQ(rec.header.build, "arm test");
  EXPECT_EQ(rec.header.config_yaml, "a: 1\n");
  EXPECT_TRUE(rec.ended);
  ASSERT_EQ(rec.entries.size(), written.size());
  for (std::size_t i = 0; i < written.size(); ++i) {
    const RecordEntry& a = written[i];
    const RecordEntry& b = rec.entries[i];
    EXPECT_EQ(a.kind, b.kind) << i;
    EXPECT_EQ(a.t_ns, b.t_ns) << i;
    EXPECT_EQ(a.n, b.n) << i;
    EXPECT_EQ(a.ok, b.ok) << i;
    EXPECT_EQ(a.link_up, b.link_up) << i;
    EXPECT_EQ(a.level, b.level) << i;
    EXPECT_EQ(a.command, b.command) << i;
    EXPECT_EQ(a.controller, b.controller) << i;
    EXPECT_EQ(a.words, b.words) << i;
    EXPECT_EQ(a.spi_tx, b.spi_tx) << i;
    EXPECT_EQ(a.spi_rx, b.spi_rx) << i;
    EXPECT_EQ(a.frame.can_id, b.frame.can_id) << i;
    EXPECT_EQ(a.frame.len, b.frame.len) << i;
    EXPECT_EQ(std::memcmp(a.frame.data, b.frame.data, 8), 0) << i;
  }
  // Malformed loss and end lines, each named with its line: 7 header lines, the config's
  // and its end, 11 entries.
  for (const auto& [line, what] : std::vector<std::pair<std::string, std::string>>{
           {"lost x", ":21: 'x' is not a number"},
           {"lost 99999999999999999999", ":21: '99999999999999999999' is not a number"},
           {"end 1 2", ":21: unexpected '2' at the end"},
           {"lost 0", ":21: the count of entries lost only grows"},
           {"rx 1 00000001 1 00", ":22: rx lines without their rx-end"}}) {
    {
      std::ofstream out(path + ".companion");
      write_companion_header(out, {"wall", "can0", "lqr", false, "a: 1\n", "x"});
      for (const RecordEntry& e : written) out << companion_line(e) << '\n';
      out << line << "\ncycle 9\nend 0\n";
    }
    try {
      (void)read_recording(path);
      ADD_FAILURE() << line << " was read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("frames.log.companion" + what), std::string::npos)
          << line << ": " << e.what();
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace balancer
