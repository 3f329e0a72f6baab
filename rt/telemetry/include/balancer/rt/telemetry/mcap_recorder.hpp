#pragma once
// Records balancerd's telemetry (state, diagnostics, events) off DDS into an MCAP file that
// Foxglove and PlotJuggler open with every field named (the ROS 2 profile of the MCAP spec):
// - schemas balancer/msg/State, .../Diagnostics, .../Event, encoding ros2msg, each the .msg file
//   the build writes from the field tables (balancer/dds/msg_definitions.hpp);
// - channels /balancer/state, /balancer/diagnostics, /balancer/events (the ROS 2 names of the DDS
//   topics rt/balancer/...), message encoding cdr;
// - each message's bytes as Cyclone took them off the wire (dds_takecdr), log time the
//   recorder's CLOCK_REALTIME when it took them, publish time the writer's source timestamp.
// Samples lost on the way are counted per topic from the sequence numbers.
// Non-RT: a tool's or a helper thread's.

#include <array>
#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "balancer/dds/dds.hpp"
#include "balancer/rt/recording/mcap_writer.hpp"

namespace balancer::dds {

class McapRecorder {
 public:
  struct Topic {
    std::string name;         ///< the MCAP channel's topic, e.g. /balancer/state
    std::uint64_t taken = 0;  ///< off DDS
    /// Into the file (those of the open chunk, until a failed write moves them to unwritten).
    std::uint64_t written = 0;
    std::uint64_t unwritten = 0;  ///< taken but kept out of the file by a write error
    /// Gaps in the sequence numbers: missed on the way, or never published (a publisher's own
    /// drops leave gaps too: balancerd's state_samples_dropped and dds_write_failures).
    std::uint64_t lost = 0;
    std::uint64_t out_of_order = 0;
    std::uint64_t first_sequence = 0, last_sequence = 0;
    bool best_effort = false;  ///< read best effort (asked so, or all the writer offered)
  };

  struct Options {
    std::size_t chunk_bytes = 1 << 20;  ///< a chunk closes by itself past this
    /// The state reader's QoS: by default reliable and keep-all, which falls back to best
    /// effort when the writer offers only that (the first samples are then missed); a recorder
    /// that knows the writer's QoS gives a matching one.
    Qos state_qos = kStateRecorderQos;
    /// The state's first sequence number, when the recorder subscribed before the first
    /// publication (balancerd's own: its loop numbers from 0): states missed before the first
    /// one taken are counted too. Unset: counting starts at the first one taken.
    std::optional<std::uint64_t> state_numbered_from = std::nullopt;
  };
  /// Subscribes to the three topics on `p` and creates `path` (throws naming what failed).
  /// `library` goes into the MCAP header (the program that wrote the file).
  McapRecorder(const Participant& p, const std::string& path, std::string_view library,
               const Options& options);
  McapRecorder(const Participant& p, const std::string& path, std::string_view library)
      : McapRecorder(p, path, library, Options{}) {}

  /// Takes what the readers hold (up to 4096 a topic) and writes it; returns how many it took.
  /// Non-blocking. A write error ends the file (error()); what is taken after it is counted.
  std::size_t poll();
  /// Puts what was written on disk (a chunk and its indexes).
  void flush() noexcept;
  /// Takes all that is left, then close(). Afterwards poll() and flush() do nothing.
  void finish();
  /// Writes the summary and closes the file without taking more (after a DDS error).
  void close() noexcept;
  /// The write error that ended the file early, or "".
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

  [[nodiscard]] const std::array<Topic, 3>& topics() const noexcept { return topics_; }
  [[nodiscard]] const std::string& path() const noexcept { return mcap_.path(); }

 private:
  struct Stream {
    const dds_topic_descriptor_t* type;
    const char* dds_topic;
    Qos qos;
    std::optional<CdrReader> reader;
    std::uint16_t channel = 0;
  };
  void note_sequence(Topic& t, const CdrSample& s);
  void failed(const std::exception& e) noexcept;

  const Participant& participant_;
  mcap::McapWriter mcap_;
  std::optional<std::uint64_t> state_numbered_from_;
  std::array<Stream, 3> streams_;
  std::array<Topic, 3> topics_;
  std::vector<CdrSample> taken_;
  std::string error_;
  std::uint64_t last_log_ns_ = 0;
  bool finished_ = false;
};

}  // namespace balancer::dds
