#pragma once
// What balancerd is made from: a robot's file (config/paper-robot.yaml) as its sections, each the
// parameter struct of the layer that owns it: the robot (model/), estimation, control, devices
// (drivers/), rt and telemetry (rt/realtime/rt_config.hpp). config/ reads a file into it;
// nothing here reads YAML.

#include <string>

#include "balancer/control/control_config.hpp"
#include "balancer/drivers/devices_config.hpp"
#include "balancer/estimation/gap_identifier.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/model/robot_params.hpp"
#include "balancer/rt/realtime/rt_config.hpp"

namespace balancer {

struct Config {
  std::string source;  ///< the file(s) it came from, for messages
  RobotParams robot;
  StateEstimatorParams estimation;
  ControlConfig control;
  DevicesConfig devices;
  RtConfig rt;
  TelemetryConfig telemetry;
};

/// The gap identifier of a configuration's robot: a turning point of the gear's deflection is
/// 1.5 times the backlash estimator's reversal hysteresis back (its 2 encoder steps: 3 steps).
[[nodiscard]] inline GapIdentifierParams gap_identifier_params(const Config& c) {
  return gap_identifier_params(c.robot, c.control.period_s,
                               1.5 * c.estimation.backlash.reversal_hysteresis_rad);
}

}  // namespace balancer
