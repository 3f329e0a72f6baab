#include "balancer/rt/telemetry/telemetry_publisher.hpp"

#include "balancer/rt/loop/telemetry_fields.hpp"
#include "balancer/rt/realtime/cyclic.hpp"

#include <spdlog/spdlog.h>

#include <pthread.h>
#include <sched.h>

#include <chrono>
#include <cstring>
#include <stdexcept>
#include <string_view>
#include <type_traits>

namespace balancer {
namespace {

dds::Participant open_participant(const TelemetryConfig& c) {
  if (!c.cyclone_config.empty()) dds::use_config_file(c.cyclone_config);
  dds::use_write_batching();  // the samples of one drain leave in one packet
  if (c.dds_security) return dds::Participant(c.domain_id, dds::Security::from_enclave(c.enclave));
  return dds::Participant(c.domain_id);
}

// One field of a sample into its DDS twin, as it is: the table's type must be what idlc made of
// the IDL type the table's type was written as (dds_idl/src/dds_topics.cpp).
template <typename Wire, typename Sample>
void copy_field(Wire& to, const Sample& from) noexcept {
  static_assert(std::is_same_v<Wire, Sample>, "a field type that does not come back from the IDL");
  to = from;
}

#define BALANCER_COPY_FIELD(type, member, wire, doc) copy_field(d.wire, s.member);

balancer_msg_dds__State_ to_dds(const StateSample& s) noexcept {
  balancer_msg_dds__State_ d{};
  BALANCER_STATE_FIELDS(BALANCER_COPY_FIELD)
  return d;
}

balancer_msg_dds__Diagnostics_ to_dds(const DiagnosticsSample& s) noexcept {
  balancer_msg_dds__Diagnostics_ d{};
  BALANCER_DIAGNOSTICS_FIELDS(BALANCER_COPY_FIELD)
  return d;
}

#undef BALANCER_COPY_FIELD

// The diagnostics fields that are the publisher's own counts (the loop leaves them zero).
void add_publisher_counts(DiagnosticsSample& g, std::uint64_t state_dropped,
                          const PublisherCounters& pc) noexcept {
  g.state_samples_dropped = state_dropped;
  g.commands_rejected = pc.commands_rejected;
  g.dds_write_failures = pc.write_failures;
  g.mcap_lost = pc.mcap_lost;
}

}  // namespace

CommandCheck check_command(const balancer_msg_dds__Command_& c) {
  CommandCheck r;
  const char* end = static_cast<const char*>(std::memchr(c.controller, '\0', sizeof c.controller));
  const std::string_view name =
      end ? std::string_view(c.controller, static_cast<std::size_t>(end - c.controller))
          : std::string_view();
  switch (c.command) {
    case 2:  // e-stop: honoured whatever else the sample says
      r.accepted = true;
      r.command.kind = CommandKind::kEstop;
      if (!end || !name.empty()) r.note = "controller field ignored with estop";
      return r;
    case 0:
    case 1:
    case 4: {
      const char* what = c.command == 0 ? "arm" : c.command == 1 ? "disarm" : "identify gap";
      if (!end || !name.empty()) {
        r.note = std::string(what) + " takes no controller name";
        return r;
      }
      r.accepted = true;
      r.command.kind = c.command == 0   ? CommandKind::kArm
                       : c.command == 1 ? CommandKind::kDisarm
                                        : CommandKind::kIdentifyGap;
      return r;
    }
    case 3:
      if (!end) {
        r.note = "controller name is not terminated";
        return r;
      }
      try {
        r.command.controller = parse_controller(name);
      } catch (const std::invalid_argument& e) {
        r.note = e.what();
        return r;
      }
      r.accepted = true;
      r.command.kind = CommandKind::kSelectController;
      return r;
    default:
      r.note = "unknown command " + std::to_string(c.command) +
               " (0 arm, 1 disarm, 2 estop, 3 select controller, 4 identify gap)";
      return r;
  }
}

TelemetryPublisher::TelemetryPublisher(Telemetry& t, const TelemetryConfig& c, spdlog::logger& log,
                                       bool lossless_state)
    : t_(t),
      c_(c),
      log_(log),
      lossless_state_(lossless_state),
      participant_(open_participant(c)),
      state_(participant_, &balancer_msg_dds__State__desc, dds::kStateTopic,
             lossless_state ? dds::kStateLosslessQos : dds::kStateQos),
      diagnostics_(participant_, &balancer_msg_dds__Diagnostics__desc, dds::kDiagnosticsTopic,
                   dds::kDiagnosticsQos),
      events_(participant_, &balancer_msg_dds__Event__desc, dds::kEventsTopic, dds::kEventsQos) {
  if (c.commands_enabled) {
    commands_ = std::make_unique<dds::Reader<balancer_msg_dds__Command_>>(
        participant_, &balancer_msg_dds__Command__desc, dds::kCommandTopic, dds::kCommandQos);
  }
  log_.info("DDS domain {} ({}, {}): publishing {}, {}, {}; commands {}", c.domain_id,
            c.cyclone_config.empty() ? "CYCLONEDDS_URI" : c.cyclone_config,
            c.dds_security ? "DDS Security, identity " + c.enclave : std::string("no security"),
            dds::kStateTopic, dds::kDiagnosticsTopic, dds::kEventsTopic,
            c.commands_enabled ? std::string("on ") + dds::kCommandTopic : std::string("off"));
  if (c.commands_enabled && !c.dds_security) {
    log_.warn(
        "commands without DDS Security (telemetry.security: plain): any program on the DDS "
        "network can arm, disarm and switch this robot; set telemetry.security: dds with "
        "an enclave (docs/security.md)");
  }
  event_now(LoopEvent::kStarted, t.state_decimation, "");
  thread_ = std::thread([this] { run(); });
  pthread_setname_np(thread_.native_handle(), "balancerd-dds");
  if (c.publisher_priority > 0) {
    sched_param sp{};
    sp.sched_priority = c.publisher_priority;
    if (const int rc = pthread_setschedparam(thread_.native_handle(), SCHED_FIFO, &sp); rc != 0) {
      stop();
      throw std::runtime_error("telemetry.publisher_priority " +
                               std::to_string(c.publisher_priority) + ": SCHED_FIFO refused (" +
                               std::strerror(rc) +
                               "); needs CAP_SYS_NICE or LimitRTPRIO, or set it to 0");
    }
  }
}

TelemetryPublisher::~TelemetryPublisher() {
  stop();
}

void TelemetryPublisher::stop() noexcept {
  if (!running_.exchange(false)) return;
  thread_.join();
  while (drain()) {
  }
  event_now(LoopEvent::kStopping, 0, "");
}

PublisherCounters TelemetryPublisher::counters() const {
  const std::lock_guard lock(counters_mutex_);
  return counters_;
}

void TelemetryPublisher::set_mcap_lost(std::uint64_t n) noexcept {
  const std::lock_guard lock(counters_mutex_);
  counters_.mcap_lost = n;
}

void TelemetryPublisher::run() noexcept {
  while (running_.load(std::memory_order_relaxed)) {
    // Commands between every bounded batch of state: a backlog of telemetry never holds an
    // e-stop back.
    const bool more = drain();
    take_commands();
    if (!more) std::this_thread::sleep_for(std::chrono::milliseconds(2));  // ~2 samples a packet
  }
}

bool TelemetryPublisher::drain() noexcept {
  constexpr int kBatch = 256;
  PublisherCounters n;
  StateSample s;
  int taken = 0;
  while (taken < kBatch && t_.state.pop(s)) {
    ++taken;
    const balancer_msg_dds__State_ d = to_dds(s);
    // Lossless (lockstep): a reader that does not keep up holds this writer; the wait is tried
    // again until the sample is out, or the publisher stops.
    const bool ok = lossless_state_ ? state_.write_waiting(d, [this] { return running_.load(); })
                                    : state_.write(d);
    ++(ok ? n.state_written : n.write_failures);
  }
  if (n.state_written > 0) state_.flush();
  DiagnosticsSample g;
  while (t_.diagnostics.pop(g)) {
    add_publisher_counts(g, t_.state.dropped(), counters());
    ++(diagnostics_.write(to_dds(g)) ? n.diagnostics_written : n.write_failures);
  }
  if (n.diagnostics_written > 0) diagnostics_.flush();
  const std::lock_guard lock(counters_mutex_);
  counters_.state_written += n.state_written;
  counters_.diagnostics_written += n.diagnostics_written;
  counters_.write_failures += n.write_failures;
  counters_.state_dropped = t_.state.dropped();
  return taken == kBatch;
}

void TelemetryPublisher::take_commands() noexcept {
  if (!commands_) return;
  balancer_msg_dds__Command_ in[8];
  const std::size_t n = commands_->take(std::span(in));
  for (std::size_t i = 0; i < n; ++i) {
    const CommandCheck check = check_command(in[i]);
    bool rejected = !check.accepted;
    const auto seq = static_cast<std::int64_t>(in[i].sequence_number);
    if (check.accepted && check.command.kind == CommandKind::kEstop) {
      t_.estop.store(true, std::memory_order_release);  // cannot be lost to a full queue
      if (!check.note.empty()) log_.warn("command {}: e-stop honoured; {}", seq, check.note);
    } else if (check.accepted && !t_.commands.push(check.command)) {
      rejected = true;
      event_now(LoopEvent::kCommandQueueFull, seq, "");
    } else if (!check.accepted) {
      event_now(LoopEvent::kCommandRejected, seq,
                "command " + std::to_string(seq) + " rejected: " + check.note);
    }
    const std::lock_guard lock(counters_mutex_);
    ++counters_.commands_received;
    if (rejected) ++counters_.commands_rejected;
  }
}

void TelemetryPublisher::event_now(LoopEvent kind, std::int64_t value,
                                   const std::string& text) noexcept {
  try {
    const std::int64_t now = t_.simulated_clock ? t_.loop_time_ns.load(std::memory_order_relaxed)
                                                : clock_ns(CLOCK_MONOTONIC);
    LogRecord r{now, kind, value, 0.0};
    EventText e = describe(r);
    if (!text.empty()) e.text = text;
    if (e.warning) {
      log_.warn("{}", e.text);
    } else {
      log_.info("{}", e.text);
    }
    publish_event(r, e);
  } catch (...) {  // formatting or logging failed: the event is lost, the process goes on
  }
}

void TelemetryPublisher::publish_event(const LogRecord& r, const EventText& e) noexcept {
  balancer_msg_dds__Event_ d{};
  d.stamp_ns = r.time_ns;
  d.kind = static_cast<std::uint8_t>(r.event);
  d.value = r.a;
  d.measure = r.x;
  std::strncpy(d.text, e.text.c_str(), sizeof d.text - 1);  // longer texts are cut, not lost
  const std::lock_guard write_lock(events_mutex_);          // the log thread and this one
  d.sequence_number = event_sequence_.fetch_add(1);  // numbered in the order they are written
  const bool ok = events_.write(d);
  events_.flush();
  const std::lock_guard lock(counters_mutex_);
  ++(ok ? counters_.events_written : counters_.write_failures);
}

}  // namespace balancer
