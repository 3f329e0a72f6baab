#pragma once
// The schedule of a lockstep run (rt.clock: simulation, balancerd --sim-time): one cycle per
// simulated period, started by the simulator's SYNC instead of a timer. Same loop, drivers,
// estimator and controllers as on the robot; only the clock differs.

#include <poll.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

#include "balancer/rt/lockstep/sim_time_bus.hpp"
#include "balancer/rt/realtime/cyclic.hpp"

namespace balancer {

/// Waits on `fd` (the inner bus's socket) for each SYNC and runs cycle(sim_ns) for its period,
/// until `stop` is set, `duration_ns` of simulated time (0: forever) have been run, or, while
/// waiting, alive() says the simulator is gone (then it returns true: nothing will come). Before a
/// cycle, while ready() is false (telemetry behind), it waits: simulated time does not pass, so
/// nothing is lost; those waits are counted in `waits`. s.wake: the SYNC's receive stamp (the
/// inner bus's clock) to the start of the cycle; s.compute: the cycle's work; s.elapsed_s: the
/// simulated time run. Wall time is not the loop's clock here: it only measures.
template <typename Cycle, typename Ready, typename Alive>
bool run_lockstep(SimTimeBus& bus, int fd, std::int64_t duration_ns, const std::atomic<bool>& stop,
                  CyclicStats& s, std::uint64_t& waits, Cycle&& cycle, Ready&& ready,
                  Alive&& alive) noexcept {
  const std::int64_t period_ns = bus.period_ns();
  std::int64_t first_ns = -1;
  std::int64_t last_ns = 0;
  bool gone = false;
  while (!stop.load(std::memory_order_relaxed)) {
    if (!bus.next_period()) {
      if (!alive()) {
        gone = true;
        break;
      }
      // A slice: a signal or `stop` ends the wait. A socket in error or hung up wakes poll at
      // once, for as long as its link is down: then the slice is slept, never spun.
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 100) > 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      continue;
    }
    const std::int64_t t = bus.now_ns();
    if (first_ns < 0) first_ns = t;
    while (!ready() && !stop.load(std::memory_order_relaxed)) {
      ++waits;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    const std::int64_t woke = clock_ns(CLOCK_MONOTONIC);
    s.wake.record_ns(woke - bus.sync_rx_time_ns());
    cycle(t);
    ++s.cycles;
    s.overruns = bus.sync_counters().periods_skipped;
    s.compute.record_ns(clock_ns(CLOCK_MONOTONIC) - woke);
    last_ns = t;
    if (duration_ns > 0 && last_ns - first_ns + period_ns >= duration_ns) break;
  }
  s.elapsed_s = first_ns < 0 ? 0.0 : (last_ns - first_ns + period_ns) * 1e-9;
  return gone;
}

}  // namespace balancer
