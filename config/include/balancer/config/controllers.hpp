#pragma once
// Build any of the project's controllers from a configuration.

#include <array>
#include <memory>
#include <string_view>

#include "balancer/config/config.hpp"
#include "balancer/control/controller.hpp"

namespace balancer {

enum class ControllerKind { kLqr, kPid, kSwitching, kWeighted };
inline constexpr std::array<ControllerKind, 4> kAllControllers = {
    ControllerKind::kLqr, ControllerKind::kPid, ControllerKind::kSwitching,
    ControllerKind::kWeighted};

[[nodiscard]] const char* to_string(ControllerKind kind) noexcept;
/// Throws std::invalid_argument listing the valid names.
[[nodiscard]] ControllerKind parse_controller(std::string_view name);

/// The LQR design of a configuration (discretised at control.period_s).
[[nodiscard]] LqrDesign lqr_design(const Config& c);
/// Set-up: a ready controller. Throws on inconsistent parameters.
[[nodiscard]] std::unique_ptr<Controller> make_controller(ControllerKind kind, const Config& c);

/// Realtime. What the controllers see of an estimate (the lab, balancerd and the benchmarks):
/// the wheel angle from `wheel_origin_rad`, the place the controller holds.
[[nodiscard]] inline ControlInput control_input(const EstimatedState& e,
                                                double wheel_origin_rad = 0.0) noexcept {
  return {e.tilt_rad,         e.tilt_rate_rad_s,        e.wheel_rad - wheel_origin_rad,
          e.wheel_rate_rad_s, e.backlash.backlash_mode, e.backlash.backlash_rad};
}

}  // namespace balancer
