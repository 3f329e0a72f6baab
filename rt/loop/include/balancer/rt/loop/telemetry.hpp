#pragma once
// What the RT thread hands to the telemetry publisher and receives from it. No DDS here: the loop
// only fills fixed-size samples into lock-free rings and reads commands from one; the publisher
// thread (telemetry_publisher.hpp) does everything else.

#include <atomic>
#include <cstdint>

#include "balancer/control/controllers.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/rt/loop/telemetry_fields.hpp"
#include "balancer/rt/realtime/latest_ring.hpp"
#include "balancer/rt/realtime/spsc_ring.hpp"

namespace balancer {

/// One cycle's state (rt/balancer/state): a member per row of BALANCER_STATE_FIELDS
/// (telemetry_fields.hpp, with each field's meaning and units), zero until filled.
struct StateSample {
#define BALANCER_SAMPLE_MEMBER(type, member, wire, doc) type member{};
  BALANCER_STATE_FIELDS(BALANCER_SAMPLE_MEMBER)
#undef BALANCER_SAMPLE_MEMBER
};

/// Realtime. The estimate and the command of one cycle in a state sample (the loop and the
/// telemetry benchmark); stamp, sequence, controller, loop state, duties, currents and battery
/// are the caller's.
[[nodiscard]] inline StateSample state_sample(const EstimatedState& e, double motor_rad,
                                              const ControlOutput& out) noexcept {
  StateSample s;
  s.tilt_rad = e.tilt_rad;
  s.tilt_rate_rad_s = e.tilt_rate_rad_s;
  s.wheel_rad = e.wheel_rad;
  s.wheel_rate_rad_s = e.wheel_rate_rad_s;
  s.motor_rad = motor_rad;
  s.backlash_mode = e.backlash.backlash_mode;
  s.backlash_rad = e.backlash.backlash_rad;
  s.tilt_weight = out.backlash_weight;
  s.law = static_cast<std::uint8_t>(out.law);
  s.voltage_cmd_V = out.voltage_V;
  return s;
}

/// About 10 Hz (rt/balancer/diagnostics): a member per row of BALANCER_DIAGNOSTICS_FIELDS
/// (telemetry_fields.hpp), zero until filled. The loop fills all but the publisher's four.
struct DiagnosticsSample {
#define BALANCER_SAMPLE_MEMBER(type, member, wire, doc) type member{};
  BALANCER_DIAGNOSTICS_FIELDS(BALANCER_SAMPLE_MEMBER)
#undef BALANCER_SAMPLE_MEMBER
};

/// A validated command on its way to the RT thread (the publisher rejects anything else).
enum class CommandKind : std::uint8_t { kArm, kDisarm, kEstop, kSelectController, kIdentifyGap };
struct LoopCommand {
  CommandKind kind = CommandKind::kArm;
  ControllerKind controller = ControllerKind::kLqr;  ///< with kSelectController
};

/// Shared by the RT thread (producer of samples, consumer of commands) and the publisher thread.
struct Telemetry {
  LatestRing<StateSample, 512> state;  ///< a full ring drops the oldest, counted by the reader
  LatestRing<DiagnosticsSample, 8> diagnostics;
  SpscRing<LoopCommand, 16> commands;
  /// E-stop does not queue: a flag the RT thread reads every cycle, so it cannot be lost.
  std::atomic<bool> estop{false};
  /// The loop's clock at its latest cycle; with simulated_clock (a lockstep run) the publisher
  /// stamps its own events with it, else with CLOCK_MONOTONIC.
  std::atomic<std::int64_t> loop_time_ns{0};
  bool simulated_clock = false;
  int state_decimation = 1;     ///< publish every Nth cycle's state
  int diagnostics_every = 100;  ///< cycles between diagnostics samples
};

}  // namespace balancer
