#pragma once
// A cycle's second step: how each device is. The encoder's reading, which devices are stale, the
// drivers' own faults and heat, when to ask the drivers for their fault code, and what has never
// been heard from. Every answer is FaultCause bits (loop_state_machine.hpp) or unheard:: bits
// (heartbeat.hpp); the state machine decides what they mean.

#include <array>
#include <cstdint>

#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/devices_config.hpp"
#include "balancer/drivers/j1939_imu_driver.hpp"
#include "balancer/drivers/motor_driver.hpp"
#include "balancer/rt/loop/cycle_time.hpp"
#include "balancer/rt/loop/event_log.hpp"
#include "balancer/rt/loop/loop_state_machine.hpp"

namespace balancer {

/// The devices a health check looks at (read only).
struct HealthDevices {
  const J1939Imu& imu;
  const MotorDriver& left;
  const MotorDriver& right;
};

class DeviceHealth {
 public:
  /// Set-up: freshness limits from the devices section; period_s: the loop's period.
  DeviceHealth(const DevicesConfig& dc, double period_s);

  /// Realtime: this cycle's encoder reading (one SPI transfer), with the mounting sign.
  void read_encoder(As5047pEncoder& encoder) noexcept;
  /// Both drivers are asked for their fault code at fault_poll_hz, from the first cycle (1) on.
  [[nodiscard]] bool fault_poll_due(std::uint64_t cycle) const noexcept {
    return (cycle - 1) % poll_period_cycles_ == 0;
  }
  /// FaultCause bits of a driver's own fault or heat (faults only an arm clears); each new
  /// fault code is logged once.
  [[nodiscard]] std::uint32_t driver_faults(HealthDevices d, std::int64_t loop_ns,
                                            EventLog& log) noexcept;
  /// FaultCause bits of what is stale now, bus-off included. Staleness is logged once, until
  /// devices_fresh(), and never while the loop waits for its devices.
  [[nodiscard]] std::uint32_t stale_devices(HealthDevices d, const CanBus& bus, LoopState state,
                                            CycleTime t, EventLog& log) noexcept;
  /// Whether this cycle's staleness was logged (a stop for stale data) or all is fresh again.
  void stale_logged(bool logged) noexcept { stale_logged_ = logged; }
  /// unheard:: bits: the IMU's two PGNs, each driver's STATUS, STATUS_4, STATUS_5 and
  /// fault-code answer, a valid encoder angle, never heard from once since start.
  [[nodiscard]] std::uint32_t unheard_devices(HealthDevices d) const noexcept;

  [[nodiscard]] double motor_angle_rad() const noexcept { return motor_angle_rad_; }
  [[nodiscard]] int encoder_failures() const noexcept { return encoder_failures_; }

 private:
  [[nodiscard]] std::uint32_t stale_motor(const MotorStatus& m, int i, CycleTime t, bool log_stale,
                                          EventLog& log) const noexcept;

  DevicesConfig dc_;
  // Freshness limits, in nanoseconds.
  std::int64_t imu_timeout_ns_ = 0;
  std::int64_t status_timeout_ns_ = 0;
  std::int64_t battery_timeout_ns_ = 0;       ///< 3 STATUS_5 periods
  std::int64_t temp_timeout_ns_ = 0;          ///< 3 STATUS_4 periods
  std::int64_t fault_answer_timeout_ns_ = 0;  ///< 3 fault-poll periods
  std::uint64_t poll_period_cycles_ = 100;
  int encoder_failures_ = 0;
  double motor_angle_rad_ = 0.0;
  bool have_angle_ = false;
  bool stale_logged_ = false;
  std::array<std::uint8_t, 2> fault_logged_{};  ///< the driver fault code last logged
};

}  // namespace balancer
