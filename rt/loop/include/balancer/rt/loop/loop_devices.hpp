#pragma once
// The devices one ControlLoop runs, built by its caller.

#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/j1939_imu_driver.hpp"
#include "balancer/drivers/motor_driver.hpp"

namespace balancer {

struct LoopDevices {
  CanBus& bus;  ///< SocketCanBus on a robot; SimTimeBus in a lockstep run; InMemoryCanBus in tests
  MotorDriver& left;
  MotorDriver& right;
  J1939Imu& imu;
  As5047pEncoder& encoder;
};

}  // namespace balancer
