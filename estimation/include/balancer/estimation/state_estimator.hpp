#pragma once
// Measurements -> the state the controllers use: tilt filter + encoder velocity + backlash.

#include <cstdint>

#include "balancer/estimation/backlash_estimator.hpp"
#include "balancer/estimation/load_observer.hpp"
#include "balancer/estimation/tilt_filters.hpp"

namespace balancer {

/// One control period's measurements, in physical units (the drivers convert raw frames).
struct Measurements {
  double accel_x_mps2 = 0.0;
  double accel_z_mps2 = 9.81;
  double gyro_rad_s = 0.0;
  double motor_angle_rad = 0.0;  ///< unwrapped, relative to the body, motor side
};

enum class TiltFilterKind { kKalman, kComplementary };

struct StateEstimatorParams {
  double period_s = 0.001;
  double gear_ratio = 18.0;
  TiltFilterKind tilt_filter = TiltFilterKind::kKalman;
  TiltKalmanParams kalman;
  double complementary_time_constant_s = 0.5;
  double encoder_bandwidth_rad_s = 150.0;
  BacklashEstimatorParams backlash;
  /// Accelerometer motion compensation: subtract the IMU's own acceleration, estimated from the
  /// differentiated wheel and tilt rates (low-passed with this time constant), before the tilt
  /// filter sees it. 0 disables it. Without it, the axle's acceleration r*w'' reads as tilt.
  double motion_compensation_filter_s = 0.01;
  double wheel_radius_m = 0.05;
  double imu_height_m = 0.1;
  /// The load-side estimate (load_observer.hpp), computed alongside for the load-lqr controller.
  LoadObserverParams load;
};

struct EstimatedState {
  double tilt_rad = 0.0;
  double tilt_rate_rad_s = 0.0;
  double gyro_bias_rad_s = 0.0;
  double motor_rad = 0.0;  ///< filtered motor angle (motor side)
  double motor_rate_rad_s = 0.0;
  double wheel_rad = 0.0;  ///< tilt + motor/Gr: the wheel, assuming the gear in contact
  double wheel_rate_rad_s = 0.0;
  BacklashEstimate backlash;
  LoadEstimate load;  ///< tilt and wheel from the load side of the gear (load_observer.hpp)
};

class StateEstimator {
 public:
  explicit StateEstimator(const StateEstimatorParams& p);  ///< throws on bad parameters
  /// Realtime. `driving`: the motors were driven by a controller in the last period (the
  /// load-side estimate assumes nothing else holds the robot then; load_observer.hpp).
  EstimatedState update(const Measurements& m, bool driving) noexcept;
  void reset() noexcept;
  /// Realtime. The load-side estimate starts again from this estimator's last tilt and bias
  /// (LoadObserver::reseed): on a switch to the controller that uses it.
  void reseed_load() noexcept;
  /// Accelerometer corrections the tilt Kalman filter's gate skipped, resets included.
  [[nodiscard]] std::uint64_t gated_updates() const noexcept {
    return gated_before_reset_ + kalman_.gated_updates();
  }
  /// The same of the load-side estimate's tilt filter.
  [[nodiscard]] std::uint64_t load_gated_updates() const noexcept {
    return load_gated_before_reset_ + load_.gated_updates();
  }

 private:
  StateEstimatorParams p_;
  TiltKalman kalman_;
  ComplementaryFilter complementary_;
  EncoderVelocity encoder_;
  BacklashEstimator backlash_;
  LoadObserver load_;
  // motion compensation state (rates of the previous cycle and their filtered derivatives)
  bool have_previous_ = false;
  double previous_wheel_rate_ = 0.0;
  double previous_tilt_rate_ = 0.0;
  double wheel_accel_ = 0.0;
  double tilt_accel_ = 0.0;
  double previous_tilt_ = 0.0;
  std::uint64_t gated_before_reset_ = 0;
  std::uint64_t load_gated_before_reset_ = 0;
  TiltEstimate last_tilt_;
};

}  // namespace balancer
