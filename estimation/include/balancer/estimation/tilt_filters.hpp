#pragma once
// Tilt angle and rate from an accelerometer and a gyro mounted on the body.
// IMU axes: x forward (normal to the body), z up along the body; the gyro measures d(tilt)/dt.

#include <Eigen/Dense>

namespace balancer {

/// Tilt seen by the accelerometer alone: atan2(-f_x, f_z) of the specific force (m/s^2).
[[nodiscard]] double accel_tilt_rad(double accel_x_mps2, double accel_z_mps2) noexcept;

/// The specific force with the IMU's own acceleration removed. The IMU at height h on the body
/// accelerates by (world x forward, y up)
///   a = (r*w'' + h*(cos(p)*p'' - sin(p)*p'^2), -h*(sin(p)*p'' + cos(p)*p'^2));
/// expressed in the IMU axes and subtracted, what remains is gravity. axle_accel_mps2 is r*w''.
struct SpecificForce {
  double x_mps2 = 0.0;
  double z_mps2 = 0.0;
};
[[nodiscard]] SpecificForce without_imu_motion(double accel_x_mps2, double accel_z_mps2,
                                               double tilt_rad, double tilt_rate_rad_s,
                                               double tilt_accel_rad_s2, double axle_accel_mps2,
                                               double imu_height_m) noexcept;

struct TiltEstimate {
  double tilt_rad = 0.0;
  double tilt_rate_rad_s = 0.0;
  double gyro_bias_rad_s = 0.0;
};

/// Complementary filter: tilt = a*(tilt + gyro*dt) + (1 - a)*accel_tilt, a = tau/(tau + dt).
class ComplementaryFilter {
 public:
  ComplementaryFilter(double time_constant_s, double period_s);  ///< throws on values <= 0
  /// Realtime.
  TiltEstimate update(double accel_x_mps2, double accel_z_mps2, double gyro_rad_s) noexcept;
  void reset() noexcept { initialised_ = false; }

 private:
  double a_;
  double dt_;
  double tilt_ = 0.0;
  bool initialised_ = false;
};

struct TiltKalmanParams {
  double period_s = 0.001;
  double gyro_noise_rad_s = 0.007;        ///< white noise of one gyro sample (std)
  double bias_random_walk_rad_s2 = 1e-4;  ///< std of the bias drift per sqrt(s)
  double accel_tilt_noise_rad = 0.05;     ///< std of accel_tilt, including motion effects
  double initial_bias_std_rad_s = 0.05;
  /// Skip the accelerometer correction when | |f| - g | exceeds this (m/s^2): the body is
  /// accelerating and the accelerometer does not see gravity alone. 0 disables the gate.
  double accel_gate_mps2 = 0.0;
  double gravity_mps2 = 9.81;
};

/// Two-state Kalman filter, x = [tilt, gyro_bias]: predicted with the gyro, corrected by the
/// accelerometer's tilt. Fixed-size, allocation-free.
class TiltKalman {
 public:
  explicit TiltKalman(const TiltKalmanParams& p);  ///< throws on non-positive parameters
  /// Realtime.
  TiltEstimate update(double accel_x_mps2, double accel_z_mps2, double gyro_rad_s) noexcept;
  void reset() noexcept;
  /// Realtime. Continue from this tilt and bias (another filter's), with the covariance kept.
  void reseed(double tilt_rad, double gyro_bias_rad_s) noexcept;
  [[nodiscard]] const Eigen::Matrix2d& covariance() const noexcept { return P_; }
  /// Accelerometer corrections skipped by the gate since construction or reset.
  [[nodiscard]] unsigned long gated_updates() const noexcept { return gated_; }

 private:
  TiltKalmanParams p_;
  Eigen::Vector2d x_ = Eigen::Vector2d::Zero();
  Eigen::Matrix2d P_ = Eigen::Matrix2d::Zero();
  Eigen::Matrix2d Qd_ = Eigen::Matrix2d::Zero();
  bool initialised_ = false;
  unsigned long gated_ = 0;
};

/// Motor velocity from a quantised angle: a second-order tracking observer (PLL form).
/// pos' = vel + 2w*e, vel' = w^2*e with e = measured - pos. Bounded at any speed: no division
/// by the time between counts, and counts that stop arriving drive the velocity to 0.
class EncoderVelocity {
 public:
  EncoderVelocity(double bandwidth_rad_s, double period_s);  ///< throws on values <= 0
  /// Realtime. angle_rad is unwrapped (counts * 2*pi / counts_per_turn).
  double update(double angle_rad) noexcept;
  void reset() noexcept { initialised_ = false; }
  [[nodiscard]] double position_rad() const noexcept { return pos_; }
  [[nodiscard]] double velocity_rad_s() const noexcept { return vel_; }

 private:
  double kp_;
  double ki_;
  double dt_;
  double pos_ = 0.0;
  double vel_ = 0.0;
  bool initialised_ = false;
};

}  // namespace balancer
