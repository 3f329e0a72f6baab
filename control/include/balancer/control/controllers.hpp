#pragma once
// Build any of the project's controllers from a robot's parameters and its control section.

#include <array>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "balancer/control/control_config.hpp"
#include "balancer/control/controller.hpp"
#include "balancer/model/robot_params.hpp"

namespace balancer {

/// kLoadLqr: the LQR's gains on the load-side estimate (lqr.hpp), this project's backlash answer.
enum class ControllerKind { kLqr, kPid, kSwitching, kWeighted, kLoadLqr };
inline constexpr std::array<ControllerKind, 5> kAllControllers = {
    ControllerKind::kLqr, ControllerKind::kPid, ControllerKind::kSwitching,
    ControllerKind::kWeighted, ControllerKind::kLoadLqr};

[[nodiscard]] const char* to_string(ControllerKind kind) noexcept;
/// The names of kAllControllers, in its order (set-up: allocates).
[[nodiscard]] std::vector<std::string> controller_names();
/// Throws std::invalid_argument listing the valid names.
[[nodiscard]] ControllerKind parse_controller(std::string_view name);

/// The LQR design (discretised at control.period_s).
[[nodiscard]] LqrDesign lqr_design(const RobotParams& robot, const ControlConfig& control);
/// Set-up: a ready controller. Throws on inconsistent parameters.
[[nodiscard]] std::unique_ptr<Controller> make_controller(ControllerKind kind,
                                                          const RobotParams& robot,
                                                          const ControlConfig& control);

}  // namespace balancer
