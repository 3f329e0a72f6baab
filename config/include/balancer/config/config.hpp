#pragma once
// A robot's YAML file (config/paper-robot.yaml) -> the parameter structs of every stage.

#include <cstdint>
#include <string>

#include "balancer/control/lqr.hpp"
#include "balancer/control/pid.hpp"
#include "balancer/control/robot_params.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/sim/disturbance.hpp"
#include "balancer/sim/power_stage.hpp"
#include "balancer/sim/robot_model.hpp"
#include "balancer/sim/sensors.hpp"

namespace balancer {

struct ControlConfig {
  double period_s = 0.001;
  double voltage_limit_V = 12.0;
  LqrWeights lqr;
  PidParams pid;  ///< output limits and period filled from voltage_limit_V and period_s
  double pid_wheel_rate_gain_V_s_per_rad = 0.0;
  double backlash_u_max_V = 12.0;
  double hb_rad = 0.17;
  double mb_rad = 0.6;
};

struct SimulationConfig {
  BacklashModelKind backlash_model = BacklashModelKind::kSandwich;
  double physics_rate_hz = 20000.0;
  double duration_s = 10.0;
  double initial_tilt_rad = 0.1;
  double estimator_warmup_s = 1.0;  ///< robot held still, motors off, estimator running
  double steady_start_s = 2.0;
  double fall_tilt_rad = 1.0;
  std::uint64_t seed = 1;
  DisturbanceParams disturbance;
};

struct Config {
  std::string source;  ///< the file it came from, for messages
  RobotParams robot;
  PowerStageParams power;
  SensorParams sensors;
  StateEstimatorParams estimation;
  ControlConfig control;
  SimulationConfig simulation;
};

/// Set-up. Throws std::runtime_error naming the file and the key that is missing, of the wrong
/// type, out of range or unknown (a misspelt key is an error, never silently ignored).
[[nodiscard]] Config load_config(const std::string& path);
/// The same from YAML text (tests); `source` names it in messages.
[[nodiscard]] Config parse_config(const std::string& yaml_text, const std::string& source);

[[nodiscard]] BacklashModelKind parse_backlash_model(const std::string& name);  ///< throws
[[nodiscard]] const char* to_string(BacklashModelKind kind) noexcept;

}  // namespace balancer
