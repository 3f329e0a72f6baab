#include "balancer/estimation/load_observer.hpp"

#include <cmath>
#include <stdexcept>

namespace balancer {

AxleMomentumModel axle_momentum_model(const RobotParams& p) noexcept {
  const double n = p.motor_count;
  const double r = p.wheel_radius_m;
  AxleMomentumModel m;
  m.rotor_kgm2 = n * p.rotor_inertia_kgm2();
  m.coupling_kgm2 = p.body_mass_kg * r * p.com_height_m;
  m.tilt_rate_kgm2 = p.body_mass_kg * p.com_height_m * p.com_height_m + p.body_inertia_kgm2 +
                     m.rotor_kgm2 + m.coupling_kgm2;
  m.wheel_rate_kgm2 =
      m.coupling_kgm2 + (n * p.wheel_mass_kg + p.body_mass_kg) * r * r + n * p.wheel_inertia_kgm2;
  m.gravity_Nm = p.body_mass_kg * p.gravity_mps2 * p.com_height_m;
  return m;
}

namespace {

// The coefficients at a tilt: the coupling term carries cos(p). Taken at |p| <= 90 deg (a robot
// beyond is lying down), which keeps a_w >= (n mw + mp) r^2 + n Jw > 0 for the divisions.
struct Coefficients {
  double tilt_rate;
  double wheel_rate;
};
Coefficients coefficients(const AxleMomentumModel& m, double tilt) noexcept {
  const double dc = m.coupling_kgm2 * (std::max(std::cos(tilt), 0.0) - 1.0);
  return {m.tilt_rate_kgm2 + dc, m.wheel_rate_kgm2 + dc};
}

// The encoder's momentum, low-passed with this time constant, is where H starts from (after a
// reseed, and whenever the robot is not driven): one raw sample, taken while another controller
// rattles the gear at 30 Hz, carries the rotor's swing, up to 20 rad/s of wheel speed.
constexpr double kStartFilter_s = 0.1;

}  // namespace

double axle_momentum(const AxleMomentumModel& m, double tilt, double tilt_rate, double wheel_rate,
                     double motor_rate) noexcept {
  const Coefficients a = coefficients(m, tilt);
  return a.tilt_rate * tilt_rate + a.wheel_rate * wheel_rate + m.rotor_kgm2 * motor_rate;
}

LoadObserver::LoadObserver(const LoadObserverParams& p) : p_(p), kalman_(p.kalman) {
  if (!(p.period_s > 0.0) || !(p.gear_ratio > 0.0) || !(p.wheel_radius_m > 0.0)) {
    throw std::invalid_argument("LoadObserver: period, gear ratio and wheel radius must be > 0");
  }
  if (!(p.model.wheel_rate_kgm2 > 0.0) || !(p.model.tilt_rate_kgm2 > 0.0)) {
    throw std::invalid_argument("LoadObserver: the momentum model's inertias must be > 0");
  }
  if (p.motion_compensation_filter_s < 0.0) {
    throw std::invalid_argument("LoadObserver: motion compensation filter must be >= 0");
  }
  // Forward Euler of the corrections: stable for bandwidth * period < 1, meant for << 1.
  if (!(p.momentum_bandwidth_rad_s > 0.0) || !(p.wheel_bandwidth_rad_s > 0.0) ||
      p.momentum_bandwidth_rad_s * p.period_s >= 0.5 ||
      p.wheel_bandwidth_rad_s * p.period_s >= 0.5) {
    throw std::invalid_argument(
        "LoadObserver: momentum and wheel bandwidths must be > 0 and < 0.5 / period");
  }
}

void LoadObserver::reset() noexcept {
  kalman_.reset();
  e_ = LoadEstimate{};
  initialised_ = false;
  tilt_accel_ = 0.0;
  motor_accel_ = 0.0;
  gyro_bias_ = 0.0;
  encoder_momentum_lp_ = 0.0;
  have_encoder_momentum_ = false;
  previous_tilt_rate_ = 0.0;
  previous_motor_rate_ = 0.0;
}

void LoadObserver::reseed(double tilt_rad, double gyro_bias_rad_s) noexcept {
  kalman_.reseed(tilt_rad, gyro_bias_rad_s);
  initialised_ = false;  // the next update takes the encoder's wheel and (filtered) momentum
}

LoadEstimate LoadObserver::update(double ax, double az, double gyro, double motor_rad,
                                  double motor_rate, bool driving) noexcept {
  const AxleMomentumModel& m = p_.model;
  const double dt = p_.period_s;
  const bool compensate = p_.motion_compensation_filter_s > 0.0 && initialised_ && driving;
  if (compensate) {
    // The IMU's own acceleration, as StateEstimator::update removes it, with the axle's
    // acceleration from the momentum balance (pushes unknown). The rotor's term matters: while
    // the gear rattles, the body's angular acceleration is mostly the stator's reaction to it.
    const double p = e_.tilt_rad;
    const double pd = e_.tilt_rate_rad_s;
    const double sn = std::sin(p);
    const Coefficients a = coefficients(m, p);
    const double wheel_accel = (m.gravity_Nm * sn + m.coupling_kgm2 * sn * pd * pd -
                                a.tilt_rate * tilt_accel_ - m.rotor_kgm2 * motor_accel_) /
                               a.wheel_rate;
    const SpecificForce f = without_imu_motion(ax, az, p, pd, tilt_accel_,
                                               p_.wheel_radius_m * wheel_accel, p_.imu_height_m);
    ax = f.x_mps2;
    az = f.z_mps2;
  }
  const TiltEstimate tilt = kalman_.update(ax, az, gyro);
  gyro_bias_ = tilt.gyro_bias_rad_s;
  const double p = tilt.tilt_rad;
  const double pd = tilt.tilt_rate_rad_s;
  const double encoder_wheel = p + motor_rad / p_.gear_ratio;
  const double encoder_wheel_rate = pd + motor_rate / p_.gear_ratio;
  const double encoder_momentum = axle_momentum(m, p, pd, encoder_wheel_rate, motor_rate);
  encoder_momentum_lp_ = have_encoder_momentum_
                             ? encoder_momentum_lp_ + dt / (kStartFilter_s + dt) *
                                                          (encoder_momentum - encoder_momentum_lp_)
                             : encoder_momentum;
  have_encoder_momentum_ = true;
  const bool balance_holds = initialised_ && driving;
  if (balance_holds) {
    const double sn = std::sin(p);
    e_.momentum_Nms += dt * (m.gravity_Nm * sn - m.coupling_kgm2 * sn * pd * e_.wheel_rate_rad_s);
    e_.momentum_Nms += p_.momentum_bandwidth_rad_s * dt * (encoder_momentum - e_.momentum_Nms);
  } else {
    e_.momentum_Nms = encoder_momentum_lp_;
  }
  const Coefficients a = coefficients(m, p);
  e_.wheel_rate_rad_s =
      (e_.momentum_Nms - a.tilt_rate * pd - m.rotor_kgm2 * motor_rate) / a.wheel_rate;
  if (balance_holds) {
    e_.wheel_rad += dt * e_.wheel_rate_rad_s;
    e_.wheel_rad += p_.wheel_bandwidth_rad_s * dt * (encoder_wheel - e_.wheel_rad);
  } else {
    e_.wheel_rad = encoder_wheel;
  }
  if (initialised_ && p_.motion_compensation_filter_s > 0.0) {
    const double k = dt / (p_.motion_compensation_filter_s + dt);
    tilt_accel_ += k * ((pd - previous_tilt_rate_) / dt - tilt_accel_);
    motor_accel_ += k * ((motor_rate - previous_motor_rate_) / dt - motor_accel_);
  }
  previous_tilt_rate_ = pd;
  previous_motor_rate_ = motor_rate;
  e_.tilt_rad = p;
  e_.tilt_rate_rad_s = pd;
  initialised_ = true;
  return e_;
}

}  // namespace balancer
