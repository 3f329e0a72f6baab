#include "balancer/rt/lockstep/sim_time_bus.hpp"

#include <algorithm>

#include "balancer/lockstep_protocol/sync_frame.hpp"

namespace balancer {

SimTimeBus::SimTimeBus(CanBus& inner, std::int64_t period_ns) noexcept
    : inner_(inner), period_ns_(period_ns) {}

std::int64_t SimTimeBus::now_ns() const noexcept {
  return static_cast<std::int64_t>(period_) * period_ns_;
}

bool SimTimeBus::next_period() noexcept {
  // The closed period's frames were the loop's to receive; the ones still waiting move up.
  std::copy(frames_.begin() + static_cast<std::ptrdiff_t>(ready_),
            frames_.begin() + static_cast<std::ptrdiff_t>(held_), frames_.begin());
  held_ -= ready_;
  ready_ = handed_ = 0;
  bool moved = false;
  std::uint64_t newest = period_;
  std::array<RxFrame, kMaxBatch> batch;
  for (std::size_t n; (n = inner_.receive(batch)) > 0;) {
    for (std::size_t i = 0; i < n; ++i) {
      const std::optional<std::uint64_t> sync = sync_frame::decode(batch[i].frame);
      if (!sync) {
        if (held_ == kCapacity) {
          ++counters_.frames_overflowed;
        } else {
          frames_[held_++] = batch[i];
        }
        continue;
      }
      if ((started_ || moved) && *sync <= newest) {
        ++counters_.repeated_syncs;
        continue;
      }
      if (moved) counters_.periods_skipped += *sync - newest;
      if (started_ && !moved) counters_.periods_skipped += *sync - newest - 1;
      // Everything since the last SYNC belongs to this one's period.
      for (std::size_t k = ready_; k < held_; ++k)
        frames_[k].rx_time_ns = static_cast<std::int64_t>(*sync) * period_ns_;
      ready_ = held_;
      newest = *sync;
      sync_rx_ns_ = batch[i].rx_time_ns;
      moved = true;
    }
    if (n < batch.size()) break;
  }
  if (!moved) return false;
  started_ = true;
  period_ = newest;
  ++counters_.syncs;
  return true;
}

const CanCounters& SimTimeBus::counters() const noexcept {
  merged_ = inner_.counters();
  merged_.kernel_drops += counters_.frames_overflowed;
  return merged_;
}

std::size_t SimTimeBus::receive(std::span<RxFrame> out) noexcept {
  const std::size_t n = std::min({out.size(), kMaxBatch, ready_ - handed_});
  std::copy_n(frames_.begin() + static_cast<std::ptrdiff_t>(handed_), n, out.begin());
  handed_ += n;
  return n;
}

}  // namespace balancer
