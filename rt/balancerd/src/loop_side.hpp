#pragma once
// balancerd around its loop: the telemetry beside it (the DDS publisher thread, the MCAP record
// thread), the loop with its log thread and systemd's notifier, and what the loop's thread runs.

#include <spdlog/spdlog.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "balancer/rt/balancerd/service_notifier.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/loop/robot_config.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/realtime/cyclic.hpp"
#include "balancer/rt/realtime/exit_latch.hpp"
#include "balancer/rt/telemetry/mcap_record_thread.hpp"
#include "balancer/rt/telemetry/telemetry_publisher.hpp"
#include "devices.hpp"

namespace balancer::balancerd {

/// Beside the loop: the telemetry it fills and its timing; the DDS publisher thread (which the
/// log's events go to as well) when telemetry.enabled; the MCAP record thread (--record-mcap).
/// Throws ConfigError naming the MCAP file it cannot write.
struct TelemetrySide {
  TelemetrySide(const Config& c, const std::string& record_mcap, spdlog::logger& log);
  /// At exit, after the publisher has stopped: its last publication (the stopping event) is in
  /// the file.
  void finish_mcap(const std::string& file, spdlog::logger& log);

  std::unique_ptr<CyclicStats> timing;
  std::unique_ptr<Telemetry> telemetry;
  std::unique_ptr<TelemetryPublisher> publisher;  ///< null without telemetry
  LogThread::Sink sink;
  std::optional<McapRecordThread> mcap;
};

/// --wait-for-subscriber (none for 0 s): a recorder started first then gets the whole run.
void wait_for_subscriber(const TelemetrySide& t, double wait_s, spdlog::logger& log);

/// The loop on the devices and what watches it: its log ring and the log thread (to the log, and
/// to the event topic through the publisher), its heartbeat and systemd's notifier on it.
struct LoopSide {
  LoopSide(const Config& c, Devices& d, TelemetrySide& t, spdlog::logger& log);

  std::unique_ptr<LogRing> ring;
  std::optional<LogThread> log_thread;
  std::unique_ptr<LoopHeartbeat> heartbeat;
  std::unique_ptr<ControlLoop> loop;
  std::optional<ServiceNotifier> notifier;
};

/// What the loop's thread works with.
struct LoopThreadParts {
  const Config& c;
  ControlLoop& loop;
  Devices& devices;
  TelemetrySide& telemetry;
  ExitLatch& latch;
  const std::atomic<bool>& stop;  ///< the stop signal
  std::int64_t duration_ns;       ///< --duration; 0: until the stop signal
  std::uint64_t& telemetry_waits;
  spdlog::logger& log;
};

/// The loop's thread: its real-time set-up (refused: the latch as this run found it, and the
/// exception), then the cycles on the wall clock or on simulated time until the stop signal,
/// --duration or (simulated) the simulator's end, then always the loop's stops.
void run_the_loop(const LoopThreadParts& p);

}  // namespace balancer::balancerd
