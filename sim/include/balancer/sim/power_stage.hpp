#pragma once
// The paper's power path: 12 V battery, H-bridge driven by an 8-bit PWM, and the battery voltage
// read by the MCU's 10-bit ADC to turn a voltage request into a duty cycle (duty = u / V_battery).

namespace balancer {

struct PowerStageParams {
  double battery_V = 12.0;
  int pwm_bits = 8;  ///< duty magnitude in 2^bits - 1 steps, sign = bridge direction
  int adc_bits = 10;
  double adc_full_scale_V = 15.0;  ///< battery voltage at the ADC's top code (divider included)
};

class PowerStage {
 public:
  explicit PowerStage(const PowerStageParams& p);  ///< throws on bits outside 1..16 or V <= 0
  /// Realtime. The armature voltage that a request produces: limited by the battery, quantised
  /// by the ADC's view of the battery and by the PWM.
  [[nodiscard]] double apply(double requested_V) const noexcept;
  [[nodiscard]] double duty(double requested_V) const noexcept;
  [[nodiscard]] double measured_battery_V() const noexcept { return measured_battery_V_; }

 private:
  PowerStageParams p_;
  double pwm_steps_;
  double measured_battery_V_;
};

}  // namespace balancer
