#pragma once
// One list of fields per DDS type, used for printing (ros2 topic echo style) and for CSV.

#include <cstdint>
#include <string>

#include "balancer/dds/dds.hpp"

namespace balancer::echo {

template <typename F>
void for_each_field(const balancer_msg_dds__State_& s, F&& f) {
  f("stamp_ns", s.stamp_ns);
  f("sequence_number", s.sequence_number);
  f("tilt_rad", s.tilt_rad);
  f("tilt_rate_rad_s", s.tilt_rate_rad_s);
  f("wheel_rad", s.wheel_rad);
  f("wheel_rate_rad_s", s.wheel_rate_rad_s);
  f("motor_rad", s.motor_rad);
  f("backlash_mode", s.backlash_mode);
  f("backlash_rad", s.backlash_rad);
  f("tilt_weight", s.tilt_weight);
  f("controller", s.controller);
  f("law", s.law);
  f("loop_state", s.loop_state);
  f("voltage_cmd_v", s.voltage_cmd_v);
  f("duty_left", s.duty_left);
  f("duty_right", s.duty_right);
  f("current_left_a", s.current_left_a);
  f("current_right_a", s.current_right_a);
  f("battery_v", s.battery_v);
}

template <typename F>
void for_each_field(const balancer_msg_dds__Diagnostics_& d, F&& f) {
  f("stamp_ns", d.stamp_ns);
  f("sequence_number", d.sequence_number);
  f("loop_state", d.loop_state);
  f("cycles", d.cycles);
  f("overruns", d.overruns);
  f("rate_hz", d.rate_hz);
  f("latency_p50_us", d.latency_p50_us);
  f("latency_p99_us", d.latency_p99_us);
  f("latency_max_us", d.latency_max_us);
  f("compute_p50_us", d.compute_p50_us);
  f("compute_p99_us", d.compute_p99_us);
  f("compute_max_us", d.compute_max_us);
  f("imu_age_s", d.imu_age_s);
  f("left_status_age_s", d.left_status_age_s);
  f("right_status_age_s", d.right_status_age_s);
  f("encoder_failures", d.encoder_failures);
  f("encoder_parity_errors", d.encoder_parity_errors);
  f("can_rx_frames", d.can_rx_frames);
  f("can_tx_frames", d.can_tx_frames);
  f("can_kernel_drops", d.can_kernel_drops);
  f("can_tx_enobufs", d.can_tx_enobufs);
  f("can_error_frames", d.can_error_frames);
  f("can_error_level", d.can_error_level);
  f("bus_load", d.bus_load);
  f("state_samples_dropped", d.state_samples_dropped);
  f("log_records_dropped", d.log_records_dropped);
  f("unknown_frames", d.unknown_frames);
  f("send_failures", d.send_failures);
  f("can_rx_errors", d.can_rx_errors);
  f("can_rx_short", d.can_rx_short);
  f("can_tx_eagain", d.can_tx_eagain);
  f("can_tx_errors", d.can_tx_errors);
  f("encoder_transfer_failures", d.encoder_transfer_failures);
  f("encoder_error_flags", d.encoder_error_flags);
  f("encoder_stuck_replies", d.encoder_stuck_replies);
  f("non_finite_cycles", d.non_finite_cycles);
  f("commands_rejected", d.commands_rejected);
  f("dds_write_failures", d.dds_write_failures);
  f("imu_rejected_frames", d.imu_rejected_frames);
  f("motor_rejected_frames", d.motor_rejected_frames);
  f("fault_requests", d.fault_requests);
  f("left_fault_code", d.left_fault_code);
  f("right_fault_code", d.right_fault_code);
  f("left_fet_temp_c", d.left_fet_temp_c);
  f("right_fet_temp_c", d.right_fet_temp_c);
  f("fault_causes", d.fault_causes);
  f("can_link_downs", d.can_link_downs);
  f("can_reopens", d.can_reopens);
  f("kalman_gated_updates", d.kalman_gated_updates);
  f("load_kalman_gated_updates", d.load_kalman_gated_updates);
  f("can_reopen_attempts", d.can_reopen_attempts);
  f("can_discarded_at_start", d.can_discarded_at_start);
  f("can_kernel_drops_at_start", d.can_kernel_drops_at_start);
  f("left_fault_age_s", d.left_fault_age_s);
  f("right_fault_age_s", d.right_fault_age_s);
  f("left_temp_age_s", d.left_temp_age_s);
  f("right_temp_age_s", d.right_temp_age_s);
  f("left_battery_v", d.left_battery_v);
  f("right_battery_v", d.right_battery_v);
  f("left_battery_age_s", d.left_battery_age_s);
  f("right_battery_age_s", d.right_battery_age_s);
  f("gap_estimate_rad", d.gap_estimate_rad);
  f("gap_method", d.gap_method);
  f("gap_measurements", d.gap_measurements);
  f("gap_routine", d.gap_routine);
  f("gap_routine_s", d.gap_routine_s);
  f("record_dropped", d.record_dropped);
  f("mcap_lost", d.mcap_lost);
}

template <typename F>
void for_each_field(const balancer_msg_dds__Event_& e, F&& f) {
  f("stamp_ns", e.stamp_ns);
  f("sequence_number", e.sequence_number);
  f("kind", e.kind);
  f("value", e.value);
  f("measure", e.measure);
  f("text", std::string(e.text));
}

}  // namespace balancer::echo
