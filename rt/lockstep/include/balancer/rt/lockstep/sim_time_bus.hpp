#pragma once
// The simulated clock of a lockstep run (rt.clock: simulation with balancerd --sim-time, against
// balancer-sim --lockstep): the frames of the bus below are split into periods at each SYNC
// (lockstep_protocol/sync_frame.hpp). A frame belongs to the period of the first SYNC after it,
// and is stamped with that period's world time (n * control.period_s): the simulator sends a
// period's device frames first, then its SYNC. The loop runs one cycle per period, at that time,
// and its answer (one command per motor) lets the simulator step the world to the next period.

#include <array>
#include <cstdint>

#include "balancer/drivers/can_bus.hpp"

namespace balancer {

class SimTimeBus final : public CanBus {
 public:
  /// inner: the bus the simulator is on (its filters must pass sync_frame::kFilter).
  SimTimeBus(CanBus& inner, std::int64_t period_ns) noexcept;

  /// Realtime, non-blocking: reads what the inner bus has. True when a SYNC newer than the
  /// current period came: the clock moved to it, and receive() now returns the frames before it.
  /// With several new ones queued (a controller that fell behind), it moves to the newest and
  /// counts the periods passed over; repeated or older SYNCs are dropped and counted.
  bool next_period() noexcept;
  /// The current period's number, and the inner bus's receive stamp of its SYNC.
  [[nodiscard]] std::uint64_t period() const noexcept { return period_; }
  [[nodiscard]] std::int64_t sync_rx_time_ns() const noexcept { return sync_rx_ns_; }
  [[nodiscard]] std::int64_t period_ns() const noexcept { return period_ns_; }

  struct Counters {
    std::uint64_t syncs = 0;              ///< SYNCs that began a period
    std::uint64_t repeated_syncs = 0;     ///< not newer than the current period: ignored
    std::uint64_t periods_skipped = 0;    ///< periods whose SYNC was passed over for a newer one
    std::uint64_t frames_overflowed = 0;  ///< more frames than kCapacity before a SYNC: dropped
  };
  [[nodiscard]] const Counters& sync_counters() const noexcept { return counters_; }

  /// The current period's frames, each stamped with the time of its period.
  std::size_t receive(std::span<RxFrame> out) noexcept override;
  bool send(const can_frame& f) noexcept override { return inner_.send(f); }
  /// The current period's world time: period() * period_ns.
  [[nodiscard]] std::int64_t now_ns() const noexcept override;
  /// The inner bus's, with the frames this one could not hold added to kernel_drops.
  [[nodiscard]] const CanCounters& counters() const noexcept override;
  [[nodiscard]] const CanErrorState& errors() const noexcept override { return inner_.errors(); }
  [[nodiscard]] const BusLoadMeter& load() const noexcept override { return inner_.load(); }
  [[nodiscard]] bool link_up() const noexcept override { return inner_.link_up(); }

  static constexpr std::size_t kCapacity = 512;

 private:
  CanBus& inner_;
  std::int64_t period_ns_;
  bool started_ = false;
  std::uint64_t period_ = 0;
  std::int64_t sync_rx_ns_ = 0;
  Counters counters_;
  mutable CanCounters merged_;
  // Frames read from the inner bus: [0, ready_) the current period's (handed out from
  // handed_), [ready_, held_) waiting for their SYNC.
  std::array<RxFrame, kCapacity> frames_{};
  std::size_t ready_ = 0;
  std::size_t handed_ = 0;
  std::size_t held_ = 0;
};

}  // namespace balancer
