#pragma once
// A simulation file (config/simulation.yaml): what balancer-sim and balancer-lab add to a robot's
// file. Its power_stage, sensors, simulation and vesc sections describe the plant and the run;
// balancerd never reads them.

#include <string>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/sim/power_stage.hpp"
#include "balancer/sim/sensors.hpp"
#include "balancer/sim/simulated_robot.hpp"
#include "balancer/sim/simulation_config.hpp"

namespace balancer {

/// A robot's file and the simulation file that goes with it.
struct SimulationSetup : Config {
  std::string simulation_source;  ///< the simulation file, for messages
  PowerStageParams power;
  SensorParams sensors;
  SimulationConfig simulation;
};

/// What balancer-sim's simulated hardware is made of, from a robot's and a simulation file.
[[nodiscard]] SimulatedRobotParams simulated_robot_params(const SimulationSetup& s);

/// Set-up. The robot's file(s) as load_config reads them, then the simulation file ("":
/// `simulation.yaml` in the folder of the first robot file); throws ConfigError naming the file
/// and every key that is wrong.
[[nodiscard]] SimulationSetup load_simulation(const std::vector<std::string>& robot_files,
                                              const std::string& simulation_file);
/// One robot file and its default simulation file.
[[nodiscard]] SimulationSetup load_simulation(const std::string& robot_file);
/// The simulation file's text over an already read robot file (tests).
[[nodiscard]] SimulationSetup parse_simulation(const Config& robot, const std::string& yaml_text,
                                               const std::string& source);

}  // namespace balancer
