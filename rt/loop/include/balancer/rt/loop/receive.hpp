#pragma once
// A cycle's first step: everything the bus received since the last cycle, to the device that
// claims it; and what became of the bus itself.

#include <cstdint>

#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/j1939_imu_driver.hpp"
#include "balancer/drivers/motor_driver.hpp"
#include "balancer/rt/loop/event_log.hpp"

namespace balancer {

/// Realtime: drains the bus (batches of CanBus::kMaxBatch) into the IMU and both motor drivers.
/// Returns the frames none of them claimed.
[[nodiscard]] std::uint64_t receive_frames(CanBus& bus, J1939Imu& imu, MotorDriver& left,
                                           MotorDriver& right) noexcept;

/// An event each time the bus's link or its error level changed since the last look.
class BusWatch {
 public:
  /// kCanLink: the interface went down or away (a = 0), or its socket reopened (a = 1).
  void note_link(const CanBus& bus, std::int64_t loop_ns, EventLog& log) noexcept;
  /// kCanErrorLevel: a = the new CanErrorState::Level.
  void note_error_level(const CanBus& bus, std::int64_t loop_ns, EventLog& log) noexcept;

 private:
  bool link_up_ = true;
  CanErrorState::Level level_ = CanErrorState::Level::kActive;
};

}  // namespace balancer
