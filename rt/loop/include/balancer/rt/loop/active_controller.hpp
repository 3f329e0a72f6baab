#pragma once
// The command step's controller: the one of the loop's controllers that drives, switched live by
// command, and where it holds the robot.

#include <array>
#include <cstdint>

#include "balancer/control/controller.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/estimation/state_estimator.hpp"

namespace balancer {

/// Every controller the loop can switch to live, by ControllerKind, and the one that starts.
struct LoopControllers {
  std::array<Controller*, kAllControllers.size()> by_kind{};  ///< none may be null
  ControllerKind active = ControllerKind::kWeighted;
};

class ActiveController {
 public:
  /// Set-up; throws std::invalid_argument if a controller is missing.
  explicit ActiveController(LoopControllers controllers);

  [[nodiscard]] ControllerKind kind() const noexcept { return active_; }
  /// Realtime: another controller drives from here on (bumpless: it holds the robot where it is).
  /// Its estimate from the main one: the load side's tilt cannot follow another controller's
  /// rattle (estimation/load_observer.hpp), so load-lqr's is reseeded.
  void select(ControllerKind k, bool balancing, std::int64_t loop_ns,
              StateEstimator& estimator) noexcept;
  /// Realtime: balancing (re)starts now: after a take-over, a resume or an estimator reset.
  void restart_clock(std::int64_t loop_ns) noexcept;
  /// Realtime: a resume after a short fault: no stale integrator; it keeps where it holds.
  void resume() noexcept;
  /// Realtime: balancing began: no stale integrator, and it holds the robot where it is now.
  void take_over() noexcept;
  /// Realtime: the controller's command for this estimate (the hold taken on its first call).
  [[nodiscard]] ControlOutput step(const EstimatedState& e) noexcept;
  /// Whether load-lqr has driven the balancing robot for at least `ns` at `loop_ns`.
  [[nodiscard]] bool load_lqr_for(std::int64_t loop_ns, std::int64_t ns) const noexcept {
    return load_lqr_since_ns_ >= 0 && loop_ns - load_lqr_since_ns_ >= ns;
  }

 private:
  [[nodiscard]] Controller& active() noexcept {
    return *controllers_[static_cast<std::size_t>(active_)];
  }

  std::array<Controller*, kAllControllers.size()> controllers_;
  ControllerKind active_;
  std::int64_t load_lqr_since_ns_ = -1;  ///< load-lqr took over (or resumed) then; -1: not driving
  // Where the active controller holds the robot: the wheel angle when it took over (balancing
  // began, or a command selected it), so that a switch is bumpless and does not drive the robot
  // back to where an earlier controller started. A resume after a short fault keeps it.
  double wheel_origin_rad_ = 0.0;
  double load_wheel_origin_rad_ = 0.0;  ///< the same place, as the load-side estimate saw it
  bool hold_here_ = false;
};

}  // namespace balancer
