#pragma once
// balancer-lab's servo verbs (seed 001): zn, relay-tune, df, limit-cycle, step, nyquist.

#include <CLI/CLI.hpp>
#include <vector>

namespace balancer {

/// Adds the verbs to the app; each runs from its callback during parsing (errors are thrown
/// from app.parse) and prints JSON. Returns them, to tell whether one ran.
std::vector<CLI::App*> add_servo_commands(CLI::App& app);

}  // namespace balancer
