#pragma once
// The wheel estimated from the load side of the gear: what the body's momentum says, not what the
// motor's encoder says.
//
// The encoder sits on the motor. The motor turns freely while the gear crosses its gap and rings on
// the shaft in contact, so tilt + motor/Gr, the wheel the LQR is given by the StateEstimator,
// carries the rotor's own motion. Fed back with the LQR's wheel-speed gain (7.3 V per rad/s of
// wheel, i.e. 0.4 V per rad/s of motor, 15 times the back-EMF constant) it is negative damping of
// the rotor: the 30 Hz limit cycle of docs/results.md.
//
// The observer uses a quantity the rotor cannot move: the angular momentum of body, wheels and
// rotors about the axle. Summing the tilt and wheel rows of the model's Lagrange equations
// (sim/robot_model.hpp) cancels the gear torque and the motor torque, which are internal:
//   H = a_p p' + a_w w' + n Jr m',     dH/dt = mp g lg sin(p) + (pushes) - mp r lg sin(p) p' w'
// with a_p = mp lg^2 + Jp + n Jr + mp r lg cos p, a_w = mp r lg cos p + (n mw + mp) r^2 + n Jw.
// The balance holds while nothing outside the robot but gravity and pushes acts on it, which the
// observer cannot tell: `driving` says the motors drove it last period, so it is not being held
// (the warm-up holds it) or stopped. While `driving` is false the observer follows the encoder.
// H is predicted from the tilt, corrected slowly (momentum_bandwidth_rad_s) towards the encoder's
// value (right only with the teeth in contact), and the wheel speed solved from it. The wheel angle
// integrates that speed, pulled towards the encoder's at wheel_bandwidth_rad_s.
//
// The tilt comes from a tilt Kalman filter of its own whose accelerometer is compensated for the
// axle's acceleration taken from the same momentum balance,
//   a_w w'' = mp g lg sin p + mp r lg sin p p'^2 - a_p p'' - n Jr m'',
// not from the differentiated wheel (which, in a wide gap, drove the tilt estimate 0.37 rad off).

#include "balancer/estimation/tilt_filters.hpp"
#include "balancer/model/robot_params.hpp"

namespace balancer {

/// The momentum balance's coefficients, from the robot's parameters (upright, cos p = 1).
struct AxleMomentumModel {
  double tilt_rate_kgm2 = 0.0;   ///< a_p
  double wheel_rate_kgm2 = 0.0;  ///< a_w
  double rotor_kgm2 = 0.0;       ///< n Jr (rotor inertia about its own axis, all drives)
  double gravity_Nm = 0.0;       ///< mp g lg: the gravity torque is gravity_Nm * sin(tilt)
  double coupling_kgm2 = 0.0;    ///< mp r lg (the cos p and velocity terms)
};
[[nodiscard]] AxleMomentumModel axle_momentum_model(const RobotParams& p) noexcept;
/// H for a state (the motor rate relative to the body, motor side).
[[nodiscard]] double axle_momentum(const AxleMomentumModel& m, double tilt_rad,
                                   double tilt_rate_rad_s, double wheel_rate_rad_s,
                                   double motor_rate_rad_s) noexcept;

struct LoadObserverParams {
  double period_s = 0.001;
  double gear_ratio = 18.0;
  AxleMomentumModel model;
  TiltKalmanParams kalman;
  double wheel_radius_m = 0.05;
  double imu_height_m = 0.1;
  double motion_compensation_filter_s = 0.01;  ///< of the tilt acceleration; 0: no compensation
  double momentum_bandwidth_rad_s = 1.0;       ///< how fast H follows the encoder's value
  double wheel_bandwidth_rad_s = 2.0;          ///< how fast the wheel angle follows the encoder's
};

struct LoadEstimate {
  double tilt_rad = 0.0;
  double tilt_rate_rad_s = 0.0;
  double wheel_rad = 0.0;  ///< absolute, as EstimatedState::wheel_rad
  double wheel_rate_rad_s = 0.0;
  double momentum_Nms = 0.0;  ///< H
};

class LoadObserver {
 public:
  explicit LoadObserver(const LoadObserverParams& p);  ///< throws on bad values
  /// Realtime. The encoder's motor angle and rate (filtered, relative to the body, motor side);
  /// `driving`: the motors were driven by a controller in the last period.
  LoadEstimate update(double accel_x_mps2, double accel_z_mps2, double gyro_rad_s, double motor_rad,
                      double motor_rate_rad_s, bool driving) noexcept;
  void reset() noexcept;
  /// Realtime. Start again from another estimator's tilt and gyro bias, and from the encoder's
  /// wheel and momentum: what a switch to the load-side controller does, since this observer's
  /// tilt is not to be trusted after another controller made the gear rattle (its momentum
  /// balance does not see the rattle's 30 Hz accelerations through its filters).
  void reseed(double tilt_rad, double gyro_bias_rad_s) noexcept;
  /// Its tilt filter's gyro bias (to keep it through a reseed from a filter that has none).
  [[nodiscard]] double gyro_bias_rad_s() const noexcept { return gyro_bias_; }
  /// Accelerometer corrections its tilt filter's gate skipped since construction or reset.
  [[nodiscard]] unsigned long gated_updates() const noexcept { return kalman_.gated_updates(); }

 private:
  LoadObserverParams p_;
  TiltKalman kalman_;
  LoadEstimate e_;
  bool initialised_ = false;
  double tilt_accel_ = 0.0;   ///< low-passed derivative of the tilt rate
  double motor_accel_ = 0.0;  ///< and of the motor's
  double previous_tilt_rate_ = 0.0;
  double previous_motor_rate_ = 0.0;
  double gyro_bias_ = 0.0;
  double encoder_momentum_lp_ = 0.0;  ///< H from the encoder, low-passed: where H starts from
  bool have_encoder_momentum_ = false;
};

}  // namespace balancer
