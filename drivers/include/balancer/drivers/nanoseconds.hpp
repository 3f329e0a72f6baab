#pragma once
// Durations from a configuration (seconds, double) to the integer nanoseconds every clock here
// counts in: rounded, not truncated, so that 0.003 s is 3000000 ns and not 2999999 (ages in a
// lockstep run are whole periods; a truncated timeout would flip freshness one period early).

#include <cmath>
#include <cstdint>

namespace balancer {

[[nodiscard]] inline std::int64_t seconds_to_ns(double s) noexcept {
  return std::llround(s * 1e9);
}

}  // namespace balancer
