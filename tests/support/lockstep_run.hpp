#pragma once
// balancer-sim --lockstep and balancerd --sim-time in one process, without a kernel bus: the
// simulated robot and balancerd's loop on the simulated clock, period by period, as they run over
// vcan. For the lockstep tests (tests/rt/lockstep/) and the replay tests (tests/lab/).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "balancer/config/simulation_file.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/lockstep_protocol/sync_frame.hpp"
#include "balancer/rt/lockstep/sim_time_bus.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/recording/recording.hpp"
#include "balancer/rt/rig/rig.hpp"
#include "balancer/sim/chip_spi.hpp"
#include "balancer/sim/fault_plan.hpp"
#include "balancer/sim/simulated_robot.hpp"

namespace balancer::test {

constexpr std::int64_t kMs = 1000000;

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

inline std::string text(const can_frame& f) {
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
inline LockstepRun lockstep_run(std::uint64_t seed, double seconds, ControllerKind controller,
                                const std::vector<std::string>& faults = {},
                                std::vector<Push> pushes = {},
                                std::vector<TimedCommand> commands = {},
                                Recorder* recorder = nullptr) {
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
}  // namespace balancer::test
