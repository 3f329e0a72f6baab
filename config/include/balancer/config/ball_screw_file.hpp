#pragma once
// The servo study's ball-screw table (config/ball-screw.yaml; balancer-lab ball-screw), read into
// the study's own parameters (lab/servo/). Neither balancerd nor balancer-sim reads it.

#include <string>

#include "balancer/servo/ball_screw.hpp"

namespace balancer {

/// config/ball-screw.yaml -> the table's parameters (inertia and stiffness of the screw from its
/// geometry, the contact damping from its ratio). Throws like load_config.
[[nodiscard]] BallScrewParams load_ball_screw(const std::string& path);
[[nodiscard]] BallScrewParams parse_ball_screw(const std::string& yaml_text,
                                               const std::string& source);

}  // namespace balancer
