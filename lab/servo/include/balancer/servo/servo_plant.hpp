#pragma once
// What a sampled servo or process loop sees of its plant: a measurement each sample, an input
// held for one period. The transfer-function plant and the ball-screw table implement it, so
// that the lab's loops, relay experiments and metrics serve both.

namespace balancer {

class ServoPlant {
 public:
  virtual ~ServoPlant() = default;
  /// The measurement at the current sample (noise included).
  [[nodiscard]] virtual double measure() noexcept = 0;
  /// The noiseless output at the current sample.
  [[nodiscard]] virtual double output() const noexcept = 0;
  /// Applies u for one period (a load disturbance at the process input); next sample.
  virtual void step(double u, double load) noexcept = 0;
  /// What the backlash passed on at the last step, in the units of its output.
  [[nodiscard]] virtual double backlash_output() const noexcept = 0;
  [[nodiscard]] virtual double period_s() const noexcept = 0;
};

}  // namespace balancer
