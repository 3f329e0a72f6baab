#pragma once
// Time in the integer nanoseconds every clock here counts in. Durations from a configuration
// (seconds, double) are rounded, not truncated, so that 0.003 s is 3000000 ns and not 2999999
// (ages in a lockstep run are whole periods; a truncated timeout would flip freshness one period
// early).

#include <time.h>

#include <cmath>
#include <cstdint>

namespace balancer {

/// Realtime: a clock's now.
[[nodiscard]] inline std::int64_t clock_ns(clockid_t clock) noexcept {
  timespec ts;
  clock_gettime(clock, &ts);
  return ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

[[nodiscard]] inline std::int64_t seconds_to_ns(double s) noexcept {
  return std::llround(s * 1e9);
}

}  // namespace balancer
