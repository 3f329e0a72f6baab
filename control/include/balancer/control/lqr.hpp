#pragma once
// LQR on the discretised linear model (sec. IV.A).

#include <Eigen/Dense>

#include "balancer/control/controller.hpp"
#include "balancer/model/linear_model.hpp"

namespace balancer {

/// Diagonal weights of J = sum x'Qx + u'Ru, state order [tilt, tilt_rate, wheel, wheel_rate].
struct LqrWeights {
  StateVector state_weights = StateVector::Ones();
  double input_weight = 1.0;
};

struct LqrDesign {
  double period_s = 0.0;
  LinearModel discrete;  ///< Ad, Bd at period_s
  StateMatrix Q;
  double R = 0.0;
  GainRow K;      ///< u = -K x
  StateMatrix X;  ///< Riccati solution
  double riccati_relative_residual = 0.0;
  Eigen::Matrix<std::complex<double>, 4, 1> closed_loop_eigenvalues;  ///< of Ad - Bd K
};

/// Set-up: discretise, solve the DARE, form K. Throws std::invalid_argument on bad weights.
[[nodiscard]] LqrDesign design_lqr(const RobotParams& p, const LqrWeights& w, double period_s);

/// u = -K x, limited to +-voltage_limit_V.
class LqrController final : public Controller {
 public:
  LqrController(const GainRow& K, double voltage_limit_V);
  ControlOutput step(const ControlInput& in) noexcept override;
  void reset() noexcept override {}
  /// The unlimited law, for the switching controllers.
  [[nodiscard]] double raw_voltage(const ControlInput& in) const noexcept;

 private:
  GainRow K_;
  double limit_V_;
};

/// The same gains on the load-side states (ControlInput::load): the LQR with its wheel taken from
/// the axle momentum instead of the motor encoder, which quenches the limit cycle the motor-side
/// wheel speed drives (estimation/load_observer.hpp, docs/results.md).
class LoadLqrController final : public Controller {
 public:
  explicit LoadLqrController(const LqrController& lqr) : lqr_(lqr) {}
  ControlOutput step(const ControlInput& in) noexcept override;
  void reset() noexcept override {}

 private:
  LqrController lqr_;
};

}  // namespace balancer
