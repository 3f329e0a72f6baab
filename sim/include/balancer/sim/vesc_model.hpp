#pragma once
// What a VESC's firmware does on the bus, for the simulator: it takes duty commands addressed to
// its id (or broadcast), releases the motor when commands stop for its timeout, and sends its
// status frames at the configured rates (protocols.md 1.2-1.4).

#include <linux/can.h>

#include <cstdint>
#include <optional>

namespace balancer {

class VescModel {
 public:
  VescModel(std::uint8_t id, double timeout_s, double status1_hz, double status5_hz) noexcept;
  /// A received frame; returns whether it was a command for this VESC.
  bool on_frame(const can_frame& f, double now_s) noexcept;
  /// The duty the bridge applies now, or nothing when released (before any command, after the
  /// timeout, or for a zero duty, which the firmware treats as release).
  [[nodiscard]] std::optional<double> duty(double now_s) const noexcept;
  [[nodiscard]] bool timed_out(double now_s) const noexcept;
  /// Status frames due at now_s (at most one of each kind per call).
  struct Due {
    bool status1 = false;
    bool status5 = false;
  };
  Due due(double now_s) noexcept;
  [[nodiscard]] std::uint8_t id() const noexcept { return id_; }
  [[nodiscard]] std::uint64_t commands() const noexcept { return commands_; }

 private:
  std::uint8_t id_;
  double timeout_s_;
  double status1_period_s_;
  double status5_period_s_;
  double next_status1_s_ = 0.0;
  double next_status5_s_ = 0.0;
  double duty_ = 0.0;
  double last_command_s_ = -1.0;
  std::uint64_t commands_ = 0;
};

}  // namespace balancer
