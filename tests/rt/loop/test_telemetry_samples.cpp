// The loop's publish step on its own (label "unit"): what a state sample and a diagnostics sample
// say, read from the other steps: consecutive sequences, the duties as on the bus, the lower
// battery, device ages on the bus's clock (-1: never heard), the rate and the bus load over the
// time since the last sample.
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/rt/loop/robot_config.hpp"
#include "balancer/rt/loop/telemetry_samples.hpp"
#include "balancer/sim/chip_spi.hpp"
#include "loop_step_devices.hpp"

namespace balancer {
namespace {

using test::kMs;

struct Publish : test::StepDevices {
  LoopStats stats;
  DeviceHealth health{dc, 0.001};
  StateEstimator estimator{c.estimation};
  EstimatedState estimate;
  MotorOutput motors{bus, left, right, 1.0, -1.0};
  GapRoutine gap{gap_identifier_params(c), 0.001};
  TelemetrySamples samples;
};

SampleSources sources(Publish& p, const LoopDevices& d) {
  return {LoopState::kBalancing,
          ControllerKind::kLoadLqr,
          p.stats,
          d,
          p.health,
          p.estimate,
          p.estimator,
          p.motors,
          p.gap,
          nullptr,
          3};
}

TEST(TelemetrySamples, AStateSampleSaysWhatTheMotorsWereToldAsOnTheBus) {
  Publish p;
  p.feed_all(1000 * kMs, {.input_V = 12.0}, {.input_V = 10.0});
  ControlOutput u;
  u.voltage_V = 3.0;
  (void)p.motors.drive(u, {0.25, 0.3});
  p.estimate.tilt_rad = 0.01;
  p.bus.clear_sent();
  ChipSpi spi{[] { return std::uint16_t{0}; }};
  As5047pEncoder encoder{spi};
  const LoopDevices d{p.bus, p.left, p.right, p.imu, encoder};
  const StateSample s0 = p.samples.state(sources(p, d), {1001 * kMs, 1000 * kMs});
  const StateSample s1 = p.samples.state(sources(p, d), {1002 * kMs, 1001 * kMs});
  EXPECT_EQ(s0.sequence, 0u);
  EXPECT_EQ(s1.sequence, 1u);
  EXPECT_EQ(s0.stamp_ns, 1001 * kMs) << "the loop's clock";
  EXPECT_EQ(s0.duty_left, 0.25);
  EXPECT_EQ(s0.duty_right, -0.3);
  EXPECT_EQ(s0.voltage_cmd_V, 3.0);
  EXPECT_EQ(s0.tilt_rad, 0.01);
  EXPECT_NEAR(s0.battery_V, 10.0, 1e-9) << "the lower reading of the two";
  EXPECT_EQ(s0.controller, static_cast<std::uint8_t>(ControllerKind::kLoadLqr));
  EXPECT_EQ(s0.loop_state, static_cast<std::uint8_t>(LoopState::kBalancing));
}

TEST(TelemetrySamples, ADiagnosticsSampleTakesAgesOnTheBusClockAndRatesOverItsWindow) {
  Publish p;
  ChipSpi spi{[] { return std::uint16_t{0}; }};
  As5047pEncoder encoder{spi};
  const LoopDevices d{p.bus, p.left, p.right, p.imu, encoder};
  p.samples.start(1000 * kMs);
  p.feed_imu(1040 * kMs);
  p.feed_vesc(p.dc.left_controller_id, {}, 1030 * kMs);
  p.take();
  p.stats.cycles = 101;
  p.stats.send_failures = 7;
  const std::uint64_t bits0 = p.bus.load().bits();
  const DiagnosticsSample g = p.samples.diagnostics(sources(p, d), {1100 * kMs, 1050 * kMs});
  EXPECT_EQ(g.sequence, 0u);
  EXPECT_NEAR(g.rate_hz, 1000.0, 1e-9) << "100 cycles after the first in 100 ms";
  EXPECT_NEAR(g.imu_age_s, 0.010, 1e-12);
  EXPECT_NEAR(g.left_status_age_s, 0.020, 1e-12);
  EXPECT_EQ(g.right_status_age_s, -1.0) << "never heard";
  EXPECT_EQ(g.right_battery_age_s, -1.0);
  EXPECT_EQ(g.send_failures, 7u);
  EXPECT_EQ(g.record_dropped, 3u);
  EXPECT_EQ(g.can_rx_frames, p.bus.counters().rx_frames);
  EXPECT_EQ(g.gap_routine, static_cast<std::uint8_t>(GapRoutineState::kNever));
  EXPECT_TRUE(std::isnan(g.gap_estimate_rad));
  // 100 ms later, with two stops sent in between: the load is their bits over that window.
  (void)p.motors.stop();
  const std::uint64_t bits1 = p.bus.load().bits();
  ASSERT_GT(bits1, bits0);
  const DiagnosticsSample h = p.samples.diagnostics(sources(p, d), {1200 * kMs, 1150 * kMs});
  EXPECT_EQ(h.sequence, 1u);
  EXPECT_NEAR(h.bus_load, (bits1 - bits0) / (1e6 * 0.1), 1e-12);
}

}  // namespace
}  // namespace balancer
