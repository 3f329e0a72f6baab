#pragma once
// The control section of a robot's file: the period, the voltage limit and every law's tuning.

#include "balancer/control/lqr.hpp"
#include "balancer/control/pid.hpp"

namespace balancer {

struct ControlConfig {
  double period_s = 0.001;
  double voltage_limit_V = 12.0;
  LqrWeights lqr;
  PidParams pid;  ///< output limits and period filled from voltage_limit_V and period_s
  double pid_wheel_rate_gain_V_s_per_rad = 0.0;
  double pid_wheel_gain_V_per_rad = 0.0;
  double backlash_u_max_V = 12.0;  ///< seed 000, eq. 10
  double hb_rad = 0.17;            ///< seed 000, eq. 11
  double mb_rad = 0.6;
};

}  // namespace balancer
