#include "balancer/rt/loop/telemetry_samples.hpp"

#include <algorithm>

namespace balancer {
namespace {

// Percentiles since start; cheap: the walk stops at the percentile.
void fill_timing(DiagnosticsSample& g, const CyclicStats& timing) noexcept {
  g.overruns = timing.overruns;
  g.latency_p50_us = timing.wake.percentile_us(0.5);
  g.latency_p99_us = timing.wake.percentile_us(0.99);
  g.latency_max_us = timing.wake.max_us();
  g.compute_p50_us = timing.compute.percentile_us(0.5);
  g.compute_p99_us = timing.compute.percentile_us(0.99);
  g.compute_max_us = timing.compute.max_us();
}

void fill_bus(DiagnosticsSample& g, const CanBus& bus) noexcept {
  const CanCounters& cc = bus.counters();
  g.can_rx_frames = cc.rx_frames;
  g.can_tx_frames = cc.tx_frames;
  g.can_kernel_drops = cc.kernel_drops;
  g.can_tx_enobufs = cc.tx_enobufs;
  g.can_error_frames = bus.errors().error_frames;
  g.can_error_level = static_cast<std::uint8_t>(bus.errors().level);
  g.can_rx_errors = cc.rx_errors;
  g.can_rx_short = cc.rx_short;
  g.can_tx_eagain = cc.tx_eagain;
  g.can_tx_errors = cc.tx_errors;
  g.can_link_downs = cc.link_downs;
  g.can_reopens = cc.reopens;
  g.can_reopen_attempts = cc.reopen_attempts;
  g.can_discarded_at_start = cc.discarded_at_start;
  g.can_kernel_drops_at_start = cc.kernel_drops_at_start;
}

// Ages on the bus's clock; -1: nothing received yet.
void fill_devices(DiagnosticsSample& g, const SampleSources& s, std::int64_t bus_ns) noexcept {
  const auto age = [bus_ns](std::int64_t t_ns) {
    return t_ns == 0 ? -1.0 : (bus_ns - t_ns) * 1e-9;
  };
  const LoopDevices& d = s.devices;
  const MotorStatus& left = d.left.status();
  const MotorStatus& right = d.right.status();
  g.imu_age_s = age(d.imu.rate_time_ns());
  g.left_status_age_s = age(left.last_status_ns);
  g.right_status_age_s = age(right.last_status_ns);
  g.encoder_failures = static_cast<std::uint32_t>(s.health.encoder_failures());
  const As5047pEncoder::Counters& ec = d.encoder.counters();
  g.encoder_parity_errors = ec.parity_errors;
  g.encoder_transfer_failures = ec.transfer_failures;
  g.encoder_error_flags = ec.error_flags;
  g.encoder_stuck_replies = ec.stuck_replies;
  g.imu_rejected_frames = d.imu.counters().rejected;
  g.motor_rejected_frames = left.rejected_frames + right.rejected_frames;
  g.left_fault_code = left.fault_code;
  g.right_fault_code = right.fault_code;
  g.left_fet_temp_c = left.fet_temp_C;
  g.right_fet_temp_c = right.fet_temp_C;
  g.left_fault_age_s = age(left.last_fault_ns);
  g.right_fault_age_s = age(right.last_fault_ns);
  g.left_temp_age_s = age(left.last_temp_ns);
  g.right_temp_age_s = age(right.last_temp_ns);
  g.left_battery_v = left.input_V;
  g.right_battery_v = right.input_V;
  g.left_battery_age_s = age(left.last_input_V_ns);
  g.right_battery_age_s = age(right.last_input_V_ns);
}

void fill_loop(DiagnosticsSample& g, const SampleSources& s) noexcept {
  g.loop_state = static_cast<std::uint8_t>(s.state);
  g.cycles = s.stats.cycles;
  g.log_records_dropped = s.stats.log_dropped;
  g.record_dropped = s.record_dropped;
  g.unknown_frames = s.stats.unknown_frames;
  g.send_failures = s.stats.send_failures;
  g.non_finite_cycles = s.stats.non_finite;
  g.fault_requests = s.stats.fault_requests;
  g.fault_causes = s.stats.fault_causes;
  g.kalman_gated_updates = s.estimator.gated_updates();
  g.load_kalman_gated_updates = s.estimator.load_gated_updates();
  const GapEstimate& gap = s.gap.result();
  g.gap_estimate_rad = gap.gap_rad;
  g.gap_method = static_cast<std::uint8_t>(gap.method);
  g.gap_measurements = static_cast<std::uint32_t>(gap.plateau_jumps + gap.rebounds);
  g.gap_routine = static_cast<std::uint8_t>(s.gap.state());
  g.gap_routine_s = s.gap.dither_s();
}

}  // namespace

StateSample TelemetrySamples::state(const SampleSources& s, CycleTime t) noexcept {
  StateSample out = state_sample(s.estimate, s.health.motor_angle_rad(), s.motors.output());
  out.stamp_ns = t.loop_ns;
  out.sequence = state_sequence_++;
  out.controller = static_cast<std::uint8_t>(s.controller);
  out.loop_state = static_cast<std::uint8_t>(s.state);
  const std::array<double, 2> duty = s.motors.signed_duty();
  out.duty_left = duty[0];
  out.duty_right = duty[1];
  out.current_left_A = s.devices.left.status().current_A;
  out.current_right_A = s.devices.right.status().current_A;
  // The lower of the two drivers' readings.
  out.battery_V = std::min(s.devices.left.status().input_V, s.devices.right.status().input_V);
  return out;
}

DiagnosticsSample TelemetrySamples::diagnostics(const SampleSources& s, CycleTime t) noexcept {
  DiagnosticsSample g;
  g.stamp_ns = t.loop_ns;
  g.sequence = diagnostics_sequence_++;
  const double elapsed = (t.loop_ns - first_cycle_ns_) * 1e-9;
  g.rate_hz = elapsed > 0.0 ? (s.stats.cycles - 1) / elapsed : 0.0;
  if (s.timing != nullptr) fill_timing(g, *s.timing);
  fill_bus(g, s.devices.bus);
  const std::uint64_t bits = s.devices.bus.load().bits();
  const double window = (t.loop_ns - last_diagnostics_ns_) * 1e-9;
  g.bus_load =
      window > 0.0 ? (bits - last_bus_bits_) / (s.devices.bus.load().bitrate_bps() * window) : 0.0;
  last_bus_bits_ = bits;
  last_diagnostics_ns_ = t.loop_ns;
  fill_devices(g, s, t.bus_ns);
  fill_loop(g, s);
  return g;
}

}  // namespace balancer
