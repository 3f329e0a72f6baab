#pragma once
// The two files of a recording (balancerd --record FILE). FILE is in can-utils' log format, one
// line per frame received or sent, "(seconds.microseconds) iface id#data", stamped on the bus's
// clock (CLOCK_MONOTONIC, or the simulated time of a lockstep run): candump -l writes it and
// canplayer reads it. Its companion, FILE + ".companion", holds what that format cannot: a header
// with the configuration in force, then one line per RecordEntry with nanosecond stamps, the
// loop's entry points, SPI replies, commands applied and the bus's state after each call.

#include <cstdint>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

#include "balancer/rt/recording/recording.hpp"

namespace balancer {

inline constexpr std::string_view kCompanionSuffix = ".companion";
inline constexpr std::string_view kRecordingMagic = "balancer-recording 1";

struct RecordingHeader {
  std::string clock = "wall";  ///< rt.clock of the run: wall | simulation
  std::string interface;       ///< the CAN interface, as FILE names it
  std::string controller;      ///< the controller in force at the start (rt.controller)
  bool commands = false;       ///< telemetry.commands.enabled, as the run had it
  std::string config_yaml;     ///< the robot's files merged, as balancerd read them
  /// The build that recorded (compiler, architecture): a replay is bit for bit only by the same
  /// floating-point code (no other libm, no fused multiply-add where the recorder had none).
  std::string build = this_build();
  [[nodiscard]] static std::string this_build();
};

/// One line of FILE: "(1.000001) can0 0000000A#0102" (extended ids with 8 digits, standard ones
/// with 3, R for a remote frame).
[[nodiscard]] std::string can_log_line(const can_frame& f, std::int64_t t_ns,
                                       std::string_view iface);
/// The frame part of that line alone: "0000000A#0102".
[[nodiscard]] std::string can_frame_text(const can_frame& f);
/// One line of the companion (no newline).
[[nodiscard]] std::string companion_line(const RecordEntry& e);
/// The companion's header lines, the configuration last (its length, then its text).
void write_companion_header(std::ostream& out, const RecordingHeader& h);

struct Recording {
  std::string companion;  ///< its path, for messages
  RecordingHeader header;
  std::vector<RecordEntry> entries;
  /// Entries the recorder lost to a full ring or a failed write (a "lost" or "end" line): the
  /// entries after the first loss are not a complete account, and replay compares up to it.
  std::uint64_t lost = 0;
  std::size_t complete_entries = 0;  ///< entries before the first loss (all, without one)
  /// The writer's "end" line was there: the recording was finished, not cut off (a crash, a
  /// kill, a full disk). Without it the last entry point may be incomplete.
  bool ended = false;
};
/// Set-up: reads FILE's companion (the name FILE + kCompanionSuffix, or the companion itself).
/// Throws std::runtime_error naming the file, the line and what is wrong with it.
[[nodiscard]] Recording read_recording(const std::string& path);

}  // namespace balancer
