#pragma once
// What the loop records (balancerd --record): the kinds of entry, the fixed-size entry, and the
// ring the loop thread pushes them into (realtime: never blocks, a full ring is counted). The
// writer thread (rt/recording/record_writer.hpp) takes them out; RecordingBus and RecordingSpi
// (rt/recording/recording.hpp) push the device traffic, ControlLoop the entry points (a cycle,
// the exit stop, an overrun, the start disarmed) and the commands it applies.

#include <linux/can.h>

#include <array>
#include <atomic>
#include <cstdint>

#include "balancer/drivers/spi_device.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/realtime/spsc_ring.hpp"

namespace balancer {

enum class RecordKind : std::uint8_t {
  // Entry points of the loop: what follows, up to the next one, happened inside it.
  kCycle,          ///< ControlLoop::cycle(t_ns)
  kStop,           ///< ControlLoop::stop(t_ns): the exit stop
  kOverrun,        ///< ControlLoop::note_overrun(t_ns, n)
  kStartDisarmed,  ///< ControlLoop::disarm_after_abnormal_exit(t_ns)
  // Inside one.
  kReceived,    ///< a frame receive() returned, stamped t_ns
  kReceiveEnd,  ///< a receive() call returned n frames; link and level after it
  kSent,        ///< send(frame) at bus time t_ns returned ok; link and level after it
  kBusNow,      ///< now_ns() returned t_ns
  kSpi,         ///< a transfer of `words` words: ok, spi_tx, spi_rx
  kCommand,     ///< a DDS command applied: command, controller
  kEstop,       ///< the e-stop flag was found set
};

/// Whether `k` is one of the loop's entry points (the first four kinds).
[[nodiscard]] constexpr bool is_entry_point(RecordKind k) noexcept {
  return k == RecordKind::kCycle || k == RecordKind::kStop || k == RecordKind::kOverrun ||
         k == RecordKind::kStartDisarmed;
}

struct RecordEntry {
  RecordKind kind = RecordKind::kCycle;
  bool ok = false;
  bool link_up = true;
  std::uint8_t level = 0;       ///< CanErrorState::Level
  std::uint8_t words = 0;       ///< kSpi
  std::uint8_t command = 0;     ///< kCommand: CommandKind
  std::uint8_t controller = 0;  ///< kCommand: ControllerKind
  std::int64_t t_ns = 0;
  std::int64_t n = 0;
  can_frame frame{};
  std::array<std::uint16_t, SpiDevice::kMaxFrames> spi_tx{};
  std::array<std::uint16_t, SpiDevice::kMaxFrames> spi_rx{};
};

/// The ring between the loop thread (the only producer) and RecordWriter.
class Recorder {
 public:
  /// About 7 s at the shipped robot's rates (some 9000 entries a second; docs/recording.md).
  static constexpr std::size_t kCapacity = 1u << 16;
  /// Realtime: false when the ring is full (the entry is lost and counted).
  bool push(const RecordEntry& e) noexcept {
    if (ring_.push(e)) return true;
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  void mark(RecordKind k, std::int64_t t_ns, std::int64_t n = 0) noexcept {
    RecordEntry e;
    e.kind = k;
    e.t_ns = t_ns;
    e.n = n;
    push(e);
  }
  void command(const LoopCommand& c) noexcept {
    RecordEntry e;
    e.kind = RecordKind::kCommand;
    e.command = static_cast<std::uint8_t>(c.kind);
    e.controller = static_cast<std::uint8_t>(c.controller);
    push(e);
  }
  bool pop(RecordEntry& e) noexcept { return ring_.pop(e); }
  /// Entries queued for the writer (a lockstep run waits while half the ring is).
  [[nodiscard]] std::size_t backlog() const noexcept { return ring_.backlog(); }
  /// The writer's side: n entries it took but could not write (a failed write).
  void lose(std::uint64_t n) noexcept { dropped_.fetch_add(n, std::memory_order_relaxed); }
  /// Entries lost since start, to a full ring or a failed write (diagnostics' record_dropped).
  [[nodiscard]] std::uint64_t dropped() const noexcept {
    return dropped_.load(std::memory_order_relaxed);
  }

 private:
  SpscRing<RecordEntry, kCapacity> ring_;
  std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace balancer
