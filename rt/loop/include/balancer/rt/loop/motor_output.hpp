#pragma once
// A cycle's send step: what goes to the two motor drivers. Exactly one command to each motor per
// cycle, a stop or a drive; the fault-code requests besides.

#include <array>
#include <cstdint>

#include "balancer/control/controller.hpp"
#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/motor_driver.hpp"

namespace balancer {

/// Realtime: duty = u / V_battery, each VESC's own reading of its input voltage (left, right;
/// before the mounting signs). Not finite when a reading is zero or not a number.
[[nodiscard]] inline std::array<double, 2> duty_for(double voltage_V, const MotorDriver& left,
                                                    const MotorDriver& right) noexcept {
  return {voltage_V / left.status().input_V, voltage_V / right.status().input_V};
}

class MotorOutput {
 public:
  /// Set-up. left_sign, right_sign: the mounting signs (devices section), +1 or -1.
  MotorOutput(CanBus& bus, MotorDriver& left, MotorDriver& right, double left_sign,
              double right_sign) noexcept
      : bus_(bus), left_(left), right_(right), signs_{left_sign, right_sign} {}

  /// Realtime: zero duty to both motors. Returns the sends that failed.
  [[nodiscard]] std::uint64_t stop() noexcept;
  /// Realtime: `duty` (before the mounting signs) to both motors, unless a fatal signal's
  /// handler closed the DriveGate (its stops are then the last frames). Returns the sends that
  /// failed.
  [[nodiscard]] std::uint64_t drive(const ControlOutput& out, std::array<double, 2> duty) noexcept;
  /// Realtime: both drivers asked for their fault code. Returns the sends that failed.
  [[nodiscard]] std::uint64_t request_faults() noexcept;
  /// The estimator's `driving` is this cycle's: false until a drive goes out.
  void forget_drive() noexcept { drove_ = false; }

  [[nodiscard]] bool drove() const noexcept { return drove_; }  ///< a drive went out last
  [[nodiscard]] const ControlOutput& output() const noexcept { return out_; }
  /// The duty last commanded, with the mounting signs (as on the bus): left, right.
  [[nodiscard]] std::array<double, 2> signed_duty() const noexcept {
    return {signs_[0] * duty_[0], signs_[1] * duty_[1]};
  }

 private:
  CanBus& bus_;
  MotorDriver& left_;
  MotorDriver& right_;
  std::array<double, 2> signs_;
  ControlOutput out_;
  std::array<double, 2> duty_{};  ///< left, right, before the mounting signs
  bool drove_ = false;
};

}  // namespace balancer
