#pragma once
// The simulator's clock: one world step per period of CLOCK_MONOTONIC. A short lag (up to
// max_catch_up) is made up by stepping without sleeping; a longer one is not replayed faster
// than real time against commands computed from stale data: the world stands still for the
// lost time instead, and that time is counted.

#include <algorithm>
#include <cstdint>

namespace balancer {

class RealTimePacer {
 public:
  RealTimePacer(std::int64_t start_ns, std::int64_t period_ns,
                std::int64_t max_catch_up_ns) noexcept
      : start_(start_ns), deadline_(start_ns), period_(period_ns), max_catch_up_(max_catch_up_ns) {}

  /// The next wake-up time (absolute, ns): one period after the previous deadline.
  std::int64_t next_deadline() noexcept { return deadline_ += period_; }

  /// Woken at woke_ns for the deadline last returned; returns the world time (s) of this step.
  double on_wake(std::int64_t woke_ns) noexcept {
    const std::int64_t lag = woke_ns - deadline_;
    max_lag_ns_ = std::max(max_lag_ns_, lag);
    if (lag > period_) ++late_steps_;
    if (lag > max_catch_up_) {
      paused_ns_ += lag;
      ++pauses_;
      deadline_ = woke_ns;
    }
    return static_cast<double>(deadline_ - start_ - paused_ns_) * 1e-9;
  }

  [[nodiscard]] std::int64_t max_lag_ns() const noexcept { return max_lag_ns_; }
  /// Steps that woke more than one period after their deadline.
  [[nodiscard]] std::uint64_t late_steps() const noexcept { return late_steps_; }
  [[nodiscard]] std::int64_t paused_ns() const noexcept { return paused_ns_; }
  [[nodiscard]] std::uint64_t pauses() const noexcept { return pauses_; }

 private:
  std::int64_t start_;
  std::int64_t deadline_;
  std::int64_t period_;
  std::int64_t max_catch_up_;
  std::int64_t max_lag_ns_ = 0;
  std::uint64_t late_steps_ = 0;
  std::int64_t paused_ns_ = 0;
  std::uint64_t pauses_ = 0;
};

}  // namespace balancer
