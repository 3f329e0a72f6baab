#pragma once
// Build any of the project's controllers from a robot's parameters and its control section.

#include <array>
#include <memory>
#include <string_view>

#include "balancer/control/control_config.hpp"
#include "balancer/control/controller.hpp"
#include "balancer/control/robot_params.hpp"

namespace balancer {

enum class ControllerKind { kLqr, kPid, kSwitching, kWeighted };
inline constexpr std::array<ControllerKind, 4> kAllControllers = {
    ControllerKind::kLqr, ControllerKind::kPid, ControllerKind::kSwitching,
    ControllerKind::kWeighted};

[[nodiscard]] const char* to_string(ControllerKind kind) noexcept;
/// Throws std::invalid_argument listing the valid names.
[[nodiscard]] ControllerKind parse_controller(std::string_view name);

/// The LQR design (discretised at control.period_s).
[[nodiscard]] LqrDesign lqr_design(const RobotParams& robot, const ControlConfig& control);
/// Set-up: a ready controller. Throws on inconsistent parameters.
[[nodiscard]] std::unique_ptr<Controller> make_controller(ControllerKind kind,
                                                          const RobotParams& robot,
                                                          const ControlConfig& control);

}  // namespace balancer
