#pragma once
// The fields of the telemetry topics and of the command, each written once, in wire order. From
// these tables: the loop's samples (StateSample, DiagnosticsSample in telemetry.hpp), the IDL and
// the ROS 2 .msg files (generated at build time by dds_idl/src/write_dds_types.cpp), the copy
// into the DDS types (rt/telemetry), balancer-echo's fields and columns (balancer/dds/fields.hpp)
// and, through the .msg files, the schemas of the MCAP logs. Adding a field is one row here; the
// loop's publish step (TelemetrySamples, telemetry_samples.hpp) then fills it, else it goes out as
// zero.
//
// A row of State and Diagnostics: X(type, member, wire, doc)
//   type    the C++ type: std::int64_t, std::uint64_t, std::uint32_t, std::uint8_t, bool, double
//   member  its name in the loop's sample struct
//   wire    its name in the IDL and the .msg (ROS 2 wants lower case: voltage_cmd_v)
//   doc     units and meaning, one line (the IDL's comment; "" when the name says it all)
// A row of Event and Command, which have no sample struct: X(type, wire, doc), and a type may also
// be BoundedString<N>, a string of at most N bytes (char[N + 1] in the DDS type).
//
// The wire names, types and order are the DDS contract: ROS 2 and recorded MCAP files read the
// CDR field by field. A new field is appended; moving, retyping or renaming one is a new contract
// for every reader.

#include <cstddef>
#include <cstdint>

namespace balancer {

/// In the tables: a string of at most N bytes (IDL string<N>, .msg string<=N).
template <std::size_t N>
struct BoundedString {
  static constexpr std::size_t kMaxBytes = N;
};

}  // namespace balancer

// clang-format off
#define BALANCER_STATE_FIELDS(X) \
  X(std::int64_t, stamp_ns, stamp_ns, \
    "the loop's clock (CLOCK_MONOTONIC) at the start of the cycle") \
  X(std::uint64_t, sequence, sequence_number, \
    "consecutive per published sample, whatever the decimation; a gap = samples lost on the way") \
  X(double, tilt_rad, tilt_rad, "estimated") \
  X(double, tilt_rate_rad_s, tilt_rate_rad_s, "") \
  X(double, wheel_rad, wheel_rad, "") \
  X(double, wheel_rate_rad_s, wheel_rate_rad_s, "") \
  X(double, motor_rad, motor_rad, "motor side, from the encoder") \
  X(bool, backlash_mode, backlash_mode, "the estimator says the gear is crossing its gap") \
  X(double, backlash_rad, backlash_rad, "signed gap still to cross, motor side") \
  X(double, tilt_weight, tilt_weight, "eq. 11 share of the backlash law, 0..1") \
  X(std::uint8_t, controller, controller, \
    "ControllerKind: 0 lqr, 1 pid, 2 switching, 3 weighted, 4 load-lqr") \
  X(std::uint8_t, law, law, "ControlLaw: 0 lqr, 1 pid, 2 backlash, 3 blended") \
  X(std::uint8_t, loop_state, loop_state, \
    "LoopState: 0 waiting, 1 warmup, 2 balancing, 3 fault, 4 fallen, 5 disarmed, 6 estop") \
  X(double, voltage_cmd_V, voltage_cmd_v, "") \
  X(double, duty_left, duty_left, "") \
  X(double, duty_right, duty_right, "") \
  X(double, current_left_A, current_left_a, "VESC STATUS") \
  X(double, current_right_A, current_right_a, "") \
  X(double, battery_V, battery_v, "VESC STATUS_5")

// Percentiles are since start; bus load over the last interval. The publisher thread fills four
// fields itself (state_samples_dropped, commands_rejected, dds_write_failures, mcap_lost).
#define BALANCER_DIAGNOSTICS_FIELDS(X) \
  X(std::int64_t, stamp_ns, stamp_ns, "") \
  X(std::uint64_t, sequence, sequence_number, "") \
  X(std::uint8_t, loop_state, loop_state, "") \
  X(std::uint64_t, cycles, cycles, "") \
  X(std::uint64_t, overruns, overruns, "") \
  X(double, rate_hz, rate_hz, "") \
  X(double, latency_p50_us, latency_p50_us, "") \
  X(double, latency_p99_us, latency_p99_us, "") \
  X(double, latency_max_us, latency_max_us, "") \
  X(double, compute_p50_us, compute_p50_us, "") \
  X(double, compute_p99_us, compute_p99_us, "") \
  X(double, compute_max_us, compute_max_us, "") \
  X(double, imu_age_s, imu_age_s, "freshness of each device; -1: nothing received yet") \
  X(double, left_status_age_s, left_status_age_s, "") \
  X(double, right_status_age_s, right_status_age_s, "") \
  X(std::uint32_t, encoder_failures, encoder_failures, "consecutive failed reads") \
  X(std::uint64_t, encoder_parity_errors, encoder_parity_errors, "") \
  X(std::uint64_t, can_rx_frames, can_rx_frames, "") \
  X(std::uint64_t, can_tx_frames, can_tx_frames, "") \
  X(std::uint64_t, can_kernel_drops, can_kernel_drops, "") \
  X(std::uint64_t, can_tx_enobufs, can_tx_enobufs, "") \
  X(std::uint64_t, can_error_frames, can_error_frames, "") \
  X(std::uint8_t, can_error_level, can_error_level, "0 active, 1 warning, 2 passive, 3 bus-off") \
  X(double, bus_load, bus_load, "fraction of the bit rate") \
  X(std::uint64_t, state_samples_dropped, state_samples_dropped, \
    "the publisher's: state samples overwritten in the ring before it took them") \
  X(std::uint64_t, log_records_dropped, log_records_dropped, "") \
  X(std::uint64_t, unknown_frames, unknown_frames, "received frames no device claimed (ignored)") \
  X(std::uint64_t, send_failures, send_failures, "command frames the bus refused") \
  X(std::uint64_t, can_rx_errors, can_rx_errors, "receive calls that failed") \
  X(std::uint64_t, can_rx_short, can_rx_short, "received messages shorter than a CAN frame") \
  X(std::uint64_t, can_tx_eagain, can_tx_eagain, "sends refused with EAGAIN") \
  X(std::uint64_t, can_tx_errors, can_tx_errors, "sends refused otherwise (ENETDOWN, ...)") \
  X(std::uint64_t, encoder_transfer_failures, encoder_transfer_failures, \
    "SPI transfers that failed") \
  X(std::uint64_t, encoder_error_flags, encoder_error_flags, "AS5047P replies with EF set") \
  X(std::uint64_t, encoder_stuck_replies, encoder_stuck_replies, \
    "AS5047P replies of a stuck data line") \
  X(std::uint64_t, non_finite_cycles, non_finite_cycles, \
    "cycles with a NaN or infinite estimate or command") \
  X(std::uint64_t, commands_rejected, commands_rejected, \
    "the publisher's: DDS commands refused by validation") \
  X(std::uint64_t, dds_write_failures, dds_write_failures, \
    "the publisher's: samples Cyclone refused") \
  X(std::uint64_t, imu_rejected_frames, imu_rejected_frames, \
    "IMU frames too short, not available or flagged in error") \
  X(std::uint64_t, motor_rejected_frames, motor_rejected_frames, \
    "motor driver status frames too short to decode (both)") \
  X(std::uint64_t, fault_requests, fault_requests, \
    "fault-code requests sent to the motor drivers") \
  X(std::uint8_t, left_fault_code, left_fault_code, \
    "each driver's own fault code (VESC mc_fault_code), 0 none") \
  X(std::uint8_t, right_fault_code, right_fault_code, "") \
  X(double, left_fet_temp_c, left_fet_temp_c, "each driver's FET temperature (VESC STATUS_4)") \
  X(double, right_fet_temp_c, right_fet_temp_c, "") \
  X(std::uint32_t, fault_causes, fault_causes, "every FAULT cause of this run (FaultCause bits)") \
  X(std::uint64_t, can_link_downs, can_link_downs, "the CAN interface went down or away") \
  X(std::uint64_t, can_reopens, can_reopens, "its socket reopened once it was back") \
  X(std::uint64_t, kalman_gated_updates, kalman_gated_updates, \
    "accelerometer corrections the tilt filter's gate skipped") \
  X(std::uint64_t, load_kalman_gated_updates, load_kalman_gated_updates, \
    "the same, of the load-side estimate's tilt filter") \
  X(std::uint64_t, can_reopen_attempts, can_reopen_attempts, \
    "tries to reopen it while it was down (one per 100 ms)") \
  X(std::uint64_t, can_discarded_at_start, can_discarded_at_start, \
    "frames queued during start-up, read and dropped (stale)") \
  X(std::uint64_t, can_kernel_drops_at_start, can_kernel_drops_at_start, \
    "frames the socket queue lost during start-up") \
  X(double, left_fault_age_s, left_fault_age_s, \
    "each driver's last fault-code answer; -1: none yet") \
  X(double, right_fault_age_s, right_fault_age_s, "") \
  X(double, left_temp_age_s, left_temp_age_s, \
    "each driver's last STATUS_4 (temperatures); -1: none yet") \
  X(double, right_temp_age_s, right_temp_age_s, "") \
  X(double, left_battery_v, left_battery_v, \
    "each driver's own reading of the battery (VESC STATUS_5)") \
  X(double, right_battery_v, right_battery_v, "") \
  X(double, left_battery_age_s, left_battery_age_s, "each driver's last STATUS_5; -1: none yet") \
  X(double, right_battery_age_s, right_battery_age_s, "") \
  X(double, gap_estimate_rad, gap_estimate_rad, \
    "2*alpha, motor side, from the last routine that ran its course; NaN: none") \
  X(std::uint8_t, gap_method, gap_method, \
    "GapMethod: 0 none, 1 plateaus (a stiff gear), 2 rebounds (a compliant one)") \
  X(std::uint32_t, gap_measurements, gap_measurements, \
    "plateau jumps + rebounds behind that estimate") \
  X(std::uint8_t, gap_routine, gap_routine, \
    "GapRoutineState of the latest routine: 0 never, 1 running, 2 done, 3 aborted") \
  X(double, gap_routine_s, gap_routine_s, "its seconds of dither so far") \
  X(std::uint64_t, record_dropped, record_dropped, \
    "balancerd --record: entries lost to a full ring or a failed write; 0: none or not recording") \
  X(std::uint64_t, mcap_lost, mcap_lost, \
    "the publisher's: samples balancerd --record-mcap's recorder missed (by their sequence " \
    "numbers); 0: none or not recording")

#define BALANCER_EVENT_FIELDS(X) \
  X(std::int64_t, stamp_ns, "") \
  X(std::uint64_t, sequence_number, "") \
  X(std::uint8_t, kind, "a LoopEvent (rt/loop/events.hpp)") \
  X(std::int64_t, value, "") \
  X(double, measure, "") \
  X(balancer::BoundedString<96>, text, "the log line; a longer one is cut")

#define BALANCER_COMMAND_FIELDS(X) \
  X(std::uint64_t, sequence_number, "") \
  X(std::uint8_t, command, "0 arm, 1 disarm, 2 estop, 3 select controller, 4 identify gap") \
  X(balancer::BoundedString<16>, controller, "with select: lqr, pid, switching, weighted, load-lqr")
// clang-format on
