#include "balancer/estimation/state_estimator.hpp"

#include <cmath>
#include <stdexcept>

namespace balancer {

StateEstimator::StateEstimator(const StateEstimatorParams& p)
    : p_(p),
      kalman_(p.kalman),
      complementary_(p.complementary_time_constant_s, p.period_s),
      encoder_(p.encoder_bandwidth_rad_s, p.period_s),
      backlash_(p.backlash),
      load_(p.load) {
  if (!(p.gear_ratio > 0.0)) throw std::invalid_argument("StateEstimator: gear ratio must be > 0");
  if (p.motion_compensation_filter_s < 0.0 || !(p.wheel_radius_m > 0.0)) {
    throw std::invalid_argument(
        "StateEstimator: need motion compensation filter >= 0, wheel radius > 0");
  }
}

void StateEstimator::reset() noexcept {
  gated_before_reset_ += kalman_.gated_updates();
  load_gated_before_reset_ += load_.gated_updates();
  kalman_.reset();
  complementary_.reset();
  encoder_.reset();
  backlash_.reset();
  load_.reset();
  have_previous_ = false;
  last_tilt_ = TiltEstimate{};
  wheel_accel_ = 0.0;
  tilt_accel_ = 0.0;
}

void StateEstimator::reseed_load() noexcept {
  // The complementary filter estimates no bias: the load side keeps its own.
  load_.reseed(last_tilt_.tilt_rad, p_.tilt_filter == TiltFilterKind::kKalman
                                        ? last_tilt_.gyro_bias_rad_s
                                        : load_.gyro_bias_rad_s());
}

EstimatedState StateEstimator::update(const Measurements& m, bool driving) noexcept {
  // The IMU's own acceleration, from last cycle's estimates, removed: what remains is gravity.
  double ax = m.accel_x_mps2;
  double az = m.accel_z_mps2;
  if (p_.motion_compensation_filter_s > 0.0 && have_previous_) {
    const SpecificForce f =
        without_imu_motion(ax, az, previous_tilt_, previous_tilt_rate_, tilt_accel_,
                           p_.wheel_radius_m * wheel_accel_, p_.imu_height_m);
    ax = f.x_mps2;
    az = f.z_mps2;
  }
  const TiltEstimate tilt = p_.tilt_filter == TiltFilterKind::kKalman
                                ? kalman_.update(ax, az, m.gyro_rad_s)
                                : complementary_.update(ax, az, m.gyro_rad_s);
  last_tilt_ = tilt;
  EstimatedState s;
  s.tilt_rad = tilt.tilt_rad;
  s.tilt_rate_rad_s = tilt.tilt_rate_rad_s;
  s.gyro_bias_rad_s = tilt.gyro_bias_rad_s;
  s.motor_rate_rad_s = encoder_.update(m.motor_angle_rad);
  s.motor_rad = encoder_.position_rad();
  s.wheel_rad = s.tilt_rad + s.motor_rad / p_.gear_ratio;
  s.wheel_rate_rad_s = s.tilt_rate_rad_s + s.motor_rate_rad_s / p_.gear_ratio;
  s.backlash = backlash_.update(m.motor_angle_rad);
  s.load = load_.update(m.accel_x_mps2, m.accel_z_mps2, m.gyro_rad_s, s.motor_rad,
                        s.motor_rate_rad_s, driving);

  if (p_.motion_compensation_filter_s > 0.0) {
    if (have_previous_) {
      // First-order low-pass of the backward difference.
      const double a = p_.period_s / (p_.motion_compensation_filter_s + p_.period_s);
      wheel_accel_ +=
          a * ((s.wheel_rate_rad_s - previous_wheel_rate_) / p_.period_s - wheel_accel_);
      tilt_accel_ += a * ((s.tilt_rate_rad_s - previous_tilt_rate_) / p_.period_s - tilt_accel_);
    }
    previous_wheel_rate_ = s.wheel_rate_rad_s;
    previous_tilt_rate_ = s.tilt_rate_rad_s;
    previous_tilt_ = s.tilt_rad;
    have_previous_ = true;
  }
  return s;
}

}  // namespace balancer
