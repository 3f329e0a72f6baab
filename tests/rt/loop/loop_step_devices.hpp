#pragma once
// The devices of one ControlLoop on the in-memory bus, for the tests of the loop's steps one at a
// time: both VESCs and the IMU of the paper robot's file, and what each of them sends, delivered
// with the receive times the test chooses.

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/loop/event_log.hpp"
#include "balancer/rt/rig/rig.hpp"

namespace balancer::test {

constexpr std::int64_t kMs = 1000000;

inline InMemoryCanBusConfig loop_bus(const MotorDriver& left, const MotorDriver& right,
                                     const J1939Imu& imu) {
  InMemoryCanBusConfig bc;
  bc.filters = device_filters(left, right, imu);
  return bc;
}

/// What a VESC says of itself.
struct Vesc {
  double input_V = 12.0;
  double fet_C = 35.0;
  std::uint8_t fault_code = 0;
};

struct StepDevices {
  Config c = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  DevicesConfig& dc = c.devices;
  VescMotor left{dc.left_controller_id, dc.host_id};
  VescMotor right{dc.right_controller_id, dc.host_id};
  J1939Imu imu{dc.imu_source_address};
  InMemoryCanBus bus{loop_bus(left, right, imu)};
  LogRing ring;
  std::uint64_t log_dropped = 0;
  EventLog log{ring, log_dropped};

  void deliver(const can_frame& f, std::int64_t t) { ASSERT_TRUE(bus.deliver(f, t)); }
  /// The IMU's two PGNs, received at t.
  void feed_imu(std::int64_t t) {
    deliver(j1939::encode_angular_rate(3, dc.imu_source_address, {}), t);
    deliver(j1939::encode_acceleration(2, dc.imu_source_address, {0.0, 0.0, 9.81}), t);
  }
  /// A VESC's STATUS, STATUS_4, STATUS_5 and fault-code answer, received at t.
  void feed_vesc(std::uint8_t id, const Vesc& v, std::int64_t t) {
    deliver(vesc::encode_status1(id, {}), t);
    deliver(vesc::encode_status4(id, {v.fet_C, 30.0, 0.0, 0.0}), t);
    deliver(vesc::encode_status5(id, {0, v.input_V}), t);
    deliver(vesc::encode_fault_reply(id, dc.host_id, v.fault_code), t);
  }
  /// Everything each device sends, received at t, and taken by the devices.
  void feed_all(std::int64_t t, const Vesc& l = {}, const Vesc& r = {}) {
    feed_imu(t);
    feed_vesc(dc.left_controller_id, l, t);
    feed_vesc(dc.right_controller_id, r, t);
    take();
  }
  /// Hands what the bus holds to the devices (the receive step's work, in the tests of others).
  void take() { (void)receive_frames(bus, imu, left, right); }
  /// The events logged since the last call.
  std::vector<LogRecord> events() {
    std::vector<LogRecord> out;
    LogRecord r;
    while (ring.pop(r)) out.push_back(r);
    return out;
  }
};

}  // namespace balancer::test
