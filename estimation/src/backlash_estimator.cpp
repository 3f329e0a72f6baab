#include "balancer/estimation/backlash_estimator.hpp"

#include <algorithm>
#include <stdexcept>

namespace balancer {

BacklashEstimator::BacklashEstimator(const BacklashEstimatorParams& p) : p_(p) {
  if (!(p.gap_rad > 0.0))
    throw std::invalid_argument("BacklashEstimator: gap (2*alpha) must be > 0");
  if (!(p.reversal_hysteresis_rad > 0.0) || !(p.reversal_hysteresis_rad < p.gap_rad)) {
    throw std::invalid_argument("BacklashEstimator: need 0 < reversal hysteresis < gap");
  }
}

void BacklashEstimator::reset() noexcept {
  e_ = BacklashEstimate{};
  started_ = false;
  extreme_rad_ = 0.0;
}

BacklashEstimate BacklashEstimator::update(double angle) noexcept {
  if (!started_) {
    started_ = true;
    extreme_rad_ = angle;
    return e_;
  }
  const double h = p_.reversal_hysteresis_rad;
  if (e_.direction == 0) {
    // Before the first motion the side of the gear is unknown: start in contact with the first
    // direction seen.
    if (angle > extreme_rad_ + h) e_.direction = 1;
    if (angle < extreme_rad_ - h) e_.direction = -1;
    if (e_.direction != 0) extreme_rad_ = angle;
    return e_;
  }
  const int d = e_.direction;
  if (d * (angle - extreme_rad_) > 0.0) {
    extreme_rad_ = angle;  // still going the same way
  } else if (d * (extreme_rad_ - angle) > h) {
    e_.direction = -d;  // reversal: the teeth leave one flank for the other
    e_.backlash_mode = true;
    e_.reversal_angle_rad = extreme_rad_;
    extreme_rad_ = angle;
  }
  if (e_.backlash_mode) {
    const double remaining = p_.gap_rad - e_.direction * (angle - e_.reversal_angle_rad);
    if (remaining <= 0.0) {
      e_.backlash_mode = false;
      e_.backlash_rad = 0.0;
    } else {
      e_.backlash_rad = e_.direction * std::min(remaining, p_.gap_rad);
    }
  }
  return e_;
}

}  // namespace balancer
