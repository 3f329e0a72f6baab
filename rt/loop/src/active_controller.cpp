#include "balancer/rt/loop/active_controller.hpp"

#include <stdexcept>
#include <string>

#include "balancer/control/control_input.hpp"

namespace balancer {

ActiveController::ActiveController(LoopControllers controllers)
    : controllers_(controllers.by_kind), active_(controllers.active) {
  for (const ControllerKind k : kAllControllers) {
    if (controllers_[static_cast<std::size_t>(k)] == nullptr)
      throw std::invalid_argument(std::string("ControlLoop: no controller for ") + to_string(k));
  }
}

void ActiveController::select(ControllerKind k, bool balancing, std::int64_t loop_ns,
                              StateEstimator& estimator) noexcept {
  active_ = k;
  load_lqr_since_ns_ = active_ == ControllerKind::kLoadLqr && balancing ? loop_ns : -1;
  active().reset();
  if (active_ == ControllerKind::kLoadLqr) estimator.reseed_load();
  hold_here_ = true;
}

void ActiveController::restart_clock(std::int64_t loop_ns) noexcept {
  load_lqr_since_ns_ = active_ == ControllerKind::kLoadLqr ? loop_ns : -1;
}

void ActiveController::resume() noexcept {
  active().reset();
}

void ActiveController::take_over() noexcept {
  active().reset();
  hold_here_ = true;
}

ControlOutput ActiveController::step(const EstimatedState& e) noexcept {
  if (hold_here_) {
    wheel_origin_rad_ = e.wheel_rad;
    load_wheel_origin_rad_ = e.load.wheel_rad;
    hold_here_ = false;
  }
  return active().step(control_input(e, wheel_origin_rad_, load_wheel_origin_rad_));
}

}  // namespace balancer
