#include "balancer/control/pid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace balancer {

Pid::Pid(const PidParams& p) : p_(p) {
  if (!(p.period_s > 0.0)) throw std::invalid_argument("PID: period_s must be > 0");
  if (!(p.output_min < p.output_max))
    throw std::invalid_argument("PID: output_min must be < output_max");
  if (p.derivative_filter_s < 0.0 || p.antiwindup_tracking_s < 0.0) {
    throw std::invalid_argument("PID: derivative_filter_s and antiwindup_tracking_s must be >= 0");
  }
  if (p.antiwindup_tracking_s > 0.0) {
    tracking_s_ = p.antiwindup_tracking_s;
  } else if (p.ki > 0.0) {
    // Astrom & Hagglund's rule of thumb Tt = sqrt(Ti*Td), or Ti for a PI.
    const double ti = p.kp > 0.0 ? p.kp / p.ki : 1.0 / p.ki;
    const double td = p.kp > 0.0 ? p.kd / p.kp : 0.0;
    tracking_s_ = td > 0.0 ? std::sqrt(ti * td) : ti;
  } else {
    tracking_s_ = 1.0;  // no integrator: the value is unused
  }
  tracking_s_ = std::max(tracking_s_, p.period_s);
}

double Pid::step(double error, double feedforward) noexcept {
  return update(error, error, error, feedforward);
}

double Pid::step_weighted(double setpoint, double measurement) noexcept {
  return update(p_.setpoint_weight_p * setpoint - measurement, setpoint - measurement,
                p_.setpoint_weight_d * setpoint - measurement, 0.0);
}

double Pid::update(double p_error, double i_error, double d_error, double feedforward) noexcept {
  if (first_) {
    previous_error_ = d_error;  // no derivative kick on the first sample
    first_ = false;
  }
  const double dt = p_.period_s;
  const double tf = p_.derivative_filter_s;
  derivative_ = (tf * derivative_ + p_.kd * (d_error - previous_error_)) / (tf + dt);
  previous_error_ = d_error;
  const double unlimited = p_.kp * p_error + integral_ + derivative_ + feedforward;
  const double limited = std::clamp(unlimited, p_.output_min, p_.output_max);
  integral_ += dt * (p_.ki * i_error + (limited - unlimited) / tracking_s_);
  return limited;
}

void Pid::reset() noexcept {
  integral_ = 0.0;
  derivative_ = 0.0;
  previous_error_ = 0.0;
  first_ = true;
}

}  // namespace balancer
