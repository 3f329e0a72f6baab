// What balancerd's cycle on the in-memory bus publishes and takes (in_memory_loop.hpp): state
// samples as on the bus, the diagnostics' counts and each driver's health, commands that switch
// the controller or stop the robot, the recorder's losses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "balancer/control/controllers.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/recording/recording.hpp"
#include "in_memory_loop.hpp"

namespace balancer {
namespace {

using test::InMemoryLoop;
using test::kMs;
using test::Sent;

// The tilt filter skips its accelerometer correction while the body accelerates (|f| far from g,
// estimation.kalman.accel_gate_mps2): counted, and the count reaches the diagnostics, across the
// estimator's resets too.
TEST(ControlLoop, GatedKalmanUpdatesAreCountedInTheDiagnostics) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  const std::uint64_t before = r.loop->estimator().gated_updates();
  const std::uint64_t load_before = r.loop->estimator().load_gated_updates();
  const std::uint8_t sa = r.c.devices.imu_source_address;
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(r.bus.deliver(j1939::encode_angular_rate(3, sa, {}), r.now));
    ASSERT_TRUE(r.bus.deliver(j1939::encode_acceleration(2, sa, {0.0, 0.0, 13.0}), r.now));
    r.feed(false);
    r.cycle();
  }
  EXPECT_EQ(r.loop->estimator().gated_updates() - before, 20u) << "|f| = 13 m/s^2: each cycle";
  EXPECT_EQ(r.loop->estimator().load_gated_updates() - load_before, 20u) << "and the load side's";
  r.run(100);
  DiagnosticsSample g, last;
  while (r.telemetry.diagnostics.pop(g)) last = g;
  EXPECT_EQ(last.kalman_gated_updates, r.loop->estimator().gated_updates());
  EXPECT_GE(last.kalman_gated_updates, 20u);
  EXPECT_EQ(last.load_kalman_gated_updates, r.loop->estimator().load_gated_updates());
  EXPECT_GE(last.load_kalman_gated_updates, 20u);
}

// The state a subscriber sees is what the loop did: the sequence is consecutive, the duty in the
// sample is the one on the bus, and a ring nobody drains keeps the newest samples.
TEST(ControlLoop, StateSamplesMatchTheBusAndAFullRingKeepsTheNewest) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.telemetry.state_decimation = 1;
  StateSample s;
  while (r.telemetry.state.pop(s)) {
  }
  const std::uint64_t dropped_before = r.telemetry.state.dropped();
  (void)r.sent();
  r.counts = 3000;  // the wheel moved: a non-zero command
  r.feed(true);
  r.cycle();
  const std::vector<double> duties = r.sent().duties;
  ASSERT_EQ(duties.size(), 2u);
  ASSERT_TRUE(r.telemetry.state.pop(s));
  EXPECT_EQ(s.loop_state, static_cast<std::uint8_t>(LoopState::kBalancing));
  EXPECT_EQ(s.stamp_ns, r.now);
  EXPECT_NE(s.duty_left, 0.0);
  // VESC duty frames carry 1e-5 steps; left is VESC 1, right VESC 2, sent in that order.
  EXPECT_NEAR(s.duty_left, duties[0], 1e-5);
  EXPECT_NEAR(s.duty_right, duties[1], 1e-5);
  EXPECT_NEAR(s.voltage_cmd_V, s.duty_left * s.battery_V, 1e-9);
  EXPECT_DOUBLE_EQ(s.battery_V, 12.0);
  const std::uint64_t first = s.sequence + 1;
  const std::size_t n = decltype(r.telemetry.state)::capacity() + 40;
  for (std::size_t i = 0; i < n; ++i) {
    r.feed(true);
    r.cycle();
  }
  EXPECT_EQ(r.telemetry.state.backlog(), decltype(r.telemetry.state)::capacity() + 40);
  std::uint64_t expected = first + 40;  // the 40 oldest were overwritten
  std::size_t got = 0;
  while (r.telemetry.state.pop(s)) {
    EXPECT_EQ(s.sequence, expected++);
    ++got;
  }
  EXPECT_EQ(got, decltype(r.telemetry.state)::capacity());
  EXPECT_EQ(r.telemetry.state.dropped() - dropped_before, 40u);
  EXPECT_EQ(r.telemetry.state.backlog(), 0u);
  DiagnosticsSample g;
  std::uint64_t diagnostics = 0, last_cycles = 0;
  while (r.telemetry.diagnostics.pop(g)) {
    ++diagnostics;
    EXPECT_EQ(g.cycles % 100, 0u);
    EXPECT_GT(g.cycles, last_cycles);
    last_cycles = g.cycles;
  }
  // One every 100 cycles, the newest 8 kept.
  EXPECT_EQ(diagnostics, std::min<std::uint64_t>(8, r.loop->stats().cycles / 100));
  EXPECT_EQ(g.cycles, last_cycles);
  EXPECT_DOUBLE_EQ(g.imu_age_s, 1e-3);  // fed one period before the cycle
  EXPECT_DOUBLE_EQ(g.rate_hz, 1000.0);
  EXPECT_EQ(g.encoder_failures, 0u);
  EXPECT_GT(g.can_rx_frames, 0u);
}

// Each driver's health in Diagnostics: how old its fault-code answer, temperatures and battery
// reading are (-1: none yet), and the battery as each one reads it.
TEST(ControlLoop, DiagnosticsCarryEachDriversHealthAndItsAge) {
  InMemoryLoop r(true);
  r.answers = false;
  for (int i = 0; i < 100; ++i) {
    r.feed(true, {11.5, std::nan("")});
    r.cycle();
  }
  DiagnosticsSample g;
  ASSERT_TRUE(r.telemetry.diagnostics.pop(g));
  EXPECT_EQ(g.left_fault_age_s, -1.0);
  EXPECT_EQ(g.right_fault_age_s, -1.0);
  EXPECT_DOUBLE_EQ(g.left_temp_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.right_temp_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.left_battery_v, 11.5);
  EXPECT_DOUBLE_EQ(g.left_battery_age_s, 1e-3);
  EXPECT_EQ(g.right_battery_age_s, -1.0);
  r.answers = true;
  for (int i = 0; i < 100; ++i) {
    r.feed(i < 30);  // the IMU silent for the last 70 cycles: the drivers' ages stay fresh
    r.cycle();
  }
  ASSERT_TRUE(r.telemetry.diagnostics.pop(g));
  EXPECT_DOUBLE_EQ(g.left_fault_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.right_fault_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.right_battery_v, 12.0);
  EXPECT_DOUBLE_EQ(g.right_battery_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.imu_age_s, 71e-3);
}

TEST(ControlLoop, CommandsSwitchTheControllerLiveAndEstopLatchesUntilArmed) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  ASSERT_EQ(r.loop->active_controller(), ControllerKind::kWeighted);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kSelectController, ControllerKind::kLqr}));
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->active_controller(), ControllerKind::kLqr);
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing) << "switching does not interrupt balancing";
  StateSample s, last;
  while (r.telemetry.state.pop(s)) last = s;
  EXPECT_EQ(last.controller, static_cast<std::uint8_t>(ControllerKind::kLqr));
  EXPECT_EQ(last.law, static_cast<std::uint8_t>(ControlLaw::kLqr));
  // E-stop: zero duty from the next cycle on, whatever the devices say, until armed.
  r.telemetry.estop.store(true);
  (void)r.sent();
  int nonzero = 0;
  for (int i = 0; i < 100; ++i) {
    r.feed(true);
    r.counts = static_cast<std::uint16_t>(3000 + i);
    r.cycle();
    nonzero += r.sent().nonzero;
  }
  EXPECT_EQ(r.loop->state(), LoopState::kEstop);
  EXPECT_EQ(nonzero, 0);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kDisarm, ControllerKind::kLqr}));
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kEstop) << "disarm does not clear an e-stop";
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kLqr}));
  r.warm_up();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
  EXPECT_EQ(r.loop->active_controller(), ControllerKind::kLqr);
}

// A controller selected live holds the robot where it is: one that took over with the wheel far
// from where balancing began would otherwise drive it back (LQR wheel gain about 6 V/rad),
// which toppled the simulated robot after such a switch in the DDS end-to-end test.
TEST(ControlLoop, ASelectedControllerHoldsTheRobotWhereItIs) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.feed(true);
  r.cycle();  // the first balancing step: the wheel's origin is set here
  const double start = r.loop->estimate().wheel_rad;
  // The robot rolls upright by 3 motor turns (1.05 rad of wheel at 18:1) along a smooth
  // (half-cosine) profile over 1 s, so that the estimator is hardly shaken, then stands.
  const std::uint32_t from = r.counts;
  for (int i = 1; i <= 1300; ++i) {
    const double x = std::min(i, 1000) / 1000.0;
    const auto counts = static_cast<std::uint32_t>(
        from + std::lround(3 * 16384 * (1.0 - std::cos(std::numbers::pi * x)) / 2.0));
    r.counts = static_cast<std::uint16_t>(counts & 0x3FFF);
    r.feed(true);
    r.cycle();
  }
  ASSERT_GT(std::abs(r.loop->estimate().wheel_rad - start), 1.0);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kSelectController, ControllerKind::kLqr}));
  const GainRow K = lqr_design(r.c.robot, r.c.control).K;
  const double limit = r.c.control.voltage_limit_V;
  double origin = 0.0;
  for (int i = 0; i < 5; ++i) {
    r.feed(true);
    r.cycle();
    ASSERT_EQ(r.loop->active_controller(), ControllerKind::kLqr);
    const EstimatedState& e = r.loop->estimate();
    if (i == 0) origin = e.wheel_rad;  // the cycle that applied the command
    StateSample s, last;
    while (r.telemetry.state.pop(s)) last = s;
    // u = -K x (sec. IV.A), limited, with the wheel measured from where the switch found it ...
    const double hold = -(K(0) * e.tilt_rad + K(1) * e.tilt_rate_rad_s +
                          K(2) * (e.wheel_rad - origin) + K(3) * e.wheel_rate_rad_s);
    EXPECT_NEAR(last.voltage_cmd_V, std::clamp(hold, -limit, limit), 1e-6) << "cycle " << i;
    // ... not from where balancing began, which would command K_wheel * 1.05 rad (~6 V) more.
    const double back = hold - K(2) * (origin - start);
    EXPECT_GT(std::abs(std::clamp(back, -limit, limit) - std::clamp(hold, -limit, limit)), 3.0)
        << "cycle " << i << ": the test cannot tell holding from driving back";
  }
}

// balancerd --record whose writer cannot keep up: the ring is full, what the loop pushes is
// lost, and Diagnostics says how much (record_dropped), as the recorder counts it.
TEST(ControlLoop, EntriesTheRecorderLosesReachTheDiagnostics) {
  InMemoryLoop r(true);
  const auto recorder = std::make_unique<Recorder>();
  while (recorder->push({})) {
  }
  const std::uint64_t before = recorder->dropped();
  EXPECT_EQ(before, 1u) << "the push that found it full";
  r.loop->record_to(recorder.get());
  r.run(200);
  DiagnosticsSample g, last;
  while (r.telemetry.diagnostics.pop(g)) last = g;
  EXPECT_EQ(last.record_dropped, before + 200) << "one entry point a cycle (its bus unrecorded)";
  EXPECT_EQ(last.cycles, 200u);
}

}  // namespace
}  // namespace balancer
