#pragma once
// A cycle's publish step: the state sample and the diagnostics sample, from what the other steps
// hold. Fills fixed-size samples only (telemetry.hpp); the publisher thread does the rest.

#include <cstdint>

#include "balancer/estimation/state_estimator.hpp"
#include "balancer/rt/loop/cycle_time.hpp"
#include "balancer/rt/loop/device_health.hpp"
#include "balancer/rt/loop/gap_routine.hpp"
#include "balancer/rt/loop/loop_devices.hpp"
#include "balancer/rt/loop/loop_state_machine.hpp"
#include "balancer/rt/loop/loop_stats.hpp"
#include "balancer/rt/loop/motor_output.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/realtime/cyclic.hpp"

namespace balancer {

/// Everything a sample is read from (this cycle's, read only).
struct SampleSources {
  LoopState state;
  ControllerKind controller;
  const LoopStats& stats;
  const LoopDevices& devices;
  const DeviceHealth& health;
  const EstimatedState& estimate;
  const StateEstimator& estimator;
  const MotorOutput& motors;
  const GapRoutine& gap;
  const CyclicStats* timing;     ///< null: no timing (the percentiles stay 0)
  std::uint64_t record_dropped;  ///< balancerd --record's entries lost
};

class TelemetrySamples {
 public:
  /// Realtime: the run's first cycle (the rate's and the first bus-load window's start).
  void start(std::int64_t loop_ns) noexcept { first_cycle_ns_ = last_diagnostics_ns_ = loop_ns; }
  /// Realtime: the next state sample (its sequence numbers consecutive).
  [[nodiscard]] StateSample state(const SampleSources& s, CycleTime t) noexcept;
  /// Realtime: the next diagnostics sample; the bus load is over the time since the last one.
  [[nodiscard]] DiagnosticsSample diagnostics(const SampleSources& s, CycleTime t) noexcept;

 private:
  std::uint64_t state_sequence_ = 0;
  std::uint64_t diagnostics_sequence_ = 0;
  std::int64_t first_cycle_ns_ = 0;
  std::int64_t last_diagnostics_ns_ = 0;
  std::uint64_t last_bus_bits_ = 0;
};

}  // namespace balancer
