#pragma once
// The gap routine (issue commands "identify gap"): while it runs, a dither is added to load-lqr's
// command and the identifier (estimation/gap_identifier.hpp) watches the motor's answer.

#include <cstdint>

#include "balancer/control/gap_dither.hpp"
#include "balancer/estimation/gap_identifier.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/rt/loop/event_log.hpp"

namespace balancer {

class GapRoutine {
 public:
  /// Set-up; throws std::invalid_argument on bad identifier parameters.
  GapRoutine(const GapIdentifierParams& p, double period_s);

  /// Realtime: a new routine, unless one runs (kBusy) or `allowed` is false (kRefused; as the
  /// identifier was tested, docs/results.md: only after 1 s of load-lqr balancing). Logged.
  void start(bool allowed, std::int64_t loop_ns, EventLog& log) noexcept;
  /// Realtime: a running routine ends without a result (logged); otherwise nothing happens.
  void abort(std::int64_t loop_ns, EventLog& log) noexcept;
  /// Realtime: this cycle's dither (V; 0 when none runs), after the identifier has seen the
  /// cycle. When the dither's time is over the routine ends with its estimate (logged).
  [[nodiscard]] double step(const Measurements& m, const EstimatedState& e, std::int64_t loop_ns,
                            EventLog& log) noexcept;

  [[nodiscard]] bool running() const noexcept { return running_; }
  [[nodiscard]] GapRoutineState state() const noexcept { return state_; }
  /// The last routine that ran its course (gap NaN: none yet).
  [[nodiscard]] const GapEstimate& result() const noexcept { return result_; }
  /// Seconds of dither of the latest routine (0 before the first).
  [[nodiscard]] double dither_s() const noexcept {
    return state_ == GapRoutineState::kNever ? 0.0 : gap_.estimate().dither_s;
  }

 private:
  double period_s_;
  GapDither dither_;
  GapIdentifier gap_;
  GapEstimate result_;
  GapRoutineState state_ = GapRoutineState::kNever;
  bool running_ = false;
  std::uint64_t cycles_ = 0;
};

}  // namespace balancer
