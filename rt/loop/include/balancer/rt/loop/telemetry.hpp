#pragma once
// What the RT thread hands to the telemetry publisher and receives from it. No DDS here: the loop
// only fills fixed-size samples into lock-free rings and reads commands from one; the publisher
// thread (telemetry_publisher.hpp) does everything else.

#include <atomic>
#include <cstdint>

#include "balancer/control/controllers.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/rt/realtime/latest_ring.hpp"
#include "balancer/rt/realtime/spsc_ring.hpp"

namespace balancer {

/// One cycle's state (rt/balancer/state). Field meanings: dds_idl/msg/State.msg.
struct StateSample {
  std::int64_t stamp_ns = 0;   ///< the loop's clock at the start of the cycle (ControlLoop::cycle)
  std::uint64_t sequence = 0;  ///< consecutive per published sample, whatever the decimation
  double tilt_rad = 0.0;
  double tilt_rate_rad_s = 0.0;
  double wheel_rad = 0.0;
  double wheel_rate_rad_s = 0.0;
  double motor_rad = 0.0;
  bool backlash_mode = false;
  double backlash_rad = 0.0;
  double tilt_weight = 0.0;
  std::uint8_t controller = 0;  ///< ControllerKind
  std::uint8_t law = 0;         ///< ControlLaw
  std::uint8_t loop_state = 0;  ///< LoopState
  double voltage_cmd_V = 0.0;
  double duty_left = 0.0;
  double duty_right = 0.0;
  double current_left_A = 0.0;
  double current_right_A = 0.0;
  double battery_V = 0.0;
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

/// About 10 Hz (rt/balancer/diagnostics). Percentiles are since start; bus load over the last
/// interval. Field meanings: dds_idl/msg/Diagnostics.msg.
struct DiagnosticsSample {
  std::int64_t stamp_ns = 0;
  std::uint64_t sequence = 0;
  std::uint8_t loop_state = 0;
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  double rate_hz = 0.0;
  double latency_p50_us = 0.0, latency_p99_us = 0.0, latency_max_us = 0.0;
  double compute_p50_us = 0.0, compute_p99_us = 0.0, compute_max_us = 0.0;
  double imu_age_s = 0.0, left_status_age_s = 0.0, right_status_age_s = 0.0;
  std::uint32_t encoder_failures = 0;
  std::uint64_t encoder_parity_errors = 0;
  std::uint64_t can_rx_frames = 0, can_tx_frames = 0, can_kernel_drops = 0, can_tx_enobufs = 0;
  std::uint64_t can_error_frames = 0;
  std::uint8_t can_error_level = 0;
  double bus_load = 0.0;
  std::uint64_t log_records_dropped = 0;
  std::uint64_t record_dropped =
      0;  ///< balancerd --record's entries lost (full ring, failed write)
  // Everything dropped or refused, as counted (the publisher fills the last two).
  std::uint64_t unknown_frames = 0, send_failures = 0;
  std::uint64_t can_rx_errors = 0, can_rx_short = 0, can_tx_eagain = 0, can_tx_errors = 0;
  std::uint64_t encoder_transfer_failures = 0, encoder_error_flags = 0, encoder_stuck_replies = 0;
  std::uint64_t non_finite_cycles = 0;
  std::uint64_t imu_rejected_frames = 0, motor_rejected_frames = 0, fault_requests = 0;
  std::uint8_t left_fault_code = 0, right_fault_code = 0;
  double left_fet_temp_c = 0.0, right_fet_temp_c = 0.0;
  std::uint32_t fault_causes = 0;
  std::uint64_t can_link_downs = 0, can_reopens = 0, can_reopen_attempts = 0;
  std::uint64_t can_discarded_at_start = 0, can_kernel_drops_at_start = 0;
  std::uint64_t kalman_gated_updates = 0;
  std::uint64_t load_kalman_gated_updates = 0;  ///< the load-side estimate's own tilt filter
  double left_fault_age_s = 0.0, right_fault_age_s = 0.0;  ///< -1: nothing received yet
  double left_temp_age_s = 0.0, right_temp_age_s = 0.0;
  double left_battery_v = 0.0, right_battery_v = 0.0;
  double left_battery_age_s = 0.0, right_battery_age_s = 0.0;
  // The gap routine (estimation/gap_identifier.hpp): the estimate of the last routine that ran
  // its course (NaN: none yet), how, from how many measurements; and the latest routine's state
  // and seconds of dither so far.
  double gap_estimate_rad = 0.0;
  std::uint8_t gap_method = 0;         ///< GapMethod
  std::uint32_t gap_measurements = 0;  ///< plateau jumps + rebounds behind the estimate
  std::uint8_t gap_routine = 0;        ///< GapRoutineState
  double gap_routine_s = 0.0;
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
