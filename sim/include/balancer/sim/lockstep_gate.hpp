#pragma once
// When balancer-sim --lockstep may step its world: once the controller has answered the period's
// SYNC with a command to each motor, or once it has had its chance and not taken it. A bounded
// wait, so that a killed or stalled controller meets what the hardware would do (the VESCs hold
// their last duty until their own timeout) and never a silent step: a period stepped without
// both answers is a missed period, counted.
//
// The controller's chance is measured in the simulator's own running time: a wait that took
// longer than twice what it asked for (the whole machine stalled, the simulator too: an emulator,
// a busy host) counts as twice the asked time only.
//
// A command carries no period number, so after a miss the simulator cannot tell a late answer to
// an old SYNC from an answer to the newest. It therefore runs the world on in real time (one
// period's wait each) until commands come again, then settles: no step and no SYNC until the bus
// has been quiet for a while, so that every late answer is in; the next SYNC is answered by the
// controller's next cycle, which acts on it alone. Pure: time is passed in.

#include <algorithm>
#include <cstdint>

namespace balancer {

class LockstepGate {
 public:
  enum class Mode : std::uint8_t {
    kLocked,    ///< each period waits for its answers, up to the patience
    kFreeRun,   ///< after a miss: one period's wait each, the world in real time
    kSettling,  ///< commands came again: the world stands still until the bus is quiet
  };

  /// patience_ns: the controller's chance at a period while locked; period_ns: its chance after
  /// a miss; slice_ns: the longest single wait; quiet_ns: how long the bus must be silent before
  /// the lock is taken up again.
  LockstepGate(std::int64_t patience_ns, std::int64_t period_ns, std::int64_t slice_ns,
               std::int64_t quiet_ns) noexcept
      : patience_(patience_ns), period_(period_ns), slice_(slice_ns), quiet_(quiet_ns) {}

  /// A SYNC went out: wait for a command to each motor.
  void open() noexcept {
    answered_ = 0;
    waited_ = 0;
  }
  /// Commands taken by the VESCs (a bit each: 1 left, 2 right).
  void answered(unsigned vescs) noexcept { answered_ |= vescs & 3u; }
  [[nodiscard]] unsigned answers() const noexcept { return answered_; }
  [[nodiscard]] bool complete() const noexcept { return answered_ == 3u; }
  /// How long the next wait may be.
  [[nodiscard]] std::int64_t next_wait_ns() const noexcept {
    return std::max<std::int64_t>(0, std::min(slice_, budget() - waited_));
  }
  /// A wait that asked for asked_ns took took_ns.
  void waited(std::int64_t asked_ns, std::int64_t took_ns) noexcept {
    waited_ += credit(asked_ns, took_ns);
  }
  /// The controller has had its chance at this period.
  [[nodiscard]] bool expired() const noexcept { return !complete() && waited_ >= budget(); }
  /// The period is over: the world steps. A period without both answers, or answered while
  /// running free (the answer may be an old SYNC's), is a missed period.
  void close() noexcept {
    if (mode_ == Mode::kLocked && complete()) return;
    ++missed_;
    if (mode_ == Mode::kLocked) {
      mode_ = Mode::kFreeRun;
    } else if (mode_ == Mode::kFreeRun && complete()) {
      mode_ = Mode::kSettling;
      quiet_for_ = 0;
    }
  }
  /// While settling: a wait that asked for asked_ns took took_ns and brought frames or not.
  void settle(std::int64_t asked_ns, std::int64_t took_ns, bool frames_came) noexcept {
    quiet_for_ = frames_came ? 0 : quiet_for_ + credit(asked_ns, took_ns);
    if (quiet_for_ >= quiet_) mode_ = Mode::kLocked;
  }
  [[nodiscard]] Mode mode() const noexcept { return mode_; }
  [[nodiscard]] std::uint64_t missed_periods() const noexcept { return missed_; }

 private:
  [[nodiscard]] std::int64_t budget() const noexcept {
    return mode_ == Mode::kLocked ? patience_ : period_;
  }
  [[nodiscard]] static std::int64_t credit(std::int64_t asked_ns, std::int64_t took_ns) noexcept {
    return std::clamp<std::int64_t>(took_ns, 0, 2 * asked_ns);
  }

  std::int64_t patience_;
  std::int64_t period_;
  std::int64_t slice_;
  std::int64_t quiet_;
  Mode mode_ = Mode::kLocked;
  unsigned answered_ = 0;
  std::int64_t waited_ = 0;
  std::int64_t quiet_for_ = 0;
  std::uint64_t missed_ = 0;
};

}  // namespace balancer
