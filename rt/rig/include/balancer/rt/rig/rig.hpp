#pragma once
// The robot as the loop is made of it, in one place: both VESCs and the IMU from the robot file's
// devices section, every controller from its robot and control sections. balancerd, balancer-lab
// replay, the tests and the benchmarks each build one and put it on their own bus and SPI
// (SocketCAN and spidev or balancer-sim's socket; in memory and the chip's model; a recording).

#include <linux/can.h>

#include <memory>
#include <vector>

#include "balancer/control/controllers.hpp"
#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/j1939_imu_driver.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/loop/robot_config.hpp"

namespace balancer {

/// Set-up: every controller designed from one configuration, and owned; loop() is the loop's
/// view of them (the Rig's).
class ControllerSet {
 public:
  ControllerSet(const RobotParams& robot, const ControlConfig& control);
  [[nodiscard]] LoopControllers loop(ControllerKind active) const noexcept;

 private:
  std::array<std::unique_ptr<Controller>, kAllControllers.size()> owned_;
};

/// Set-up: the receive filters of the loop's devices (both motors, the IMU), for its bus.
[[nodiscard]] std::vector<can_filter> device_filters(const MotorDriver& left,
                                                     const MotorDriver& right, const J1939Imu& imu);

/// Made before its bus is opened (the bus takes its filters), so it holds no bus: devices() puts
/// the drivers on one, with the encoder on whichever SPI. The loop keeps references into the rig:
/// it must outlive the loop, and is neither copied nor moved.
class Rig {
 public:
  /// Set-up: the drivers from c.devices; every controller designed from c.robot and c.control
  /// (throws as make_controller does). No I/O.
  explicit Rig(const Config& c);
  Rig(const Rig&) = delete;
  Rig& operator=(const Rig&) = delete;

  /// Set-up: what the bus must let through for these drivers: the left VESC's, the right's, then
  /// the IMU's.
  [[nodiscard]] std::vector<can_filter> filters() const;
  /// Set-up: the loop's devices: these drivers on `bus`, and `encoder` (the AS5047P on the SPI of
  /// the caller's choice). Bus and encoder must outlive the loop too.
  [[nodiscard]] LoopDevices devices(CanBus& bus, As5047pEncoder& encoder) noexcept;
  /// Set-up: every controller, so that a command can switch live; `active` starts.
  [[nodiscard]] LoopControllers controllers(ControllerKind active) const noexcept;

  [[nodiscard]] VescMotor& left() noexcept { return left_; }
  [[nodiscard]] VescMotor& right() noexcept { return right_; }
  [[nodiscard]] J1939Imu& imu() noexcept { return imu_; }
  [[nodiscard]] const VescMotor& left() const noexcept { return left_; }
  [[nodiscard]] const VescMotor& right() const noexcept { return right_; }
  [[nodiscard]] const J1939Imu& imu() const noexcept { return imu_; }

 private:
  VescMotor left_;
  VescMotor right_;
  J1939Imu imu_;
  ControllerSet controllers_;
};

}  // namespace balancer
