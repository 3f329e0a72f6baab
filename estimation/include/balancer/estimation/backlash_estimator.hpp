#pragma once
// Backlash detection and estimation, sec. IV.D: a change of the motor's direction puts the drive
// in backlash mode; the gap still to cross is 2*alpha minus the motor travel since the reversal.

namespace balancer {

struct BacklashEstimatorParams {
  double gap_rad = 0.366;  ///< 2*alpha, motor side
  /// A reversal is declared once the motor is this far back from the furthest angle it reached
  /// (motor side). At least one encoder step, so that quantisation alone is no reversal.
  double reversal_hysteresis_rad = 0.0246;
};

struct BacklashEstimate {
  bool backlash_mode = false;
  double backlash_rad = 0.0;  ///< signed gap still to cross (sign = new direction), motor side
  int direction = 0;          ///< +1 / -1: the way the motor is turning; 0 before any motion
  double reversal_angle_rad = 0.0;  ///< where the last reversal turned
};

/// Works on the motor angle relative to the body (the encoder sits on the motor). The reversal
/// is found from the position itself, not from a velocity estimate: a filtered velocity lags by
/// tens of degrees at the 30-40 Hz of the backlash oscillation, and by then the gap is crossed.
class BacklashEstimator {
 public:
  explicit BacklashEstimator(const BacklashEstimatorParams& p);  ///< throws on bad values
  /// Realtime.
  BacklashEstimate update(double motor_angle_rad) noexcept;
  void reset() noexcept;

 private:
  BacklashEstimatorParams p_;
  BacklashEstimate e_;
  bool started_ = false;
  double extreme_rad_ = 0.0;  ///< furthest angle in the current direction (the start, at first)
};

}  // namespace balancer
