#pragma once
// What a VESC's firmware does on the bus, for the simulator: it takes duty commands addressed to
// its id (or broadcast), releases the motor when commands stop for its timeout or while it is in
// a fault, answers a request for its fault code (COMM_GET_VALUES_SELECTIVE over
// PROCESS_SHORT_BUFFER), and sends its status frames at the configured rates (protocols.md
// 1.2-1.4). Times are integer nanoseconds of
// the simulated world, so that schedules do not drift with rounding.

#include <linux/can.h>

#include <cstdint>
#include <optional>

namespace balancer {

class VescModel {
 public:
  VescModel(std::uint8_t id, double timeout_s, double status1_hz, double status4_hz,
            double status5_hz) noexcept;
  /// A received frame; returns whether it was a duty command for this VESC. A fault-code
  /// request is kept for take_request().
  bool on_frame(const can_frame& f, std::int64_t now_ns) noexcept;
  /// The duty the bridge applies now, or nothing when released (before any command, after the
  /// timeout, or for a zero duty, which the firmware treats as release).
  [[nodiscard]] std::optional<double> duty(std::int64_t now_ns) const noexcept;
  [[nodiscard]] bool timed_out(std::int64_t now_ns) const noexcept;
  /// The firmware's fault (mc_fault_code; 0 none): while non-zero the motor is released.
  void set_fault(std::uint8_t code) noexcept { fault_ = code; }
  [[nodiscard]] std::uint8_t fault() const noexcept { return fault_; }
  /// The host id of a fault-code request received since the last call, if any.
  [[nodiscard]] std::optional<std::uint8_t> take_request() noexcept;
  /// Status frames due at now_ns (at most one of each kind per call).
  struct Due {
    bool status1 = false;
    bool status4 = false;
    bool status5 = false;
  };
  Due due(std::int64_t now_ns) noexcept;
  [[nodiscard]] std::uint8_t id() const noexcept { return id_; }
  [[nodiscard]] std::uint64_t commands() const noexcept { return commands_; }

 private:
  std::uint8_t id_;
  std::int64_t timeout_ns_;
  std::int64_t status1_period_ns_;
  std::int64_t status4_period_ns_;
  std::int64_t status5_period_ns_;
  std::int64_t next_status1_ns_ = 0;
  std::int64_t next_status4_ns_ = 0;
  std::int64_t next_status5_ns_ = 0;
  std::uint8_t fault_ = 0;
  std::optional<std::uint8_t> request_;
  double duty_ = 0.0;
  std::int64_t last_command_ns_ = -1;
  std::uint64_t commands_ = 0;
};

}  // namespace balancer
