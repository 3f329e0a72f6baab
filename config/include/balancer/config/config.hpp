#pragma once
// A robot's file (config/paper-robot.yaml) -> the parameter structs of the layers balancerd runs:
// the robot, control, estimation, devices, rt and telemetry sections (Config,
// balancer/rt/loop/robot_config.hpp). What the simulator and the
// lab add is in a simulation file (balancer/config/simulation_file.hpp), never read here.

#include <stdexcept>
#include <string>
#include <vector>

#include "balancer/rt/loop/robot_config.hpp"

namespace balancer {

/// Every mistake of one load, each "FILE: KEY: WHAT"; what() gives them one per line.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(std::vector<std::string> problems);
  [[nodiscard]] const std::vector<std::string>& problems() const noexcept { return problems_; }

 private:
  std::vector<std::string> problems_;
};

/// Set-up. Throws ConfigError naming the file and every key that is missing, of the wrong type,
/// out of its range or unknown (a misspelt key is an error, never silently ignored).
[[nodiscard]] Config load_config(const std::string& path);
/// Several files, each a YAML map: a later file's keys replace an earlier one's, maps merged key
/// by key (config/lockstep.yaml over a robot's file). Messages name them all ("a.yaml + b.yaml").
[[nodiscard]] Config load_config(const std::vector<std::string>& paths);
/// The same from YAML text (tests); `source` names it in messages and places relative paths.
[[nodiscard]] Config parse_config(const std::string& yaml_text, const std::string& source);
/// The same, and the files merged as YAML text (paths made absolute, each scalar as written) in
/// `merged_yaml`: what a recording keeps of the configuration in force.
[[nodiscard]] Config load_config(const std::vector<std::string>& paths, std::string& merged_yaml);
/// A recording's configuration (merged_yaml), for replay on another machine: as parse_config, but
/// without the DDS transport's files (no Cyclone file, no security), which need not exist there.
[[nodiscard]] Config parse_recorded_config(const std::string& yaml_text, const std::string& source);

}  // namespace balancer
