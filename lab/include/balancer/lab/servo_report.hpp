#pragma once
// Figures of the servo study: step responses side by side and the Nyquist plot of a loop with
// the -1/N locus of backlash (gnuplot PNG).

#include <filesystem>
#include <string>
#include <vector>

#include "balancer/control/pid.hpp"
#include "balancer/servo/servo.hpp"
#include "balancer/servo/transfer_function.hpp"

namespace balancer {

struct LabelledTrace {
  std::string label;
  ServoTrace trace;
};
/// Output y (noiseless) and setpoint of each trace over time, one PNG.
void plot_step_responses(const std::filesystem::path& png, const std::string& title,
                         const std::vector<LabelledTrace>& traces);

/// L(jw) = G(jw) C(jw) for w in [w_min, w_max] and -1/N(a) for a from d/2 upwards (the locus's
/// shape does not depend on d), with the predicted intersections marked. One PNG.
void plot_nyquist(const std::filesystem::path& png, const std::string& title,
                  const TransferFunction& g, const PidParams& pid, double deadband);

}  // namespace balancer
