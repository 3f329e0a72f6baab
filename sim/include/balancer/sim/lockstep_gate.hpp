#pragma once
// When balancer-sim --lockstep may step its world: once the controller has answered the period's
// SYNC with a command to each motor, or once it has had its chance and not taken it. A bounded
// wait, so that a killed or stalled controller meets what the hardware would do (the VESCs hold
// their last duty until their own timeout) and never a silent step: a period stepped without
// both answers is a missed period, counted.
//
// The controller's chance is measured in the simulator's own running time: a wait that took
// longer than twice what it asked for (the whole machine stalled, the simulator too: an emulator,
// a busy host) counts as twice the asked time only. After a miss the world runs on in real time,
// one period's wait each, until the controller answers a whole period again. Pure: time is
// passed in.

#include <algorithm>
#include <cstdint>

namespace balancer {

class LockstepGate {
 public:
  /// patience_ns: the controller's chance at a period while locked; slice_ns: the longest single
  /// wait; period_ns: the chance at a period after a miss.
  LockstepGate(std::int64_t patience_ns, std::int64_t period_ns, std::int64_t slice_ns) noexcept
      : patience_(patience_ns), period_(period_ns), slice_(slice_ns) {}

  /// A SYNC went out: wait for a command to each motor.
  void open() noexcept {
    answered_ = 0;
    waited_ = 0;
  }
  /// Commands taken by the VESCs (a bit each: 1 left, 2 right).
  void answered(unsigned vescs) noexcept { answered_ |= vescs & 3u; }
  [[nodiscard]] bool complete() const noexcept { return answered_ == 3u; }
  /// How long the next wait may be.
  [[nodiscard]] std::int64_t next_wait_ns() const noexcept {
    return std::max<std::int64_t>(0, std::min(slice_, budget() - waited_));
  }
  /// A wait that asked for asked_ns took took_ns.
  void waited(std::int64_t asked_ns, std::int64_t took_ns) noexcept {
    waited_ += std::clamp<std::int64_t>(took_ns, 0, 2 * asked_ns);
  }
  /// The controller has had its chance at this period.
  [[nodiscard]] bool expired() const noexcept { return !complete() && waited_ >= budget(); }
  /// The period is over (the world steps): answered, or missed.
  void close() noexcept {
    if (complete()) {
      locked_ = true;
    } else {
      locked_ = false;
      ++missed_;
    }
  }
  [[nodiscard]] bool locked() const noexcept { return locked_; }
  [[nodiscard]] std::uint64_t missed_periods() const noexcept { return missed_; }

 private:
  [[nodiscard]] std::int64_t budget() const noexcept { return locked_ ? patience_ : period_; }

  std::int64_t patience_;
  std::int64_t period_;
  std::int64_t slice_;
  unsigned answered_ = 0;
  std::int64_t waited_ = 0;
  bool locked_ = true;
  std::uint64_t missed_ = 0;
};

}  // namespace balancer
