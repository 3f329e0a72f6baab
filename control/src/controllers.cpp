#include "balancer/control/controllers.hpp"

#include <stdexcept>
#include <string>

#include "balancer/control/pid.hpp"
#include "balancer/control/switching.hpp"

namespace balancer {

const char* to_string(ControllerKind kind) noexcept {
  switch (kind) {
    case ControllerKind::kLqr:
      return "lqr";
    case ControllerKind::kPid:
      return "pid";
    case ControllerKind::kSwitching:
      return "switching";
    case ControllerKind::kWeighted:
      return "weighted";
    case ControllerKind::kLoadLqr:
      return "load-lqr";
  }
  return "?";
}

std::vector<std::string> controller_names() {
  std::vector<std::string> names;
  for (const ControllerKind k : kAllControllers) names.emplace_back(to_string(k));
  return names;
}

ControllerKind parse_controller(std::string_view name) {
  for (const ControllerKind k : kAllControllers) {
    if (name == to_string(k)) return k;
  }
  std::string known;
  for (const std::string& n : controller_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown controller '" + std::string(name) + "' (" + known + ")");
}

LqrDesign lqr_design(const RobotParams& robot, const ControlConfig& control) {
  return design_lqr(robot, control.lqr, control.period_s);
}

std::unique_ptr<Controller> make_controller(ControllerKind kind, const RobotParams& robot,
                                            const ControlConfig& control) {
  const double limit = control.voltage_limit_V;
  if (kind == ControllerKind::kPid)
    return std::make_unique<TiltPidController>(control.pid, control.pid_wheel_rate_gain_V_s_per_rad,
                                               control.pid_wheel_gain_V_per_rad);
  const LqrController lqr(lqr_design(robot, control).K, limit);
  if (kind == ControllerKind::kLqr) return std::make_unique<LqrController>(lqr);
  if (kind == ControllerKind::kLoadLqr) return std::make_unique<LoadLqrController>(lqr);
  // seed 000, eq. 10: theta_b_max is the whole gap 2*alpha.
  const BacklashController backlash(control.backlash_u_max_V, robot.backlash_gap_motor_rad);
  if (kind == ControllerKind::kSwitching) {
    return std::make_unique<SwitchingController>(lqr, backlash, limit);
  }
  return std::make_unique<SwitchingController>(
      lqr, backlash, TiltWeighting(control.hb_rad, control.mb_rad), limit);
}

}  // namespace balancer
