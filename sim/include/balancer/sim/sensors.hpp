#pragma once
// Sensor models of the paper's parts: ADXL345 accelerometer, ITG-3200 gyro (both on the body),
// AM512B motor encoder. Each adds bias and white noise, then quantises and saturates like the part.

#include <random>

#include "balancer/estimation/state_estimator.hpp"
#include "balancer/sim/robot_model.hpp"

namespace balancer {

struct SensorParams {
  double accel_noise_std_mps2 = 0.04;
  double accel_bias_x_mps2 = 0.0;
  double accel_bias_z_mps2 = 0.0;
  double accel_lsb_mps2 = 0.0383;        ///< ADXL345 full resolution: 3.9 mg/LSB
  double accel_range_mps2 = 2.0 * 9.81;  ///< +-2 g
  double gyro_noise_std_rad_s = 0.0066;
  double gyro_bias_rad_s = 0.0;
  double gyro_lsb_rad_s = 0.0012141;  ///< ITG-3200: 14.375 LSB per deg/s
  double gyro_range_rad_s = 34.9;     ///< +-2000 deg/s
  int encoder_counts_per_turn = 512;  ///< AM512B
};

/// Quantise to a step (round to nearest) and saturate at +-range.
[[nodiscard]] double quantize(double value, double lsb, double range) noexcept;

class SensorModel {
 public:
  SensorModel(const SensorParams& p, std::uint64_t seed);  ///< throws on non-positive steps
  /// Realtime. What the sensors report for the state (accelerations from the model).
  Measurements sample(const RobotState& s, const RobotAccelerations& a,
                      const RobotParams& robot) noexcept;
  [[nodiscard]] const SensorParams& params() const noexcept { return p_; }
  /// The noise-free specific force at the IMU in IMU axes (x forward, z up the body), m/s^2.
  [[nodiscard]] static std::pair<double, double> specific_force(const RobotState& s,
                                                                const RobotAccelerations& a,
                                                                double wheel_radius_m,
                                                                double imu_height_m,
                                                                double gravity_mps2) noexcept;

 private:
  SensorParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};
  double encoder_step_rad_;
};

}  // namespace balancer
