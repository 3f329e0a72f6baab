// The design model against the nonlinear model's numerical Jacobian at the upright equilibrium.
#include <gtest/gtest.h>

#include <functional>

#include "balancer/config/config.hpp"
#include "balancer/model/linear_model.hpp"
#include "balancer/sim/robot_model.hpp"

namespace balancer {
namespace {

RobotParams paper_robot() {
  return load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml").robot;
}

// Derivative of the reduced state [tilt, tilt_rate, wheel, wheel_rate(, current)] from the rigid
// nonlinear model, the motor angle and rate following from the gear.
Eigen::VectorXd rigid_derivative(const RobotModel& m, const Eigen::VectorXd& x, double volts) {
  const double gr = m.params().gear_ratio;
  RobotState s;
  s.tilt_rad = x[0];
  s.tilt_rate_rad_s = x[1];
  s.wheel_rad = x[2];
  s.wheel_rate_rad_s = x[3];
  s.motor_rad = gr * (x[2] - x[0]);
  s.motor_rate_rad_s = gr * (x[3] - x[1]);
  if (x.size() == 5) s.current_A = x[4];
  const RobotAccelerations a = m.accelerations(s, {volts, 0.0});
  Eigen::VectorXd d(x.size());
  d[0] = x[1];
  d[1] = a.tilt_rad_s2;
  d[2] = x[3];
  d[3] = a.wheel_rad_s2;
  if (x.size() == 5) {
    const RobotParams& p = m.params();
    d[4] =
        (volts - p.armature_resistance_ohm * x[4] - p.back_emf_V_s_per_rad * s.motor_rate_rad_s) /
        p.armature_inductance_H;
  }
  return d;
}

// Central differences at the origin.
std::pair<Eigen::MatrixXd, Eigen::VectorXd> jacobian(const RobotModel& m, int n) {
  const double h = 1e-6;
  Eigen::MatrixXd a(n, n);
  for (int j = 0; j < n; ++j) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
    e[j] = h;
    a.col(j) = (rigid_derivative(m, e, 0.0) - rigid_derivative(m, -e, 0.0)) / (2.0 * h);
  }
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd b =
      (rigid_derivative(m, zero, h) - rigid_derivative(m, zero, -h)) / (2.0 * h);
  return {a, b};
}

TEST(LinearModel, MatchesJacobianOfNonlinearModelWithAlgebraicCurrent) {
  RobotParams p = paper_robot();
  p.armature_inductance_H = 0.0;  // the design model's assumption, in the nonlinear model too
  const RobotModel m(p, BacklashModelKind::kNone);
  const auto [a, b] = jacobian(m, 4);
  const LinearModel lin = continuous_model(p);
  EXPECT_TRUE(lin.A.isApprox(a, 1e-6)) << "analytic\n" << lin.A << "\nnumerical\n" << a;
  EXPECT_TRUE(lin.B.isApprox(b, 1e-6)) << lin.B.transpose() << "\n" << b.transpose();
}

TEST(LinearModel, WithCurrentMatchesJacobianOfNonlinearModel) {
  const RobotParams p = paper_robot();
  const RobotModel m(p, BacklashModelKind::kNone);
  const auto [a, b] = jacobian(m, 5);
  const LinearModelWithCurrent lin = continuous_model_with_current(p);
  EXPECT_TRUE(lin.A.isApprox(a, 1e-6)) << "analytic\n" << lin.A << "\nnumerical\n" << a;
  EXPECT_TRUE(lin.B.isApprox(b, 1e-6));
}

TEST(LinearModel, ZeroOrderHoldMatchesFineIntegration) {
  const LinearModel c = continuous_model(paper_robot());
  const double dt = 0.001;
  const LinearModel d = discretize(c, dt);
  // Integrate x' = A x + B u with u held, 10^4 RK4 steps, from each unit state and for u = 1.
  auto integrate = [&](StateVector x, double u) {
    const int n = 10000;
    const double h = dt / n;
    auto f = [&](const StateVector& y) -> StateVector { return c.A * y + c.B * u; };
    for (int i = 0; i < n; ++i) {
      const StateVector k1 = f(x), k2 = f(x + 0.5 * h * k1), k3 = f(x + 0.5 * h * k2),
                        k4 = f(x + h * k3);
      x += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    return x;
  };
  for (int j = 0; j < 4; ++j) {
    EXPECT_TRUE(d.A.col(j).isApprox(integrate(StateVector::Unit(j), 0.0), 1e-10)) << j;
  }
  EXPECT_TRUE(d.B.isApprox(integrate(StateVector::Zero(), 1.0), 1e-10));
}

}  // namespace
}  // namespace balancer
