#include "balancer/servo/tf_plant.hpp"

#include <cmath>
#include <stdexcept>
#include <unsupported/Eigen/MatrixFunctions>

namespace balancer {
namespace {

/// Gamma(t) = integral_0^t e^{A s} ds B, from the exponential of [[A, B], [0, 0]] t.
Eigen::VectorXd input_integral(const Eigen::MatrixXd& a, const Eigen::VectorXd& b, double t) {
  const auto n = a.rows();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + 1, n + 1);
  aug.topLeftCorner(n, n) = a * t;
  aug.topRightCorner(n, 1) = b * t;
  const Eigen::MatrixXd e = aug.exp();
  return e.topRightCorner(n, 1);
}

}  // namespace

TfPlant::TfPlant(const TransferFunction& g, const TfPlantOptions& o)
    : o_(o), backlash_(o.backlash_deadband), rng_(o.seed) {
  g.validate();
  if (!(o.period_s > 0.0)) throw std::invalid_argument("plant period must be > 0");
  if (!(o.backlash_deadband >= 0.0)) throw std::invalid_argument("backlash must be >= 0");
  if (!(o.noise_std >= 0.0)) throw std::invalid_argument("noise must be >= 0");
  // Controllable canonical realisation of num/den, den made monic.
  const auto n = static_cast<Eigen::Index>(g.den.size() - 1);
  const double a0 = g.den.front();
  std::vector<double> b(g.den.size(), 0.0);  // num padded to the den's length, / a0
  for (std::size_t i = 0; i < g.num.size(); ++i) b[b.size() - g.num.size() + i] = g.num[i] / a0;
  d_ = b[0];
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd bv = Eigen::VectorXd::Zero(n);
  c_ = Eigen::RowVectorXd::Zero(n);
  for (Eigen::Index i = 0; i + 1 < n; ++i) a(i, i + 1) = 1.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    // Last row: -a_n ... -a_1 (ascending powers); C: b~_n ... b~_1 with b~ = b - d a.
    const double aj = g.den[static_cast<std::size_t>(n - j)] / a0;
    a(n - 1, j) = -aj;
    c_(j) = b[static_cast<std::size_t>(n - j)] - d_ * aj;
  }
  if (n > 0) bv(n - 1) = 1.0;
  x_ = Eigen::VectorXd::Zero(n);
  // Dead time T = whole * h + frac, 0 <= frac < h.
  const double h = o.period_s;
  auto whole = static_cast<std::size_t>(std::floor(g.delay_s / h + 1e-9));
  double frac = g.delay_s - static_cast<double>(whole) * h;
  if (frac < 1e-9 * h) frac = 0.0;
  line_.assign(whole + 2, 0.0);
  if (n > 0) {
    phi_ = (a * h).exp();
    gamma_now_ = input_integral(a, bv, h - frac);
    gamma_prev_ = frac > 0.0 ? Eigen::VectorXd((a * (h - frac)).exp() * input_integral(a, bv, frac))
                             : Eigen::VectorXd::Zero(n);
  }
}

double TfPlant::output() const noexcept {
  // D (biproper plants only) acts on the input that reached the process at the end of the last
  // period, u[k - 1 - whole]: the measurement never sees the input being decided now.
  return (x_.size() ? (c_ * x_)(0) : 0.0) + d_ * line_[1];
}

double TfPlant::measure() noexcept {
  return output() + (o_.noise_std > 0.0 ? o_.noise_std * noise_(rng_) : 0.0);
}

void TfPlant::step(double u, double load) noexcept {
  // line_: [oldest ... newest]; after the push, line_[0] is u of (whole + 1) periods ago.
  for (std::size_t i = 0; i + 1 < line_.size(); ++i) line_[i] = line_[i + 1];
  line_.back() = backlash_.step(u) + load;
  if (x_.size() == 0) return;
  const double now = line_[1];   // u[k - whole]
  const double prev = line_[0];  // u[k - whole - 1]
  x_ = phi_ * x_ + gamma_now_ * now + gamma_prev_ * prev;
}

}  // namespace balancer
