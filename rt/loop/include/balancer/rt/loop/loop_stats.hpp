#pragma once
// What the loop counted over its run (the exit summary, the diagnostics, the tests).

#include <cstdint>

#include "balancer/rt/realtime/latency_histogram.hpp"

namespace balancer {

struct LoopStats {
  std::uint64_t cycles = 0;
  std::uint64_t balancing_cycles = 0;
  std::uint64_t stale_cycles = 0;    ///< cycles with stop commands for stale data
  std::uint64_t resumes = 0;         ///< short faults after which balancing resumed
  std::uint64_t unknown_frames = 0;  ///< received frames no device claimed
  std::uint64_t send_failures = 0;
  std::uint64_t log_dropped = 0;
  std::uint64_t commands_applied = 0;
  std::uint64_t non_finite = 0;      ///< cycles whose estimate or command was NaN or infinite
  std::uint64_t fault_requests = 0;  ///< fault-code requests sent to the motor drivers
  std::uint32_t fault_causes = 0;    ///< every FaultCause seen in this run (bits)
  double tilt_min_rad = 0.0;         ///< estimated, balancing, after the first second
  double tilt_max_rad = 0.0;
  bool tilt_seen = false;
  LatencyHistogram sensor_to_command;  ///< newest ARI kernel RX time -> commands sent
};

}  // namespace balancer
