#pragma once
// The seed 001 axis end to end: tune the table's position PID by the relay experiment on the
// machine (Z-N from the estimated ultimate point), then step the table with and without the
// nut's backlash and look for hunting.

#include <optional>

#include "balancer/servo/ball_screw.hpp"
#include "balancer/servo/servo.hpp"

namespace balancer {

struct BallScrewSetup {
  double setpoint_m = 1e-3;  ///< table step
  double relay_V = 2.0;      ///< relay amplitude of the tuning experiment
  double relay_duration_s = 5.0;
  double duration_s = 5.0;  ///< of each step response
};

struct BallScrewCase {
  RelayResult relay;  ///< the tuning experiment on this machine
  PidParams pid;      ///< its Z-N PID (Tf = Td/10)
  ServoTrace trace;   ///< the step under that PID
  StepMetrics metrics;
  std::optional<Oscillation> hunting;  ///< of the table, last half of the step run
};
struct BallScrewStudy {
  BallScrewCase rigid;     ///< the same machine without backlash
  BallScrewCase backlash;  ///< as configured
  /// The backlash machine under the PID tuned on the rigid one (what happens when the nut wears
  /// after commissioning).
  ServoTrace worn_trace;
  StepMetrics worn_metrics;
  std::optional<Oscillation> worn_hunting;
};
[[nodiscard]] BallScrewStudy ball_screw_study(const BallScrewParams& p, const BallScrewSetup& s);

}  // namespace balancer
