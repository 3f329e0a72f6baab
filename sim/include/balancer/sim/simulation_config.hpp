#pragma once
// The simulation section of a simulation file: the plant the lab runs, its run, and the VESC
// firmware behaviour balancer-sim plays.

#include <cstdint>

#include "balancer/sim/disturbance.hpp"
#include "balancer/sim/robot_model.hpp"

namespace balancer {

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
  double vesc_firmware_timeout_s = 1.0;  ///< APPCONF_TIMEOUT_MSEC default: the VESC lets go
};

}  // namespace balancer
