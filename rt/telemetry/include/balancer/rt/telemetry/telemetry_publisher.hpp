#pragma once
// balancerd's DDS side: a non-RT thread that drains the loop's telemetry rings into the
// rt/balancer/{state,diagnostics} writers, publishes events, and (if enabled) takes commands from
// rt/balancer/command, validates them and hands the valid ones to the RT thread.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "balancer/dds/dds.hpp"
#include "balancer/rt/loop/events.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/realtime/rt_config.hpp"

namespace spdlog {
class logger;
}

namespace balancer {

/// A received command checked field by field: what to apply, or why not.
struct CommandCheck {
  bool accepted = false;
  LoopCommand command;
  std::string note;  ///< the reason when rejected; a remark when accepted (e-stop with junk)
};
/// E-stop is accepted whatever else the sample holds; everything else must be exact.
[[nodiscard]] CommandCheck check_command(const balancer_msg_dds__Command_& c);

struct PublisherCounters {
  std::uint64_t state_written = 0;
  std::uint64_t state_dropped = 0;  ///< overwritten in the ring before the publisher got to them
  std::uint64_t diagnostics_written = 0;
  std::uint64_t events_written = 0;
  std::uint64_t write_failures = 0;  ///< samples Cyclone refused
  std::uint64_t commands_received = 0;
  std::uint64_t commands_rejected = 0;
  std::uint64_t mcap_lost = 0;  ///< set_mcap_lost: what balancerd --record-mcap's recorder missed
};

class TelemetryPublisher {
 public:
  /// Set-up: the participant on c.domain_id (Cyclone configured by c.cyclone_config, if set), the
  /// writers, the command reader if c.commands_enabled, and the thread. Throws what DDS refused.
  /// lossless_state (a lockstep run): the state writer keeps every sample for every reliable
  /// reader (dds::kStateLosslessQos); the loop waits on the ring's backlog instead of dropping.
  TelemetryPublisher(Telemetry& t, const TelemetryConfig& c, spdlog::logger& log,
                     bool lossless_state = false);
  ~TelemetryPublisher();
  TelemetryPublisher(const TelemetryPublisher&) = delete;
  TelemetryPublisher& operator=(const TelemetryPublisher&) = delete;

  /// Any non-RT thread (the log thread's sink): one Event_ sample.
  void publish_event(const LogRecord& r, const EventText& e) noexcept;
  /// Set-up: wait until rt/balancer/state has a subscriber (true) or the timeout passes, so that
  /// a recorder started first gets the run from its first cycle.
  [[nodiscard]] bool wait_for_state_subscriber(std::chrono::milliseconds timeout) const {
    return state_.wait_for_match(timeout);
  }
  /// Publishes what is left and a stopping event, then ends the thread. Idempotent.
  void stop() noexcept;
  [[nodiscard]] PublisherCounters counters() const;
  /// The MCAP recorder's thread: the samples it has missed so far (Diagnostics' mcap_lost).
  void set_mcap_lost(std::uint64_t n) noexcept;
  /// The participant, for a reader in this process (the MCAP recorder).
  [[nodiscard]] const dds::Participant& participant() const noexcept { return participant_; }

 private:
  void run() noexcept;
  bool drain() noexcept;  ///< one bounded batch; true if the state ring may hold more
  void take_commands() noexcept;
  void event_now(LoopEvent kind, std::int64_t value, const std::string& text) noexcept;

  Telemetry& t_;
  const TelemetryConfig c_;
  spdlog::logger& log_;
  const bool lossless_state_;
  dds::Participant participant_;
  dds::Writer<balancer_msg_dds__State_> state_;
  dds::Writer<balancer_msg_dds__Diagnostics_> diagnostics_;
  dds::Writer<balancer_msg_dds__Event_> events_;
  std::unique_ptr<dds::Reader<balancer_msg_dds__Command_>> commands_;
  std::atomic<std::uint64_t> event_sequence_{0};
  std::mutex events_mutex_;            // write + flush of one event stay together
  mutable std::mutex counters_mutex_;  // never taken by the RT thread
  PublisherCounters counters_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace balancer
