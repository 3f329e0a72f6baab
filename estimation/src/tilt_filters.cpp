#include "balancer/estimation/tilt_filters.hpp"

#include <cmath>
#include <stdexcept>

namespace balancer {

double accel_tilt_rad(double accel_x_mps2, double accel_z_mps2) noexcept {
  return std::atan2(-accel_x_mps2, accel_z_mps2);
}

ComplementaryFilter::ComplementaryFilter(double time_constant_s, double period_s)
    : a_(time_constant_s / (time_constant_s + period_s)), dt_(period_s) {
  if (!(time_constant_s > 0.0) || !(period_s > 0.0)) {
    throw std::invalid_argument("ComplementaryFilter: time constant and period must be > 0");
  }
}

TiltEstimate ComplementaryFilter::update(double ax, double az, double gyro) noexcept {
  const double measured = accel_tilt_rad(ax, az);
  if (!initialised_) {
    tilt_ = measured;
    initialised_ = true;
  } else {
    tilt_ = a_ * (tilt_ + gyro * dt_) + (1.0 - a_) * measured;
  }
  return {tilt_, gyro, 0.0};
}

SpecificForce without_imu_motion(double ax, double az, double p, double pd, double tilt_accel,
                                 double axle_accel, double h) noexcept {
  const double c = std::cos(p);
  const double sn = std::sin(p);
  const double wx = axle_accel + h * (c * tilt_accel - sn * pd * pd);
  const double wy = -h * (sn * tilt_accel + c * pd * pd);
  return {ax - (wx * c - wy * sn), az - (wx * sn + wy * c)};
}

TiltKalman::TiltKalman(const TiltKalmanParams& p) : p_(p) {
  if (!(p.period_s > 0.0) || !(p.gyro_noise_rad_s > 0.0) || !(p.bias_random_walk_rad_s2 > 0.0) ||
      !(p.accel_tilt_noise_rad > 0.0) || !(p.initial_bias_std_rad_s > 0.0)) {
    throw std::invalid_argument("TiltKalman: period and all noise levels must be > 0");
  }
  if (p.accel_gate_mps2 < 0.0) throw std::invalid_argument("TiltKalman: accel gate must be >= 0");
  const double dt = p.period_s;
  // Gyro white noise integrates into the tilt; the bias is a random walk.
  Qd_(0, 0) = p.gyro_noise_rad_s * p.gyro_noise_rad_s * dt * dt;
  Qd_(1, 1) = p.bias_random_walk_rad_s2 * p.bias_random_walk_rad_s2 * dt;
  reset();
}

void TiltKalman::reset() noexcept {
  x_.setZero();
  P_.setZero();
  P_(1, 1) = p_.initial_bias_std_rad_s * p_.initial_bias_std_rad_s;
  initialised_ = false;
  gated_ = 0;
}

void TiltKalman::reseed(double tilt_rad, double gyro_bias_rad_s) noexcept {
  // The covariance is kept: let in as one accelerometer reading's worth, the accelerometer (its
  // compensation still settling after the switch) pulled this filter 0.4 rad off in 50 ms.
  if (!initialised_) P_(0, 0) = p_.accel_tilt_noise_rad * p_.accel_tilt_noise_rad;
  initialised_ = true;
  x_ << tilt_rad, gyro_bias_rad_s;
}

TiltEstimate TiltKalman::update(double ax, double az, double gyro) noexcept {
  const double measured = accel_tilt_rad(ax, az);
  const double dt = p_.period_s;
  if (!initialised_) {
    x_(0) = measured;
    P_(0, 0) = p_.accel_tilt_noise_rad * p_.accel_tilt_noise_rad;
    initialised_ = true;
  } else {
    // Predict: tilt += (gyro - bias)*dt.
    Eigen::Matrix2d F;
    F << 1.0, -dt, 0.0, 1.0;
    x_(0) += (gyro - x_(1)) * dt;
    P_ = F * P_ * F.transpose() + Qd_;
  }
  if (p_.accel_gate_mps2 > 0.0 &&
      std::abs(std::hypot(ax, az) - p_.gravity_mps2) > p_.accel_gate_mps2) {
    ++gated_;
    return {x_(0), gyro - x_(1), x_(1)};
  }
  // Correct with the accelerometer tilt, H = [1 0].
  const double s = P_(0, 0) + p_.accel_tilt_noise_rad * p_.accel_tilt_noise_rad;
  const Eigen::Vector2d k = P_.col(0) / s;
  x_ += k * (measured - x_(0));
  const Eigen::Matrix2d ikh = Eigen::Matrix2d::Identity() - k * Eigen::RowVector2d(1.0, 0.0);
  P_ = ikh * P_;
  P_ = 0.5 * (P_ + P_.transpose()).eval();  // keep it symmetric against rounding
  return {x_(0), gyro - x_(1), x_(1)};
}

EncoderVelocity::EncoderVelocity(double bandwidth_rad_s, double period_s)
    : kp_(2.0 * bandwidth_rad_s), ki_(bandwidth_rad_s * bandwidth_rad_s), dt_(period_s) {
  if (!(bandwidth_rad_s > 0.0) || !(period_s > 0.0)) {
    throw std::invalid_argument("EncoderVelocity: bandwidth and period must be > 0");
  }
  if (bandwidth_rad_s * period_s > 0.5) {
    throw std::invalid_argument(
        "EncoderVelocity: bandwidth*period must be <= 0.5 for a stable observer");
  }
}

double EncoderVelocity::update(double angle_rad) noexcept {
  if (!initialised_) {
    pos_ = angle_rad;
    vel_ = 0.0;
    initialised_ = true;
    return vel_;
  }
  pos_ += vel_ * dt_;
  const double e = angle_rad - pos_;
  pos_ += kp_ * dt_ * e;
  vel_ += ki_ * dt_ * e;
  return vel_;
}

}  // namespace balancer
