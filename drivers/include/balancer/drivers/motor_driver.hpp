#pragma once
// A motor driver on the CAN bus, as the loop sees it. One file per protocol implements it
// (vesc_motor.hpp; an ODrive CAN Simple driver would be one more).

#include <linux/can.h>

#include <cstdint>
#include <span>

namespace balancer {

struct MotorStatus {
  double speed_erpm = 0.0;
  double current_A = 0.0;
  double duty = 0.0;
  double input_V = 0.0;  ///< the driver's own battery reading
  std::int64_t tachometer = 0;
  /// Receive time of the newest speed/current/duty status (the driver's fast stream, VESC
  /// STATUS), 0 = none yet: the motor's freshness. Another status frame does not refresh it.
  std::int64_t last_status_ns = 0;
  std::int64_t last_input_V_ns = 0;  ///< receive time of the newest input_V (VESC STATUS_5)
  double fet_temp_C = 0.0;
  double motor_temp_C = 0.0;
  std::int64_t last_temp_ns = 0;   ///< receive time of the newest temperatures (VESC STATUS_4)
  std::uint8_t fault_code = 0;     ///< the driver's own fault (VESC mc_fault_code), 0 none
  std::int64_t last_fault_ns = 0;  ///< receive time of the newest answer with the fault code
  std::uint64_t status_frames = 0;
  std::uint64_t rejected_frames = 0;  ///< its status frames too short to decode
};

class MotorDriver {
 public:
  virtual ~MotorDriver() = default;
  /// Realtime. The command frame for a duty cycle in [-1, 1] (values beyond are clamped).
  [[nodiscard]] virtual can_frame duty_command(double duty) const noexcept = 0;
  /// Realtime. The command frame for a motor current (A).
  [[nodiscard]] virtual can_frame current_command(double amps) const noexcept = 0;
  /// Realtime, noexcept: the frame that stops the motor (zero duty).
  [[nodiscard]] virtual can_frame stop_command() const noexcept = 0;
  /// Realtime: the request whose answer carries the driver's fault code (sent at a low rate).
  [[nodiscard]] virtual can_frame fault_request() const noexcept = 0;
  /// Realtime. Consumes the frame if it is this driver's status; returns whether it was.
  virtual bool on_frame(const can_frame& f, std::int64_t rx_time_ns) noexcept = 0;
  [[nodiscard]] virtual const MotorStatus& status() const noexcept = 0;
  /// The receive filters this driver needs (set-up).
  [[nodiscard]] virtual std::span<const can_filter> filters() const noexcept = 0;
};

}  // namespace balancer
