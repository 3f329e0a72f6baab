#pragma once
// The one time of a cycle, taken once and handed to each of its steps.

#include <cstdint>

namespace balancer {

struct CycleTime {
  /// The loop's clock at the start of the cycle (CLOCK_MONOTONIC; the simulated time in a
  /// lockstep run): durations, events and telemetry stamps.
  std::int64_t loop_ns = 0;
  /// The bus's clock (CanBus::now_ns, that of its receive stamps), read after this cycle's
  /// receive: no stamp is later than it. Device ages are taken on it.
  std::int64_t bus_ns = 0;
};

}  // namespace balancer
