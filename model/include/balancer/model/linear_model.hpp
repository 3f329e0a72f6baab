#pragma once
// Linear model of the robot at the upright equilibrium with the gear in contact (eq. 1).
// State x = [tilt, tilt_rate, wheel, wheel_rate] (rad, rad/s; wheel angle absolute, i.e. the
// distance rolled over the radius), input u = armature voltage of each motor (V).

#include <Eigen/Dense>

#include "balancer/model/robot_params.hpp"

namespace balancer {

using StateVector = Eigen::Matrix<double, 4, 1>;
using StateMatrix = Eigen::Matrix<double, 4, 4>;
using InputVector = Eigen::Matrix<double, 4, 1>;
using GainRow = Eigen::Matrix<double, 1, 4>;

/// Continuous (A, B) with the armature inductance neglected (i = (V - Ke*w_motor)/Ra): the
/// electrical time constant La/Ra = 1.35 ms is of the order of the 1 ms period and the robot has
/// no current sensor, so the design model carries no current state.
struct LinearModel {
  StateMatrix A;
  InputVector B;
};
[[nodiscard]] LinearModel continuous_model(const RobotParams& p);

/// The same linearisation with the armature current as a fifth state x = [..., i] (A).
struct LinearModelWithCurrent {
  Eigen::Matrix<double, 5, 5> A;
  Eigen::Matrix<double, 5, 1> B;
};
[[nodiscard]] LinearModelWithCurrent continuous_model_with_current(const RobotParams& p);

/// Zero-order-hold discretisation x[k+1] = Ad x[k] + Bd u[k] (exact, via the matrix exponential).
[[nodiscard]] LinearModel discretize(const LinearModel& continuous, double period_s);

}  // namespace balancer
