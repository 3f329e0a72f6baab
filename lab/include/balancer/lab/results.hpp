#pragma once
// docs/results.md's generated part: the paper's claims beside the lab's numbers.

#include <string>

#include "balancer/config/simulation_file.hpp"
#include "balancer/sim/robot_model.hpp"

namespace balancer {

/// How much the state moves when the physics step is halved: a +-6 V square wave (20 ms per
/// half period, on the step grid) from rest at 0.05 rad for 0.5 s, at h and at h/2.
struct StepCheck {
  double tilt_change_rad = 0.0;
  double wheel_change_rad = 0.0;
  double tilt_rad = 0.0;  ///< the run's final tilt at h, for scale
};
[[nodiscard]] StepCheck step_size_check(const RobotParams& p, BacklashModelKind kind, double h);

/// The Markdown between docs/results.md's markers. Runs every comparison (a few seconds).
[[nodiscard]] std::string results_markdown(const SimulationSetup& c);

}  // namespace balancer
