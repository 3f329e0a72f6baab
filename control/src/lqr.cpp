#include "balancer/control/lqr.hpp"

#include <algorithm>
#include <stdexcept>

#include "balancer/control/dare.hpp"

namespace balancer {

LqrDesign design_lqr(const RobotParams& p, const LqrWeights& w, double period_s) {
  if (!(period_s > 0.0)) throw std::invalid_argument("design_lqr: period_s must be > 0");
  if ((w.state_weights.array() < 0.0).any()) {
    throw std::invalid_argument("design_lqr: state weights must be >= 0");
  }
  if (!(w.input_weight > 0.0)) throw std::invalid_argument("design_lqr: input weight must be > 0");
  LqrDesign d;
  d.period_s = period_s;
  d.discrete = discretize(continuous_model(p), period_s);
  d.Q = w.state_weights.asDiagonal();
  d.R = w.input_weight;
  const Eigen::MatrixXd r = Eigen::MatrixXd::Constant(1, 1, d.R);
  const DareSolution sol = solve_dare(d.discrete.A, d.discrete.B, d.Q, r);
  d.X = sol.X;
  d.riccati_relative_residual = sol.relative_residual;
  const auto& a = d.discrete.A;
  const auto& b = d.discrete.B;
  const double s = d.R + (b.transpose() * d.X * b)(0, 0);
  d.K = (b.transpose() * d.X * a) / s;
  d.closed_loop_eigenvalues = (a - b * d.K).eigenvalues();
  return d;
}

LqrController::LqrController(const GainRow& K, double voltage_limit_V)
    : K_(K), limit_V_(voltage_limit_V) {
  if (!(voltage_limit_V > 0.0))
    throw std::invalid_argument("LqrController: voltage limit must be > 0");
}

double LqrController::raw_voltage(const ControlInput& in) const noexcept {
  const StateVector x(in.tilt_rad, in.tilt_rate_rad_s, in.wheel_rad, in.wheel_rate_rad_s);
  return -(K_ * x)(0, 0);
}

ControlOutput LqrController::step(const ControlInput& in) noexcept {
  return {std::clamp(raw_voltage(in), -limit_V_, limit_V_), ControlLaw::kLqr, 0.0};
}

ControlOutput LoadLqrController::step(const ControlInput& in) noexcept {
  ControlInput x = in;
  x.tilt_rad = in.load.tilt_rad;
  x.tilt_rate_rad_s = in.load.tilt_rate_rad_s;
  x.wheel_rad = in.load.wheel_rad;
  x.wheel_rate_rad_s = in.load.wheel_rate_rad_s;
  return lqr_.step(x);
}

}  // namespace balancer
