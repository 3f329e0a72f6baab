#pragma once
// balancer-lab replay: a recording (balancerd --record, rt/recording_file.hpp) fed through the
// same ControlLoop, estimator and controllers as balancerd's. Each of the loop's entry points
// (a cycle, an overrun, the exit stop, the start disarmed) gets what it got on the robot: the
// frames each receive returned, the bus's clock and state, the encoder's SPI replies, the
// commands applied. With the recorded controller its frames must be the recorded ones, bit for
// bit; with another it shows what that one would have commanded from the same measurements
// (open loop: the robot's answer is the recorded one).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/lab/metrics.hpp"
#include "balancer/rt/loop/loop_state_machine.hpp"
#include "balancer/rt/recording/recording_file.hpp"

namespace balancer {

struct ReplayOptions {
  bool keep_frames = false;  ///< fill ReplayResult::frames (--emit)
  /// Another controller than the recorded one: it starts, and the recorded switches are not
  /// applied (every other command is).
  std::optional<ControllerKind> controller;
};

struct ReplayedFrame {
  std::int64_t t_ns = 0;  ///< the recorded send's stamp (the entry point's bus time past them)
  can_frame frame{};
  bool on_bus = true;  ///< the bus took the recorded send in its place (a refused one was not)
};

struct ReplayResult {
  ControllerKind controller = ControllerKind::kLqr;
  std::uint64_t entry_points = 0;  ///< replayed (all of them up to a loss in the recording)
  std::uint64_t cycles = 0;
  std::uint64_t recorded_frames_sent = 0;
  std::uint64_t frames_sent = 0;
  /// Entry points whose frames differ from the recorded ones in number, id, length or a byte.
  std::uint64_t mismatched_entry_points = 0;
  std::string first_mismatch;  ///< where and how ("" when none)
  /// Nothing lost and the writer's end line there: every entry point was replayed.
  bool complete = false;
  std::int64_t last_entry_point_ns = 0;  ///< the time of the last entry point replayed
  std::uint64_t spi_mismatches = 0;  ///< transfers whose words out differ from the recorded ones
  LoopState final_state = LoopState::kWaiting;
  std::uint64_t balancing_cycles = 0;
  RunMetrics metrics;  ///< from the estimate, over the cycles it balanced (compare's, less truth)
  /// Every cycle's state sample as a trace for the lab's figures: the estimate in the truth's
  /// fields (tilt, rates, wheel), the command as the applied voltage; t_s from the first cycle.
  RunResult trace;
  std::vector<ReplayedFrame> frames;  ///< with keep_frames: every frame the loop sent, in order
};

/// Set-up and replay, in one thread; the recording is held in memory (72 bytes an entry, some
/// 9000 entries a second of a run). Throws std::runtime_error for a recording whose
/// configuration does not load or that applies more commands in a cycle than the loop takes.
[[nodiscard]] ReplayResult replay(const Recording& r, const ReplayOptions& o);

}  // namespace balancer
