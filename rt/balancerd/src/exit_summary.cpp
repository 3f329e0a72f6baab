#include "exit_summary.hpp"

#include <cmath>

namespace balancer {
namespace {

nlohmann::json percentiles(const LatencyHistogram& h) {
  return {{"p50", h.percentile_us(0.5)},
          {"p99", h.percentile_us(0.99)},
          {"p999", h.percentile_us(0.999)},
          {"max", h.max_us()},
          {"samples", h.count()}};
}

// The loop's own counts, its timing and its estimate.
void add_loop(nlohmann::json& j, const FinishedRun& r) {
  const LoopStats& s = r.loop.stats();
  const double elapsed = r.timing.elapsed_s;
  j["clock"] = r.config.rt.clock;
  j["wall_s"] = r.wall_s;
  j["cycles"] = s.cycles;
  j["rate_hz"] = elapsed > 0 ? s.cycles / elapsed : 0.0;
  j["overruns"] = r.timing.overruns;
  j["latency_us"] = percentiles(r.timing.wake);
  j["compute_us"] = percentiles(r.timing.compute);
  j["sensor_to_command_us"] = percentiles(s.sensor_to_command);
  j["bus_load"] = {{r.config.devices.can_interface, r.bus.load().load(elapsed)}};
  j["fell"] = r.loop.fell();
  j["tilt_p2p_rad"] = s.tilt_seen ? s.tilt_max_rad - s.tilt_min_rad : 0.0;
  j["state"] = to_string(r.loop.state());
  j["balancing_cycles"] = s.balancing_cycles;
  j["stale_cycles"] = s.stale_cycles;
  j["resumes"] = s.resumes;
  j["unknown_frames"] = s.unknown_frames;
  j["send_failures"] = s.send_failures;
  j["log_dropped"] = s.log_dropped;
  j["commands_applied"] = s.commands_applied;
  j["non_finite"] = s.non_finite;
  j["kalman_gated_updates"] = r.loop.estimator().gated_updates();
  j["load_kalman_gated_updates"] = r.loop.estimator().load_gated_updates();
  const GapEstimate& gap = r.loop.gap_estimate();
  j["gap"] = {
      {"gap_rad", std::isfinite(gap.gap_rad) ? nlohmann::json(gap.gap_rad) : nlohmann::json()},
      {"method", to_string(gap.method)},
      {"routine_s", gap.dither_s}};
  j["fault_causes"] = nlohmann::json::array();
  for (const FaultCauseName& n : fault_cause_names()) {
    if ((s.fault_causes & n.bit) != 0) j["fault_causes"].push_back(n.id);
  }
  j["started_disarmed_after_abnormal_exit"] = r.started_disarmed;
  j["controller"] = to_string(r.loop.active_controller());
}

// --record and --record-mcap.
void add_recordings(nlohmann::json& j, const FinishedRun& r) {
  if (r.recorder != nullptr) {
    j["record"] = {{"file", r.config.rt.record},
                   {"frames", r.record_writer->frames()},
                   {"entries_lost", r.recorder->dropped()},
                   {"write_failed", r.record_writer->write_failed()}};
  }
  if (r.mcap != nullptr) {
    nlohmann::json topics;
    for (const auto& t : r.mcap->recorder().topics()) {
      topics[t.name] = {{"written", t.written},
                        {"unwritten", t.unwritten},
                        {"lost", t.lost},
                        {"out_of_order", t.out_of_order},
                        {"first_sequence", t.first_sequence},
                        {"last_sequence", t.last_sequence}};
    }
    j["mcap"] = {{"file", r.mcap_file}, {"topics", topics}, {"error", r.mcap->error()}};
  }
}

// The lockstep's SYNCs and the DDS publisher's counts.
void add_lockstep_and_telemetry(nlohmann::json& j, const FinishedRun& r) {
  if (r.sim_bus != nullptr) {
    const SimTimeBus::Counters& lc = r.sim_bus->sync_counters();
    j["lockstep"] = {{"syncs", lc.syncs},
                     {"repeated_syncs", lc.repeated_syncs},
                     {"periods_skipped", lc.periods_skipped},
                     {"frames_overflowed", lc.frames_overflowed},
                     {"last_period", r.sim_bus->period()},
                     {"telemetry_waits", r.telemetry_waits}};
  }
  if (r.publisher != nullptr) {
    const PublisherCounters pc = r.publisher->counters();
    j["telemetry"] = {{"state_written", pc.state_written},
                      {"state_dropped", pc.state_dropped},
                      {"diagnostics_written", pc.diagnostics_written},
                      {"events_written", pc.events_written},
                      {"write_failures", pc.write_failures},
                      {"commands_received", pc.commands_received},
                      {"commands_rejected", pc.commands_rejected},
                      {"dds_security", r.config.telemetry.dds_security}};
  }
}

nlohmann::json motor(const MotorStatus& m) {
  return {{"status_frames", m.status_frames},
          {"rejected_frames", m.rejected_frames},
          {"fault_code", m.fault_code},
          {"fet_temp_C", m.fet_temp_C},
          {"input_V", m.input_V}};
}

// The devices: the bus, the encoder, the IMU, both motors.
void add_devices(nlohmann::json& j, const FinishedRun& r) {
  const CanCounters& bc = r.bus.counters();
  j["can"] = {{"rx_frames", bc.rx_frames},
              {"tx_frames", bc.tx_frames},
              {"kernel_drops", bc.kernel_drops},
              {"discarded_at_start", bc.discarded_at_start},
              {"kernel_drops_at_start", bc.kernel_drops_at_start},
              {"tx_enobufs", bc.tx_enobufs},
              {"tx_eagain", bc.tx_eagain},
              {"tx_errors", bc.tx_errors},
              {"link_downs", bc.link_downs},
              {"reopen_attempts", bc.reopen_attempts},
              {"reopens", bc.reopens},
              {"error_frames", r.bus.errors().error_frames},
              {"level", to_string(r.bus.errors().level)}};
  const auto& ec = r.encoder.counters();
  j["encoder"] = {{"reads", ec.reads},
                  {"transfer_failures", ec.transfer_failures},
                  {"parity_errors", ec.parity_errors},
                  {"error_flags", ec.error_flags},
                  {"stuck_replies", ec.stuck_replies}};
  j["imu"] = {{"rate_frames", r.imu.counters().rate_frames},
              {"accel_frames", r.imu.counters().accel_frames},
              {"rejected", r.imu.counters().rejected}};
  j["motors"] = {{"left", motor(r.left.status())},
                 {"right", motor(r.right.status())},
                 {"fault_requests", r.loop.stats().fault_requests}};
}

}  // namespace

nlohmann::json exit_summary(const FinishedRun& r) {
  nlohmann::json j;
  add_loop(j, r);
  add_recordings(j, r);
  add_lockstep_and_telemetry(j, r);
  add_devices(j, r);
  return j;
}

}  // namespace balancer
