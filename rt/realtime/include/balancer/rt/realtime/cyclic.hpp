#pragma once
// The 1 kHz schedule: absolute CLOCK_MONOTONIC deadlines (a late wake-up does not shift the
// schedule), wake-up latency and compute time recorded every cycle, missed deadlines skipped and
// counted. balancerd and the latency benchmark both run their cycle through this.

#include <time.h>

#include <atomic>
#include <cerrno>
#include <cstdint>

#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/rt/realtime/latency_histogram.hpp"

namespace balancer {

struct CyclicStats {
  LatencyHistogram wake;     ///< wake-up time - deadline
  LatencyHistogram compute;  ///< end of the cycle's work - wake-up
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;  ///< deadlines missed (skipped)
  double elapsed_s = 0.0;
};

/// Runs cycle(mono_ns) every period until `stop` is set or `duration_ns` (0: forever) elapsed;
/// on_overrun(mono_ns, missed) after a cycle that ran past the next deadline. Realtime.
template <typename Cycle, typename Overrun>
void run_cyclic(std::int64_t period_ns, std::int64_t duration_ns, const std::atomic<bool>& stop,
                CyclicStats& s, Cycle&& cycle, Overrun&& on_overrun) noexcept {
  const std::int64_t start = clock_ns(CLOCK_MONOTONIC);
  const std::int64_t end = duration_ns > 0 ? start + duration_ns : INT64_MAX;
  std::int64_t deadline = start;
  while (!stop.load(std::memory_order_relaxed)) {
    deadline += period_ns;
    if (deadline > end) break;
    const timespec ts{static_cast<time_t>(deadline / 1000000000LL),
                      static_cast<long>(deadline % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR &&
           !stop.load(std::memory_order_relaxed)) {
    }
    const std::int64_t woke = clock_ns(CLOCK_MONOTONIC);
    s.wake.record_ns(woke - deadline);
    cycle(woke);
    ++s.cycles;
    const std::int64_t done = clock_ns(CLOCK_MONOTONIC);
    s.compute.record_ns(done - woke);
    if (done > deadline + period_ns) {
      const std::int64_t missed = (done - deadline) / period_ns;
      s.overruns += static_cast<std::uint64_t>(missed);
      deadline += missed * period_ns;
      on_overrun(done, missed);
    }
  }
  s.elapsed_s = (clock_ns(CLOCK_MONOTONIC) - start) * 1e-9;
}

}  // namespace balancer
