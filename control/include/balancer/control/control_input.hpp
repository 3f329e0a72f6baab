#pragma once
// Realtime. What the controllers see of an estimate (the loop, the lab and the benchmarks).

#include "balancer/control/controller.hpp"
#include "balancer/estimation/state_estimator.hpp"

namespace balancer {

/// The wheel angle is taken from `wheel_origin_rad`, the place the controller holds, and the
/// load side's from `load_wheel_origin_rad`, the same place as that estimate saw it.
[[nodiscard]] inline ControlInput control_input(const EstimatedState& e,
                                                double wheel_origin_rad = 0.0,
                                                double load_wheel_origin_rad = 0.0) noexcept {
  return {e.tilt_rad,
          e.tilt_rate_rad_s,
          e.wheel_rad - wheel_origin_rad,
          e.wheel_rate_rad_s,
          e.backlash.backlash_mode,
          e.backlash.backlash_rad,
          {e.load.tilt_rad, e.load.tilt_rate_rad_s, e.load.wheel_rad - load_wheel_origin_rad,
           e.load.wheel_rate_rad_s}};
}

}  // namespace balancer
