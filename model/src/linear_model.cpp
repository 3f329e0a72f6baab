#include "balancer/model/linear_model.hpp"

#include <unsupported/Eigen/MatrixFunctions>

namespace balancer {
namespace {

// Reduced mass matrix of (tilt, wheel) with the motor angle tied to them by the rigid gear,
// theta_m = Gr*(theta_w - theta_p), linearised at tilt = 0. Derived from the same kinetic energy
// as sim/robot_model.cpp (Lagrange; the rotor turns at tilt_rate + motor_rate in the world).
Eigen::Matrix2d reduced_mass(const RobotParams& p) {
  const double n = p.motor_count;
  const double gr = p.gear_ratio;
  const double ir = n * p.rotor_inertia_kgm2();
  const double r = p.wheel_radius_m;
  const double mr = p.body_mass_kg * p.com_height_m * r;
  Eigen::Matrix2d m;
  m(0, 0) = p.body_mass_kg * p.com_height_m * p.com_height_m + p.body_inertia_kgm2 +
            ir * (1.0 - gr) * (1.0 - gr);
  m(0, 1) = mr + ir * gr * (1.0 - gr);
  m(1, 0) = m(0, 1);
  m(1, 1) =
      (n * p.wheel_mass_kg + p.body_mass_kg) * r * r + n * p.wheel_inertia_kgm2 + ir * gr * gr;
  return m;
}

}  // namespace

LinearModelWithCurrent continuous_model_with_current(const RobotParams& p) {
  const double n = p.motor_count;
  const double gr = p.gear_ratio;
  const Eigen::Matrix2d minv = reduced_mass(p).inverse();
  // Generalised forces on (tilt, wheel): gravity on tilt; motor torque n*Kt*i acts on the
  // relative angle theta_w - theta_p through the gear ([-Gr, Gr]); friction n*b on the motor speed.
  const Eigen::Vector2d gear(-gr, gr);
  const Eigen::Vector2d gravity_col =
      minv * Eigen::Vector2d(p.body_mass_kg * p.gravity_mps2 * p.com_height_m, 0.0);
  const Eigen::Vector2d current_col = minv * gear * (n * p.torque_constant_Nm_per_A);
  // d/d(relative speed) of the forces: -n*b*Gr^2 on the motor coordinate, mapped by `gear`.
  const Eigen::Vector2d friction_col = minv * gear * (-n * p.viscous_friction_Nm_s_per_rad * gr);

  LinearModelWithCurrent m;
  m.A.setZero();
  m.B.setZero();
  m.A(0, 1) = 1.0;
  m.A(2, 3) = 1.0;
  for (int row = 0; row < 2; ++row) {
    const int acc = 2 * row + 1;  // tilt_rate' or wheel_rate'
    m.A(acc, 0) = gravity_col(row);
    // relative speed = wheel_rate - tilt_rate
    m.A(acc, 1) = -friction_col(row);
    m.A(acc, 3) = friction_col(row);
    m.A(acc, 4) = current_col(row);
  }
  const double la = p.armature_inductance_H;
  m.A(4, 4) = -p.armature_resistance_ohm / la;
  m.A(4, 1) = p.back_emf_V_s_per_rad * gr / la;
  m.A(4, 3) = -p.back_emf_V_s_per_rad * gr / la;
  m.B(4) = 1.0 / la;
  return m;
}

LinearModel continuous_model(const RobotParams& p) {
  // La -> 0: i = (V - Ke*Gr*(wheel_rate - tilt_rate))/Ra, substituted into the current column.
  const double n = p.motor_count;
  const double gr = p.gear_ratio;
  const Eigen::Matrix2d minv = reduced_mass(p).inverse();
  const Eigen::Vector2d gear(-gr, gr);
  const double ra = p.armature_resistance_ohm;
  const Eigen::Vector2d gravity_col =
      minv * Eigen::Vector2d(p.body_mass_kg * p.gravity_mps2 * p.com_height_m, 0.0);
  const Eigen::Vector2d voltage_col = minv * gear * (n * p.torque_constant_Nm_per_A / ra);
  const double damping =
      n * gr *
      (p.torque_constant_Nm_per_A * p.back_emf_V_s_per_rad / ra + p.viscous_friction_Nm_s_per_rad);
  const Eigen::Vector2d damping_col = minv * gear * (-damping);

  LinearModel m;
  m.A.setZero();
  m.B.setZero();
  m.A(0, 1) = 1.0;
  m.A(2, 3) = 1.0;
  for (int row = 0; row < 2; ++row) {
    const int acc = 2 * row + 1;
    m.A(acc, 0) = gravity_col(row);
    m.A(acc, 1) = -damping_col(row);
    m.A(acc, 3) = damping_col(row);
    m.B(acc) = voltage_col(row);
  }
  return m;
}

LinearModel discretize(const LinearModel& c, double period_s) {
  Eigen::Matrix<double, 5, 5> aug = Eigen::Matrix<double, 5, 5>::Zero();
  aug.topLeftCorner<4, 4>() = c.A * period_s;
  aug.topRightCorner<4, 1>() = c.B * period_s;
  const Eigen::Matrix<double, 5, 5> e = aug.exp();
  return LinearModel{e.topLeftCorner<4, 4>(), e.topRightCorner<4, 1>()};
}

}  // namespace balancer
