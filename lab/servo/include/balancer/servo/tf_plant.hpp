#pragma once
// A transfer-function plant G(s) e^{-sT} for servo and process-control studies, simulated
// exactly for an input held over each period (zero-order hold): the state-space realisation
// (controllable canonical form) is discretised with the matrix exponential, and the dead time,
// any real T >= 0, is split into whole periods (a delay line) and a fraction of one (two input
// terms of the exact discretisation). Optional: backlash on the input, a load disturbance added
// after it (at the process input), white measurement noise.

#include <Eigen/Dense>
#include <cstdint>
#include <random>
#include <vector>

#include "balancer/servo/servo_plant.hpp"
#include "balancer/servo/transfer_function.hpp"

namespace balancer {

/// Backlash (play) with dead band d, the whole width of the gap: the output follows the input
/// only once the input has crossed the gap; on a reversal it stays until then (seed 001, Fig. 2).
class Backlash {
 public:
  explicit Backlash(double deadband, double initial_output = 0.0) noexcept
      : half_(deadband / 2.0), out_(initial_output) {}
  double step(double in) noexcept {
    if (in - out_ > half_) out_ = in - half_;
    if (out_ - in > half_) out_ = in + half_;
    return out_;
  }
  [[nodiscard]] double output() const noexcept { return out_; }

 private:
  double half_;
  double out_;
};

struct TfPlantOptions {
  double period_s = 0.01;
  double backlash_deadband = 0.0;  ///< 0: none
  double noise_std = 0.0;          ///< standard deviation of the measurement noise
  std::uint64_t seed = 1;
};

class TfPlant final : public ServoPlant {
 public:
  /// Set-up: throws std::invalid_argument for an invalid transfer function or options.
  TfPlant(const TransferFunction& g, const TfPlantOptions& o);

  /// The measurement at the current sample: C x (+ D times the input held until now), + noise.
  [[nodiscard]] double measure() noexcept override;
  /// The noiseless output at the current sample.
  [[nodiscard]] double output() const noexcept override;
  /// Applies u (through the backlash, plus the load) for one period; advances to the next sample.
  void step(double u, double load) noexcept override;
  void step(double u) noexcept { step(u, 0.0); }
  /// What the backlash passed on at the last step (the process input before the load).
  [[nodiscard]] double backlash_output() const noexcept override { return backlash_.output(); }
  [[nodiscard]] double period_s() const noexcept override { return o_.period_s; }

 private:
  TfPlantOptions o_;
  Eigen::MatrixXd phi_;
  Eigen::VectorXd gamma_now_, gamma_prev_;  ///< for the delayed input of this / the previous period
  Eigen::RowVectorXd c_;
  double d_ = 0.0;
  Eigen::VectorXd x_;
  std::vector<double> line_;  ///< process inputs, newest last; size whole_periods + 2
  Backlash backlash_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
};

}  // namespace balancer
