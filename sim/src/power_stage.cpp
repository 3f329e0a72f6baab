#include "balancer/sim/power_stage.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace balancer {

PowerStage::PowerStage(const PowerStageParams& p) : p_(p) {
  if (p.pwm_bits < 1 || p.pwm_bits > 16 || p.adc_bits < 1 || p.adc_bits > 16) {
    throw std::invalid_argument("power stage: pwm_bits and adc_bits must be within 1..16");
  }
  if (!(p.battery_V > 0.0) || !(p.adc_full_scale_V >= p.battery_V)) {
    throw std::invalid_argument(
        "power stage: need battery_V > 0 and adc_full_scale_V >= battery_V");
  }
  pwm_steps_ = std::ldexp(1.0, p.pwm_bits) - 1.0;
  const double adc_steps = std::ldexp(1.0, p.adc_bits) - 1.0;
  measured_battery_V_ =
      std::round(p.battery_V / p.adc_full_scale_V * adc_steps) / adc_steps * p.adc_full_scale_V;
}

double PowerStage::duty(double requested_V) const noexcept {
  const double d = std::clamp(requested_V / measured_battery_V_, -1.0, 1.0);
  return std::round(d * pwm_steps_) / pwm_steps_;
}

double PowerStage::apply(double requested_V) const noexcept {
  return duty(requested_V) * p_.battery_V;
}

}  // namespace balancer
