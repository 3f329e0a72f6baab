#include "loop_side.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <stdexcept>

#include "balancer/config/config.hpp"
#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/lockstep_protocol/sync_frame.hpp"
#include "balancer/rt/lockstep/lockstep.hpp"
#include "balancer/rt/realtime/realtime_setup.hpp"

namespace balancer::balancerd {
namespace {

// One cycle per SYNC frame of balancer-sim --lockstep.
void cycle_in_lockstep(const LoopThreadParts& p) {
  SimTimeBus& sim_bus = *p.devices.bus.simulated();
  const Recorder* const recorder = p.devices.recording.recorder.get();
  p.log.info("simulated time: one cycle per SYNC (id 0x{:03x}) of balancer-sim --lockstep on {}",
             sync_frame::kId, p.c.devices.can_interface);
  // Telemetry and the recording are lossless here: the loop waits while the state ring or the
  // recorder's is half full (simulated time does not pass meanwhile); the robot's loop never
  // waits: it overwrites the oldest state and counts the recording's losses.
  const bool watch_ring = p.c.telemetry.enabled;
  const Telemetry& telemetry = *p.telemetry.telemetry;
  const bool gone = run_lockstep(
      sim_bus, p.devices.bus.socket().fd(), p.duration_ns, p.stop, *p.telemetry.timing,
      p.telemetry_waits, [&](std::int64_t t) { p.loop.cycle(t); },
      [&] {
        return (!watch_ring ||
                telemetry.state.backlog() < decltype(telemetry.state)::capacity() / 2) &&
               (!recorder || recorder->backlog() < Recorder::kCapacity / 2);
      },
      [&] { return p.devices.encoder.simulator()->connected(); });
  if (gone) p.log.info("the simulator closed its encoder socket: the simulated run is over");
  p.loop.stop(sim_bus.now_ns());  // always: zero duty on the bus before exit
}

}  // namespace

TelemetrySide::TelemetrySide(const Config& c, const std::string& record_mcap, spdlog::logger& log)
    : timing(std::make_unique<CyclicStats>()), telemetry(std::make_unique<Telemetry>()) {
  const bool simulated = c.rt.clock == "simulation";
  telemetry->simulated_clock = simulated;
  telemetry->state_decimation = c.telemetry.state_decimation;
  telemetry->diagnostics_every = std::max(
      1,
      static_cast<int>(std::lround(1.0 / (c.telemetry.diagnostics_rate_hz * c.control.period_s))));
  if (c.telemetry.enabled) {
    publisher = std::make_unique<TelemetryPublisher>(*telemetry, c.telemetry, log, simulated);
    sink = [p = publisher.get()](const LogRecord& r, const EventText& e) {
      p->publish_event(r, e);
    };
  } else {
    log.info("telemetry off (telemetry.enabled: false)");
  }
  // --record-mcap: the telemetry as its subscribers get it, by a thread of its own (non-RT).
  if (record_mcap.empty()) return;
  try {
    mcap.emplace(*publisher, record_mcap, simulated);
  } catch (const std::runtime_error& e) {  // the file: a person must fix it (EX_CONFIG)
    throw ConfigError({"--record-mcap: " + std::string(e.what())});
  }
  log.info("recording the telemetry as MCAP to {}", record_mcap);
}

void TelemetrySide::finish_mcap(const std::string& file, spdlog::logger& log) {
  if (!mcap) return;
  mcap->finish();
  if (!mcap->error().empty())
    log.error("{}: the MCAP recording is cut short: {}", file, mcap->error());
  log.info("recorded {} state samples to {}", mcap->recorder().topics()[0].written, file);
}

void wait_for_subscriber(const TelemetrySide& t, double wait_s, spdlog::logger& log) {
  if (wait_s <= 0.0) return;
  log.info("waiting up to {} s for a subscriber of {}", wait_s, dds::kStateTopic);
  if (!t.publisher->wait_for_state_subscriber(
          std::chrono::milliseconds(std::llround(wait_s * 1000.0)))) {
    log.warn("no subscriber of {} after {} s: starting without", dds::kStateTopic, wait_s);
  }
}

LoopSide::LoopSide(const Config& c, Devices& d, TelemetrySide& t, spdlog::logger& log)
    : ring(std::make_unique<LogRing>()),
      log_thread(std::in_place, *ring, log, t.sink),
      heartbeat(std::make_unique<LoopHeartbeat>()),
      loop(std::make_unique<ControlLoop>(
          c, d.rig.devices(d.bus.loop(), d.encoder.encoder()), d.controllers, *ring,
          c.telemetry.enabled ? t.telemetry.get() : nullptr, t.timing.get(), heartbeat.get())) {
  if (d.recording.recorder) loop->record_to(d.recording.recorder.get());
  // systemd's notifications from a thread of their own, never the loop's: a stalled loop's
  // keep-alive stops (its cycles do not move), and the stall is still reported.
  const bool simulated = c.rt.clock == "simulation";
  notifier.emplace(*heartbeat, log, simulated ? 0 : seconds_to_ns(c.control.period_s),
                   c.rt.watchdog_progress);
}

void run_the_loop(const LoopThreadParts& p) {
  RealtimeHold held;
  try {
    held = enter_realtime(p.c.rt, "balancerd-rt",
                          [&](const std::string& s) { p.log.info("rt: {}", s); });
  } catch (...) {
    // Refused before any command: the latch is as this run found it.
    if (!p.latch.was_left()) p.latch.release();
    throw;
  }
  if (p.devices.bus.simulated() != nullptr) {
    cycle_in_lockstep(p);
    return;
  }
  run_cyclic(
      seconds_to_ns(p.c.control.period_s), p.duration_ns, p.stop, *p.telemetry.timing,
      [&](std::int64_t mono) { p.loop.cycle(mono); },
      [&](std::int64_t mono, std::int64_t missed) { p.loop.note_overrun(mono, missed); });
  p.loop.stop(clock_ns(CLOCK_MONOTONIC));  // always: zero duty on the bus before exit
}

}  // namespace balancer::balancerd
