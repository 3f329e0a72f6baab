#pragma once
// A cycle's estimate step: what the estimator is given, and what it may hand on.

#include <cmath>

#include "balancer/drivers/devices_config.hpp"
#include "balancer/drivers/j1939_imu_driver.hpp"
#include "balancer/estimation/state_estimator.hpp"

namespace balancer {

/// Realtime: the newest IMU sample (held if none arrived this cycle), with the mounting signs of
/// the devices section, and the encoder's motor angle (its sign applied already).
[[nodiscard]] inline Measurements measurements(const J1939Imu& imu, const DevicesConfig& dc,
                                               double motor_angle_rad) noexcept {
  Measurements m;
  m.accel_x_mps2 = dc.imu_forward_sign * imu.acceleration().longitudinal_mps2;
  m.accel_z_mps2 = dc.imu_up_sign * imu.acceleration().vertical_mps2;
  m.gyro_rad_s = dc.imu_pitch_rate_sign * imu.rate().pitch_rad_s;
  m.motor_angle_rad = motor_angle_rad;
  return m;
}

/// Realtime: every number of the estimate (both sides) is finite. A NaN or infinity never reaches
/// a frame, nor the controller.
[[nodiscard]] inline bool finite(const EstimatedState& e) noexcept {
  return std::isfinite(e.tilt_rad) && std::isfinite(e.tilt_rate_rad_s) &&
         std::isfinite(e.wheel_rad) && std::isfinite(e.wheel_rate_rad_s) &&
         std::isfinite(e.backlash.backlash_rad) && std::isfinite(e.load.tilt_rad) &&
         std::isfinite(e.load.tilt_rate_rad_s) && std::isfinite(e.load.wheel_rad) &&
         std::isfinite(e.load.wheel_rate_rad_s);
}

}  // namespace balancer
