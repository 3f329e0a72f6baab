// The Riccati solver against solutions known in closed form, and on the robot.
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/control/dare.hpp"

namespace balancer {
namespace {

// Scalar DARE x = a^2 x - a^2 b^2 x^2 / (r + b^2 x) + q, multiplied out:
// b^2 x^2 + (r (1 - a^2) - q b^2) x - q r = 0, the positive root.
double scalar_dare(double a, double b, double q, double r) {
  const double p = r * (1.0 - a * a) - q * b * b;
  return (-p + std::sqrt(p * p + 4.0 * b * b * q * r)) / (2.0 * b * b);
}

TEST(Dare, ScalarStableAndUnstablePlantsMatchTheClosedForm) {
  for (const double a : {0.5, 0.99, 1.0, 1.5, 3.0}) {
    const double b = 0.7, q = 2.0, r = 0.3;
    const DareSolution s =
        solve_dare(Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Constant(1, 1, b),
                   Eigen::MatrixXd::Constant(1, 1, q), Eigen::MatrixXd::Constant(1, 1, r));
    const double expected = scalar_dare(a, b, q, r);
    EXPECT_NEAR(s.X(0, 0), expected, 1e-12 * expected) << "a = " << a;
    // Closed loop a - b k is stable.
    const double k = b * expected * a / (r + b * b * expected);
    EXPECT_LT(std::abs(a - b * k), 1.0) << "a = " << a;
  }
}

TEST(Dare, IdentityProblemGivesTheGoldenRatio) {
  // A = B = Q = R = I: X (I + X)^-1 X = I, so X^2 = X + I and X = phi I.
  const Eigen::MatrixXd i = Eigen::MatrixXd::Identity(3, 3);
  const DareSolution s = solve_dare(i, i, i, i);
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  EXPECT_TRUE(s.X.isApprox(phi * i, 1e-12)) << s.X;
}

TEST(Dare, DoubleIntegratorResidualAndStability) {
  Eigen::MatrixXd a(2, 2), b(2, 1);
  a << 1.0, 0.1, 0.0, 1.0;
  b << 0.005, 0.1;
  const Eigen::MatrixXd q = Eigen::Vector2d(1.0, 0.1).asDiagonal();
  const Eigen::MatrixXd r = Eigen::MatrixXd::Constant(1, 1, 0.01);
  const DareSolution s = solve_dare(a, b, q, r);
  EXPECT_LT(dare_residual(a, b, q, r, s.X).norm() / s.X.norm(), 1e-9);
  const Eigen::MatrixXd k = (r + b.transpose() * s.X * b).inverse() * b.transpose() * s.X * a;
  const auto ev = (a - b * k).eigenvalues();
  for (int i = 0; i < ev.size(); ++i) EXPECT_LT(std::abs(ev[i]), 1.0);
}

TEST(Dare, UncontrollableUnstableModeIsAnError) {
  Eigen::MatrixXd a(2, 2), b(2, 1);
  a << 2.0, 0.0, 0.0, 0.5;
  b << 0.0, 1.0;  // the unstable mode at 2 cannot be reached
  EXPECT_THROW(
      (void)solve_dare(a, b, Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(1, 1)),
      std::invalid_argument);
}

TEST(Dare, RejectsMismatchedSizesAndIndefiniteR) {
  const Eigen::MatrixXd i2 = Eigen::MatrixXd::Identity(2, 2);
  EXPECT_THROW(
      (void)solve_dare(i2, Eigen::MatrixXd::Ones(3, 1), i2, Eigen::MatrixXd::Identity(1, 1)),
      std::invalid_argument);
  EXPECT_THROW(
      (void)solve_dare(i2, Eigen::MatrixXd::Ones(2, 1), i2, Eigen::MatrixXd::Constant(1, 1, -1.0)),
      std::invalid_argument);
}

TEST(Dare, RobotLqrIsStableWithSmallResidual) {
  const Config c = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  const LqrDesign d = lqr_design(c.robot, c.control);
  const Eigen::MatrixXd r = Eigen::MatrixXd::Constant(1, 1, d.R);
  EXPECT_LT(dare_residual(d.discrete.A, d.discrete.B, d.Q, r, d.X).norm() / d.X.norm(), 1e-9);
  for (int i = 0; i < 4; ++i) EXPECT_LT(std::abs(d.closed_loop_eigenvalues[i]), 1.0);
  // The open loop is unstable (the pendulum), so the LQR is doing something.
  const auto open = d.discrete.A.eigenvalues();
  double largest = 0.0;
  for (int i = 0; i < 4; ++i) largest = std::max(largest, std::abs(open[i]));
  EXPECT_GT(largest, 1.0);
}

}  // namespace
}  // namespace balancer
