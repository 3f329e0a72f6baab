#pragma once
// The loop's events into the log ring, every record that did not fit counted.

#include <cstdint>

#include "balancer/rt/loop/events.hpp"

namespace balancer {

class EventLog {
 public:
  /// Set-up: `dropped` counts the records the full ring refused (LoopStats::log_dropped).
  EventLog(LogRing& ring, std::uint64_t& dropped) noexcept : ring_(ring), dropped_(dropped) {}

  /// Realtime, noexcept, allocation-free.
  void operator()(std::int64_t loop_ns, LoopEvent e, std::int64_t a = 0, double x = 0.0) noexcept {
    if (!ring_.push({loop_ns, e, a, x})) ++dropped_;
  }

 private:
  LogRing& ring_;
  std::uint64_t& dropped_;
};

}  // namespace balancer
