#include "balancer/rt/telemetry/mcap_recorder.hpp"

#include <chrono>
#include <cstring>

#include "balancer/dds/msg_definitions.hpp"

namespace balancer::dds {
namespace {

std::uint64_t realtime_ns() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

// The reader's QoS for a recorder: reliable and keep-all, so nothing is overwritten on its side;
// transient-local for diagnostics and events, so that it also gets the last ones published
// before it subscribed (the writers keep them so: kDiagnosticsQos, kEventsQos).
constexpr Qos kLatchedRecorderQos{true, true, 0};

}  // namespace

McapRecorder::McapRecorder(const Participant& p, const std::string& path, std::string_view library,
                           const Options& options)
    : participant_(p),
      mcap_(path, "ros2", library, options.chunk_bytes),
      state_numbered_from_(options.state_numbered_from),
      streams_{
          Stream{&balancer_msg_dds__State__desc, kStateTopic, options.state_qos, {}, 0},
          Stream{
              &balancer_msg_dds__Diagnostics__desc, kDiagnosticsTopic, kLatchedRecorderQos, {}, 0},
          Stream{&balancer_msg_dds__Event__desc, kEventsTopic, kLatchedRecorderQos, {}, 0}} {
  constexpr std::array<std::string_view, 3> kSchemas{
      "balancer/msg/State", "balancer/msg/Diagnostics", "balancer/msg/Event"};
  constexpr std::array<std::string_view, 3> kDefinitions{
      msg_definition::kState, msg_definition::kDiagnostics, msg_definition::kEvent};
  for (std::size_t i = 0; i < streams_.size(); ++i) {
    Stream& s = streams_[i];
    // The ROS 2 name of the topic: the DDS name without its "rt" prefix (ROS 2's mapping).
    topics_[i].name = std::string(s.dds_topic).substr(2);
    topics_[i].best_effort = !s.qos.reliable;
    const std::uint16_t schema = mcap_.add_schema(kSchemas[i], "ros2msg", kDefinitions[i]);
    // The ROS 2 profile asks for offered_qos_profiles (rosbag2 writes the writer's QoS there as
    // YAML); a recorder off DDS does not know it, and no reader we know of uses it.
    s.channel = mcap_.add_channel(schema, topics_[i].name, "cdr", {{"offered_qos_profiles", ""}});
    s.reader.emplace(p, s.type, s.dds_topic, s.qos);
  }
}

void McapRecorder::note_sequence(Topic& t, const CdrSample& s) {
  // stamp_ns (int64) then sequence_number (uint64) open State, Diagnostics and Event: in plain
  // little-endian CDR (encapsulation 00 01) the body starts after the 4-byte header, 8-aligned.
  std::uint64_t seq = 0;
  if (s.bytes.size() < 20 || s.bytes[0] != 0x00 || s.bytes[1] != 0x01) return;
  std::memcpy(&seq, s.bytes.data() + 12, sizeof seq);  // little-endian host (x86-64, aarch64)
  if (t.taken == 1) {
    t.first_sequence = t.last_sequence = seq;
    if (&t == &topics_[0] && state_numbered_from_ && seq > *state_numbered_from_)
      t.lost += seq - *state_numbered_from_;  // the first ones were missed too
  } else if (seq <= t.last_sequence) {
    ++t.out_of_order;
  } else {
    t.lost += seq - t.last_sequence - 1;
    t.last_sequence = seq;
  }
}

std::size_t McapRecorder::poll() {
  if (finished_) return 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < streams_.size(); ++i) {
    Stream& s = streams_[i];
    Topic& t = topics_[i];
    taken_.clear();
    while (s.reader->take(taken_) > 0 && taken_.size() < 4096) {
    }
    if (taken_.empty() && t.taken == 0 && !t.best_effort && s.reader->offered_less()) {
      // A reliable reader does not match a best-effort writer (balancerd on the wall clock
      // publishes its state so; only the state is best effort): record what it offers instead.
      s.reader.emplace(participant_, s.type, s.dds_topic, kStateQos);
      t.best_effort = true;
    }
    // Log times never go back in the file, also when the realtime clock is stepped back.
    const std::uint64_t now = last_log_ns_ = std::max(last_log_ns_, realtime_ns());
    for (const CdrSample& sample : taken_) {
      ++t.taken;
      ++n;
      note_sequence(t, sample);
      if (!error_.empty()) {  // the file ended at a write error: what comes after is counted
        ++t.unwritten;
        continue;
      }
      const auto publish = sample.source_time_ns > 0
                               ? static_cast<std::uint64_t>(sample.source_time_ns)
                               : now;  // the spec: "if not available, the log time"
      ++t.written;  // in the open chunk: moved to unwritten if that chunk fails to go out
      try {
        mcap_.write(s.channel, static_cast<std::uint32_t>(t.taken), now, publish, sample.bytes);
      } catch (const std::exception& e) {
        failed(e);
      }
    }
  }
  return n;
}

void McapRecorder::failed(const std::exception& e) noexcept {
  error_ = e.what();
  for (std::size_t i = 0; i < streams_.size(); ++i) {
    const std::uint64_t pending = mcap_.pending(streams_[i].channel);
    topics_[i].written -= pending;
    topics_[i].unwritten += pending;
  }
}

void McapRecorder::flush() noexcept {
  if (!error_.empty() || finished_) return;
  try {
    mcap_.close_chunk();
  } catch (const std::exception& e) {
    failed(e);
  }
}

void McapRecorder::finish() {
  while (!finished_ && poll() > 0) {  // a keep-all reader may hold more than one poll takes
  }
  close();
}

void McapRecorder::close() noexcept {
  if (finished_) return;
  finished_ = true;
  if (!error_.empty()) return;
  try {
    mcap_.finish();
  } catch (const std::exception& e) {
    failed(e);
  }
}

}  // namespace balancer::dds
