#include "balancer/sim/sensors.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace balancer {

double quantize(double value, double lsb, double range) noexcept {
  return std::clamp(std::round(value / lsb) * lsb, -range, range);
}

SensorModel::SensorModel(const SensorParams& p, std::uint64_t seed)
    : p_(p), rng_(seed), encoder_step_rad_(2.0 * std::numbers::pi / p.encoder_counts_per_turn) {
  if (!(p.accel_lsb_mps2 > 0.0) || !(p.gyro_lsb_rad_s > 0.0) || p.encoder_counts_per_turn < 1 ||
      !(p.accel_range_mps2 > 0.0) || !(p.gyro_range_rad_s > 0.0)) {
    throw std::invalid_argument(
        "sensor model: quantisation steps, ranges and encoder counts must be > 0");
  }
  if (p.accel_noise_std_mps2 < 0.0 || p.gyro_noise_std_rad_s < 0.0) {
    throw std::invalid_argument("sensor model: noise levels must be >= 0");
  }
}

std::pair<double, double> SensorModel::specific_force(const RobotState& s,
                                                      const RobotAccelerations& a, double r,
                                                      double h, double g) noexcept {
  // IMU at (r*theta_w + h*sin(p), h*cos(p)); world x forward, y up. Its acceleration minus gravity,
  // seen in the body axes x_b = (cos p, -sin p), z_b = (sin p, cos p).
  const double p = s.tilt_rad;
  const double pd = s.tilt_rate_rad_s;
  const double c = std::cos(p);
  const double sn = std::sin(p);
  const double ax = r * a.wheel_rad_s2 + h * (c * a.tilt_rad_s2 - sn * pd * pd);
  const double ay = -h * (sn * a.tilt_rad_s2 + c * pd * pd) + g;
  return {ax * c - ay * sn, ax * sn + ay * c};
}

Measurements SensorModel::sample(const RobotState& s, const RobotAccelerations& a,
                                 const RobotParams& robot) noexcept {
  const auto [fx, fz] =
      specific_force(s, a, robot.wheel_radius_m, robot.imu_height_m, robot.gravity_mps2);
  Measurements m;
  m.accel_x_mps2 = quantize(fx + p_.accel_bias_x_mps2 + p_.accel_noise_std_mps2 * unit_(rng_),
                            p_.accel_lsb_mps2, p_.accel_range_mps2);
  m.accel_z_mps2 = quantize(fz + p_.accel_bias_z_mps2 + p_.accel_noise_std_mps2 * unit_(rng_),
                            p_.accel_lsb_mps2, p_.accel_range_mps2);
  m.gyro_rad_s =
      quantize(s.tilt_rate_rad_s + p_.gyro_bias_rad_s + p_.gyro_noise_std_rad_s * unit_(rng_),
               p_.gyro_lsb_rad_s, p_.gyro_range_rad_s);
  // An incremental encoder reports the cell it is in.
  m.motor_angle_rad = std::floor(s.motor_rad / encoder_step_rad_) * encoder_step_rad_;
  return m;
}

}  // namespace balancer
